#pragma once
/// The sensors between plant and controller (SPEC 10), sampled once per control period T_s:
///   gap      first-order low-pass (f_g) -> + bias -> + white noise (sigma_g) -> quantiser (q)
///            -> delay of d whole periods (the controller at sample n sees sample n - d)
///   accel    the module's vertical acceleration at the unit: low-pass (f_a) -> + bias -> + noise
///   current  the unit's coil current + noise (sigma_I): what the current loop reads
///   rate     true (the exact gap rate) | difference (backward difference of the measured gap,
///            then a low-pass f_r) | observer (second order, driven by the measured
///            acceleration and corrected by the measured gap, poles at omega_o, damping zeta_o)
/// Every discrete filter advances its state over (t_{n-1}, t_n] exactly with its input held at
/// the newest sample u_n: a low-pass y_n = a y_{n-1} + (1 - a) u_n, a = exp(-2 pi f T_s); the
/// observer x_n = Phi x_{n-1} + Gamma u_n with Phi = e^{A T_s}, Gamma = int_0^T_s e^{A s} ds B
/// (the matrix exponential of [[A, B], [0, 0]] T_s). Filters start at their first input.

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "maglev/control/controller.h"
#include "maglev/io/scenario.h"
#include "maglev/sensor/noise.h"

namespace maglev::sensor {

/// sensor.rate.
enum class RateKind : std::uint8_t { truth, difference, observer };

/// The sensor models after defaults and discretisation (constant over a run; issue 18's linear
/// model reads these matrices).
struct SensorDesign {
  bool real = false;         ///< sensor.type = "real" (filters, noise, quantiser, delay)
  RateKind rate = RateKind::truth;
  double period = 1e-4;      ///< T_s [s]
  // Gap chain (real only).
  bool gap_filter = false;   ///< f_g > 0
  double gap_a = 0.0;        ///< exp(-2 pi f_g T_s)
  double gap_bias = 0.0, gap_sigma = 0.0, gap_quantum = 0.0;
  int gap_delay = 0;         ///< d [periods]
  // Accelerometer (real only).
  bool accel_filter = false;
  double accel_a = 0.0, accel_bias = 0.0, accel_sigma = 0.0;
  double current_sigma = 0.0;  ///< current sensor (real only)
  // Rate estimators.
  bool rate_filter = false;
  double rate_a = 0.0;       ///< difference: exp(-2 pi f_r T_s)
  /// observer: continuous x' = A x + B [g_m; a_m], A = [[-l1, 1], [-l2, 0]], B = [[l1, 0],
  /// [l2, 1]], l1 = 2 zeta_o omega_o, l2 = omega_o^2; its discretisation Phi, Gamma.
  double l1 = 0.0, l2 = 0.0;
  std::array<std::array<double, 2>, 2> phi{}, gamma{};
  std::int64_t noise_seed = 1;
  /// Whether anybody reads the accelerometer and the current sensor (SensorBank::setReaders):
  /// a sensor nobody reads is not sampled, so its noise is not drawn (its stream is its own, so
  /// the other sensors' readings are the same bits either way).
  bool accel_read = true, current_read = true;
};

/// Resolves the scenario's sensor keys into the discrete models.
SensorDesign designSensors(const Scenario& sc);

/// What the faults do to one unit's sensors at a sample (fault/).
struct SensorFaults {
  bool stuck = false;      ///< the gap sensor's output held (sensor_stuck)
  bool dropout = false;    ///< the gap sensor reads 0 (sensor_dropout)
  double bias = 0.0;       ///< added to the gap sensor [m] (sensor_bias)
  double noise_factor = 1.0;  ///< on sigma_g (sensor_noise)
  bool accel_off = false;  ///< the accelerometer reads 0 (accelerometer_off)
};

/// The most units a bank holds (the vehicle's 20).
inline constexpr int kMaxSensorUnits = 20;

/// The noise of one kind of sensor for every unit: each unit's own stream, drawn ahead in
/// blocks of kBlock deviates per stream (the same sequence as one draw per sample; a block's
/// generation keeps one stream's state hot instead of touching every stream's per sample).
class NoiseBlock {
 public:
  static constexpr int kBlock = 64;
  void seed(std::int64_t noise_seed, SensorKind kind, int units) {
    units_ = units;
    for (int u = 0; u < units; ++u) streams_[u] = NormalStream(streamSeed(noise_seed, kind, u));
    pos_ = kBlock;
  }
  /// This sample's deviates, one per unit (valid until the next call).
  const double* next() {
    if (pos_ == kBlock) refill();
    return block_[pos_++].data();
  }

 private:
  void refill();
  int units_ = 0;
  std::array<NormalStream, kMaxSensorUnits> streams_;
  std::array<std::array<double, kMaxSensorUnits>, kBlock> block_{};
  int pos_ = kBlock;
};

/// Every unit's sensor states (the mutable part of the sensors), structure of arrays.
struct SensorState {
  static constexpr int kMaxDelay = 64;  ///< the largest sensor.gap_delay
  std::int64_t n = 0;
  bool first = true;
  std::array<double, kMaxSensorUnits> gap_f{}, acc_f{}, rate_f{}, gap_prev{}, obs_g{}, obs_r{};
  std::array<double, kMaxSensorUnits> stuck_value{};
  std::array<bool, kMaxSensorUnits> stuck{};
  std::array<std::array<double, kMaxSensorUnits>, kMaxDelay + 1> ring{};
  NoiseBlock gap_noise, accel_noise, current_noise;
};

/// One sample of `units` units' sensors (SensorBank::sample), compiled for the CPU's vector
/// width.
void sampleSensors(const SensorDesign& d, SensorState& s, int units, const double* gap,
                   const double* rate, const double* accel, const double* current,
                   const SensorFaults* faults, control::Measurement* out);

/// Every unit's sensor states; no allocation per sample.
template <int NUnits>
class SensorBank {
 public:
  static_assert(NUnits <= kMaxSensorUnits, "a bank holds at most kMaxSensorUnits units");
  static constexpr int kMaxDelay = SensorState::kMaxDelay;
  explicit SensorBank(const SensorDesign& d) : d_(d) {
    s_.gap_noise.seed(d.noise_seed, SensorKind::gap, NUnits);
    s_.accel_noise.seed(d.noise_seed, SensorKind::accel, NUnits);
    s_.current_noise.seed(d.noise_seed, SensorKind::current, NUnits);
  }
  const SensorDesign& design() const { return d_; }
  /// True when every sample is the truth (ideal sensors, the true gap rate): without faults a
  /// sample's measurements are its inputs, and its state is never read.
  bool passesTruth() const { return !d_.real && d_.rate == RateKind::truth; }
  /// Who reads the accelerometer (the observer, a user law, an accel_meas column) and the current
  /// sensor (the coil's current loop, a user law, a current_meas column); an unread one passes
  /// its input through without filter or noise.
  void setReaders(bool accel, bool current) {
    d_.accel_read = accel;
    d_.current_read = current;
  }

  /// One sample: true gaps, gap rates, accelerations and currents per unit in; the unit's
  /// measurements out (t set by the caller). `faults` may be null (none).
  void sample(const double* gap, const double* rate, const double* accel, const double* current,
              const SensorFaults* faults, control::Measurement* out) {
    sampleSensors(d_, s_, NUnits, gap, rate, accel, current, faults, out);
  }

 private:
  SensorDesign d_;
  SensorState s_;
};

}  // namespace maglev::sensor
