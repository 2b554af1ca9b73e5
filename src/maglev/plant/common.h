#pragma once
/// Pieces shared by the plants: per-coil contacts and the step-boundary workspace.

#include <array>
#include <cstdint>

#include "maglev/io/scenario.h"

namespace maglev::plant {

/// Which contact a coil is in.
enum class Contact : std::uint8_t { none = 0, skid = 1, rail = 2 };

/// Penalty contact force on a magnet [N], z down positive (SPEC 4): the skid pushes up when the
/// gap exceeds skid_gap, the rail pushes down when the gap falls under rail_gap; never pulls.
inline double contactForce(const ContactParams& c, double gap, double gap_rate, Contact* which) {
  if (gap > c.skid_gap) {
    const double f = -(c.stiffness * (gap - c.skid_gap) + c.damping * gap_rate);
    if (which) *which = Contact::skid;
    return f < 0.0 ? f : 0.0;
  }
  if (gap < c.rail_gap) {
    const double f = c.stiffness * (c.rail_gap - gap) - c.damping * gap_rate;
    if (which) *which = Contact::rail;
    return f > 0.0 ? f : 0.0;
  }
  if (which) *which = Contact::none;
  return 0.0;
}

/// Metric signals a plant provides at a step boundary (SPEC 7).
struct MetricSignals {
  double magnet_accel = 0.0;      ///< front module at the front unit's point [m/s^2], z down
  double magnet_accel_geo = 0.0;  ///< geometric acceleration v^2 z_geo'' at that point [m/s^2]
  std::array<double, 3> body_accel{};      ///< body centre, front end, rear end [m/s^2]
  std::array<double, 3> body_accel_geo{};  ///< geometric part at those points [m/s^2]
};

/// What a full evaluation at a step boundary leaves for events, metrics and outputs
/// (structure of arrays over the coils).
template <int NCoils>
struct CoilWorkspace {
  std::array<double, NCoils> gap{};            ///< [m]
  std::array<double, NCoils> gap_rate{};       ///< [m/s]
  std::array<double, NCoils> rail{};           ///< rail position z_r under the coil [m]
  std::array<double, NCoils> force{};          ///< levitation force, upward [N]
  std::array<double, NCoils> contact_force{};  ///< z down positive [N]
  std::array<Contact, NCoils> contact{};
  std::array<bool, NCoils> deep_saturation{};
  std::array<bool, NCoils> out_of_fit{};
};

}  // namespace maglev::plant
