#pragma once
/// The linear design figures of a scenario (`maglev design`, the tuner's linear constraints):
/// the closed loop's modes, every unit's loop margins (the loop broken at that unit's current
/// command, every other unit closed) and the track-wave frequency responses.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/analysis/frequency.h"
#include "maglev/analysis/linear_system.h"
#include "maglev/analysis/modes.h"

namespace maglev::analysis {

struct DesignOptions {
  bool margins_continuous = true;   ///< also the continuous approximation's margins
  bool wave = true;                 ///< the track-wave responses
  double wave_f0 = 0.1, wave_f1 = 100.0;  ///< [Hz]
  int wave_points = 121;
  std::vector<int> units;           ///< units whose margins are computed (empty: all)
};

struct UnitMargins {
  std::string unit;
  Margins discrete, continuous;
};

struct DesignSummary {
  ModeSet modes_discrete, modes_continuous;
  std::vector<UnitMargins> margins;
  WaveResponse wave;  ///< discrete (exact at the samples)
  // The worst over the units (discrete loops).
  double gain_margin = INFINITY;            ///< smallest gain margin (factor)
  double gain_reduction = 0.0;              ///< largest gain-reduction factor
  double phase_margin_deg = INFINITY;
  double delay_margin_s = INFINITY;
  double peak_sensitivity = 0.0;
  double max_crossover_hz = 0.0;            ///< the highest gain crossover of any unit's loop [Hz]
  double levitation_damping = 1.0;          ///< of the discrete closed loop's levitation modes
  bool stable = false;                      ///< the discrete closed loop
};

DesignSummary summarize(const LinearSystem& ls, const DesignOptions& opt = {});

/// design.json: the operating point, modes, margins per unit, the worst figures, and the wave
/// responses (magnitude and phase per output).
nlohmann::json designJson(const LinearSystem& ls, const DesignSummary& d);

}  // namespace maglev::analysis
