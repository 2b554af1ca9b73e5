#pragma once
/// Pieces shared by the plants: per-coil contacts and the step-boundary workspace.

#include <array>
#include <cstdint>
#include <limits>

#include "maglev/io/scenario.h"

namespace maglev::plant {

/// Which contact a coil is in.
enum class Contact : std::uint8_t { none = 0, skid = 1, rail = 2 };

/// Penalty contact force on a magnet [N], z down positive (SPEC 4): the skid pushes up when the
/// gap exceeds skid_gap, the rail pushes down when the gap falls under rail_gap; never pulls.
/// Written as values without branches so that loops over the coils vectorise.
inline double contactForce(const ContactParams& c, double gap, double gap_rate) {
  const double up = -(c.stiffness * (gap - c.skid_gap) + c.damping * gap_rate);
  const double down = c.stiffness * (c.rail_gap - gap) - c.damping * gap_rate;
  const double f_skid = up < 0.0 ? up : 0.0, f_rail = down > 0.0 ? down : 0.0;
  return gap > c.skid_gap ? f_skid : (gap < c.rail_gap ? f_rail : 0.0);
}

/// Which contact a coil at this gap is in (the branch contactForce() takes).
inline Contact contactKind(const ContactParams& c, double gap) {
  return gap > c.skid_gap ? Contact::skid : (gap < c.rail_gap ? Contact::rail : Contact::none);
}

/// True when some of the `n` gaps is in contact (contactKind() not none). Every other gap,
/// a NaN one included, has contactForce() == +0.0 whatever its rate, so a plant may store
/// zeros instead of evaluating the forces (the same bits). One OR-reduction without branches:
/// contactKind()'s condition as two comparisons (OR-ing contactKind() itself, a nested select
/// giving an enum, read 104 vs 98.5 ms for the 10-s vehicle run in one set of alternating runs).
inline bool anyContact(const ContactParams& c, const double* gap, int n) {
  const double skid = c.skid_gap, rail = c.rail_gap;
  int any = 0;
  for (int i = 0; i < n; ++i) any |= static_cast<int>(gap[i] > skid) | static_cast<int>(gap[i] < rail);
  return any != 0;
}

/// Metric signals a plant provides at a step boundary (SPEC 7).
struct MetricSignals {
  double magnet_accel = 0.0;      ///< front module at the front unit's point [m/s^2], z down
  double magnet_accel_geo = 0.0;  ///< geometric acceleration v^2 z_geo'' at that point [m/s^2]
  std::array<double, 3> body_accel{};      ///< body centre, front end, rear end [m/s^2]
  std::array<double, 3> body_accel_geo{};  ///< geometric part at those points [m/s^2]
};

/// What the track gives a plant at one time t: it depends on t only, never on the state, so a
/// run computes it once per distinct time (RK4's two middle stages share t + dt/2, and the last
/// stage's t + dt is usually the next step's boundary). Structure of arrays over the coils.
template <int NCoils, int NSprings = 0>
struct TrackSample {
  double t = std::numeric_limits<double>::quiet_NaN();  ///< time of the sample; NaN: empty
  std::array<double, NCoils> rail{};       ///< rail position z_r under each coil [m]
  std::array<double, NCoils> rail_rate{};  ///< its time rate [m/s]
  std::array<double, NSprings> level{};       ///< air-spring levelling correction [m]
  std::array<double, NSprings> level_rate{};  ///< its time rate [m/s]
};

/// The two most recent track samples, keyed by the exact time (a miss recomputes, so the
/// results are bit for bit those without the cache).
template <class Sample>
class TrackCache {
 public:
  template <class Plant>
  const Sample& at(const Plant& plant, double t) {
    if (slot_[0].t == t) return slot_[0];
    if (slot_[1].t == t) return slot_[1];
    Sample& s = slot_[next_];
    next_ ^= 1;
    plant.trackSample(t, s);
    return s;
  }
  /// The sample at t for a caller that changes it in place (the chain loop's elastic guideway
  /// adds its deflection to the rails), keyed by t and the caller's `tag`: `fresh` is true when
  /// it was just computed (a slot of the same time with another tag is the stale one, and is
  /// recomputed). A cache is read either by at() or by this, never both.
  template <class Plant>
  Sample& atTagged(const Plant& plant, double t, double tag, bool& fresh) {
    for (int i = 0; i < 2; ++i)
      if (slot_[i].t == t && tag_[i] == tag) {
        fresh = false;
        return slot_[i];
      }
    int i = next_;
    if (slot_[0].t == t) i = 0;
    else if (slot_[1].t == t) i = 1;
    if (i == next_) next_ ^= 1;
    plant.trackSample(t, slot_[i]);
    tag_[i] = tag;
    fresh = true;
    return slot_[i];
  }

 private:
  Sample slot_[2];
  double tag_[2] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  int next_ = 0;
};

/// What a full evaluation at a step boundary leaves for events, metrics and outputs
/// (structure of arrays over the coils).
template <int NCoils, int NSprings = 0>
struct CoilWorkspace {
  std::array<double, NCoils> gap{};            ///< [m]
  std::array<double, NCoils> gap_rate{};       ///< [m/s]
  std::array<double, NCoils> rail{};           ///< rail position z_r under the coil [m]
  std::array<double, NCoils> force{};          ///< levitation force, upward [N]
  std::array<double, NCoils> contact_force{};  ///< z down positive [N]
  std::array<Contact, NCoils> contact{};
  std::array<bool, NCoils> deep_saturation{};
  std::array<bool, NCoils> out_of_fit{};
  std::array<double, NSprings> level{};       ///< levelling correction of each air spring [m]
  std::array<double, NSprings> level_rate{};  ///< its rate [m/s]
};

}  // namespace maglev::plant
