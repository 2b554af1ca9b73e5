#include "maglev/io/columns.h"

#include <array>
#include <utility>

namespace maglev::io {

namespace {
bool startsWith(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }
}  // namespace

std::string columnUnit(std::string_view c) {
  // Exact names first, then prefixes, longest (most specific) first: gap_rate before gap.
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 18> exact = {{
      {"t", "s"},
      {"gap", "m"},
      {"gap_rate", "m/s"},
      {"current", "A"},
      {"z_r", "m"},
      {"z_r_rate", "m/s"},
      {"accel", "m/s^2"},
      {"z", "m"},
      {"velocity", "m/s"},
      {"force", "N"},
      {"contact_force", "N"},
      {"external_force", "N"},
      {"b_hat", "-"},
      // The levitation chain's (docs/formats.md 2.4a; gap_meas, current_cmd, ... match prefixes).
      {"voltage", "V"},
      {"accel_meas", "m/s^2"},
      // The elastic guideway's (docs/formats.md 2.4b).
      {"girder_deflection", "m"},
      {"girder_accel", "m/s^2"},
      {"girder_span", "-"},
  }};
  for (const auto& [name, unit] : exact)
    if (c == name) return std::string(unit);
  // girder_slot<j>_span (an index) and girder_slot<j>_midspan (a deflection).
  if (startsWith(c, "girder_slot"))
    return c.size() >= 8 && c.substr(c.size() - 8) == "_midspan" ? "m" : "-";
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 19> prefix = {{
      {"voltage_", "V"},
      {"accel_meas_", "m/s^2"},
      {"gap_rate_", "m/s"},
      {"gap_", "m"},
      {"current_", "A"},
      {"z_r_rate_", "m/s"},
      {"z_r_", "m"},
      {"force_", "N"},
      {"body_accel_", "m/s^2"},
      {"body_z", "m"},
      {"body_roll", "rad"},
      {"body_pitch", "rad"},
      {"module_accel_", "m/s^2"},
      {"module_z_", "m"},
      {"module_pitch_", "rad"},
      {"spring_", "m"},
      {"b_hat_", "-"},
      {"adaptive_gain", "A^2 s/m"},
      {"adaptive_share", "-"},
  }};
  for (const auto& [p, unit] : prefix)
    if (startsWith(c, p)) return std::string(unit);
  return "";
}

}  // namespace maglev::io
