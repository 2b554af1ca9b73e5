#pragma once
/// Faults (SPEC 11): the scenario's [[fault]] list resolved to units and times, what each does
/// at a control sample, and the record of when each took effect (events.faults in
/// metrics.json). The chain loop applies them; the plant never sees them.
///   amplifier_off      ideal: the unit's current is 0 from t; coil: its chopper gives -U_dc
///                      (the current falls to 0 through the diodes and stays there)
///   current_stuck      ideal: the current command held at its value at t; coil: the coil
///                      current held (the current state frozen)
///   sensor_stuck       the gap sensor's output held at its value at t
///   sensor_bias        `value` [m] added to the gap sensor
///   sensor_dropout     the gap sensor reads 0
///   sensor_noise       sigma_g multiplied by `value`
///   accelerometer_off  the accelerometer reads 0
/// Each lasts `duration` seconds from t (0: to the end of the run).

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/scenario.h"
#include "maglev/sensor/sensors.h"

namespace maglev::fault {

enum class Kind : std::uint8_t {
  amplifier_off,
  current_stuck,
  sensor_stuck,
  sensor_bias,
  sensor_dropout,
  sensor_noise,
  accelerometer_off
};
/// The key's name of a kind ("amplifier_off", ...).
const char* kindName(Kind k);
/// Every valid kind name, in the order of Kind.
const std::vector<std::string>& kindNames();

/// One fault of the list.
struct Fault {
  Kind kind = Kind::amplifier_off;
  int unit = 0;
  double start = 0.0;
  double end = std::numeric_limits<double>::infinity();
  double value = 0.0;
};

/// What the faults do to each unit at a sample.
template <int NUnits>
struct UnitFaults {
  std::array<std::uint8_t, NUnits> amplifier_off{}, current_stuck{};
  std::array<sensor::SensorFaults, NUnits> sensors{};
};

/// The list, resolved: `units` are the plant's unit names in unit order.
class FaultSchedule {
 public:
  FaultSchedule() = default;
  /// Throws std::invalid_argument naming the key (fault[i].unit) for a unit the plant lacks.
  FaultSchedule(const std::vector<FaultParams>& list, const std::vector<std::string>& units);
  bool empty() const { return faults_.empty(); }
  const std::vector<Fault>& faults() const { return faults_; }

  /// The faults' effect at sample time t; records when each first takes effect and its last
  /// active sample. No allocation.
  template <int NUnits>
  void at(double t, UnitFaults<NUnits>& out) {
    out = UnitFaults<NUnits>{};
    for (std::size_t i = 0; i < faults_.size(); ++i) {
      const Fault& f = faults_[i];
      if (!(t >= f.start && t < f.end)) continue;
      if (applied_[i] < 0.0) applied_[i] = t;
      last_[i] = t;
      sensor::SensorFaults& s = out.sensors[f.unit];
      switch (f.kind) {
        case Kind::amplifier_off: out.amplifier_off[f.unit] = 1; break;
        case Kind::current_stuck: out.current_stuck[f.unit] = 1; break;
        case Kind::sensor_stuck: s.stuck = true; break;
        case Kind::sensor_bias: s.bias += f.value; break;
        case Kind::sensor_dropout: s.dropout = true; break;
        case Kind::sensor_noise: s.noise_factor *= f.value; break;
        case Kind::accelerometer_off: s.accel_off = true; break;
      }
    }
  }

  /// events.faults: per fault {kind, place, time (its first sample), duration (to its last
  /// sample plus one period), value}; faults that never took effect have time null.
  nlohmann::json toJson(const std::vector<std::string>& units, double period) const;

 private:
  std::vector<Fault> faults_;
  std::vector<double> applied_, last_;
};

}  // namespace maglev::fault
