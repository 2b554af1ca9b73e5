#pragma once
/// The paper's Table 4 (SPEC 8): its eight cases, its numbers, and the claims it makes, checked
/// on our numbers. Every verdict is computed from the runs' metrics.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace maglev::metrics {

/// The paper's six figures for one case (errors in mm).
struct PaperRow {
  double W, a_m_rms, max_e_front_mm, max_e_rear_mm, e_rms_front_mm, e_rms_rear_mm;
};

/// One of the eight cases: scenario file stem, case and controller labels, paper row.
struct PaperCase {
  std::string file;        ///< e.g. "straight_sine_pidsat"
  std::string case_name;   ///< straight_sine | straight_random | vcurve_sine | vcurve_random
  std::string controller;  ///< PIDSAT | RobustPI
  PaperRow paper;
};

/// The eight cases in Table 4's order.
const std::vector<PaperCase>& paperCases();

/// table4.json from the eight runs' metrics.json reports (in paperCases() order):
/// {"cases": [...], "claims": [{"name", "holds", "detail"}...]}.
nlohmann::json buildTable4(const std::vector<nlohmann::json>& reports);

/// table4.md: our table beside the paper's and each claim's verdict.
std::string table4Markdown(const nlohmann::json& table, double wall_seconds, unsigned jobs);

}  // namespace maglev::metrics
