#pragma once
/// The linear analysis as files (docs/formats.md, "linear.json"): JSON for every consumer and a
/// MATLAB .mat file with the same named arrays (io/mat_file.h).

#include <nlohmann/json.hpp>

#include "maglev/analysis/frequency.h"
#include "maglev/analysis/linear_system.h"
#include "maglev/analysis/lti.h"
#include "maglev/analysis/modes.h"
#include "maglev/io/mat_file.h"

namespace maglev::analysis {

/// A block as JSON: ts, the name lists and A, B, C, D as arrays of rows.
nlohmann::json ltiJson(const Lti& sys);
/// The modes: one object per pole (a pair once) with frequency, damping and participation.
nlohmann::json modesJson(const ModeSet& m);
/// Margins as JSON (inf as null, with the dB figures).
nlohmann::json marginsJson(const Margins& m);
/// The operating point: states, currents, gap errors, controller states, the check.
nlohmann::json operatingPointJson(const LinearSystem& ls);
/// Everything `maglev linearize` writes to linear.json.
nlohmann::json linearJson(const LinearSystem& ls);

/// The same models and operating point for linear.mat: structs `plant`, `plant_discrete`,
/// `closed_loop_continuous`, `closed_loop_discrete` (fields A, B, C, D, Ts, states,
/// state_groups, inputs, outputs) and `operating_point`.
io::MatValue linearMat(const LinearSystem& ls);

}  // namespace maglev::analysis
