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

/// The noise of one kind of sensor for every unit: each unit's own stream, drawn ahead in
/// blocks of kBlock deviates per stream (the same sequence as one draw per sample; a block's
/// generation keeps one stream's state hot instead of touching every stream's per sample).
template <int NUnits>
class NoiseBlock {
 public:
  static constexpr int kBlock = 64;
  void seed(std::int64_t noise_seed, SensorKind kind) {
    for (int u = 0; u < NUnits; ++u) streams_[u] = NormalStream(streamSeed(noise_seed, kind, u));
    pos_ = kBlock;
  }
  /// This sample's deviates, one per unit (valid until the next call).
  const double* next() {
    if (pos_ == kBlock) {
      double one[kBlock];
      for (int u = 0; u < NUnits; ++u) {
        fillNormals(streams_[u], one, kBlock);
        for (int k = 0; k < kBlock; ++k) block_[k][u] = one[k];
      }
      pos_ = 0;
    }
    return block_[pos_++].data();
  }

 private:
  std::array<NormalStream, NUnits> streams_;
  std::array<std::array<double, NUnits>, kBlock> block_{};
  int pos_ = kBlock;
};

/// Every unit's sensor states (the mutable part), structure of arrays; no allocation per sample.
template <int NUnits>
class SensorBank {
 public:
  static constexpr int kMaxDelay = 64;  ///< the largest sensor.gap_delay
  explicit SensorBank(const SensorDesign& d) : d_(d) {
    gap_noise_.seed(d.noise_seed, SensorKind::gap);
    accel_noise_.seed(d.noise_seed, SensorKind::accel);
    current_noise_.seed(d.noise_seed, SensorKind::current);
  }
  const SensorDesign& design() const { return d_; }

  /// One sample: true gaps, gap rates, accelerations and currents per unit in; the unit's
  /// measurements out (t set by the caller). `faults` may be null (none).
  void sample(const double* gap, const double* rate, const double* accel, const double* current,
              const SensorFaults* faults, control::Measurement* out) {
    const SensorDesign& d = d_;
    const int slot = static_cast<int>(n_ % (kMaxDelay + 1));
    const int read = static_cast<int>((n_ >= d.gap_delay ? n_ - d.gap_delay : 0) % (kMaxDelay + 1));
    double y[NUnits], a[NUnits], g[NUnits];
    // Gap sensor head: low-pass, bias, noise.
    if (d.real) {
      if (d.gap_filter && !first_) {
        for (int u = 0; u < NUnits; ++u) gap_f_[u] = d.gap_a * gap_f_[u] + (1.0 - d.gap_a) * gap[u];
      } else {
        for (int u = 0; u < NUnits; ++u) gap_f_[u] = gap[u];
      }
      for (int u = 0; u < NUnits; ++u) y[u] = gap_f_[u] + d.gap_bias;
      if (d.gap_sigma > 0.0) {
        const double* n = gap_noise_.next();
        if (faults) {
          for (int u = 0; u < NUnits; ++u) y[u] += d.gap_sigma * faults[u].noise_factor * n[u];
        } else {
          for (int u = 0; u < NUnits; ++u) y[u] += d.gap_sigma * n[u];
        }
      }
    } else {
      for (int u = 0; u < NUnits; ++u) y[u] = gap[u];
    }
    if (faults)
      for (int u = 0; u < NUnits; ++u) y[u] += faults[u].bias;
    // Quantiser.
    if (d.real && d.gap_quantum > 0.0) {
      const double q = d.gap_quantum;
      for (int u = 0; u < NUnits; ++u) y[u] = q * std::floor(y[u] / q + 0.5);
    }
    if (faults) {
      for (int u = 0; u < NUnits; ++u) {
        if (faults[u].stuck) {
          if (!stuck_[u]) stuck_value_[u] = y[u];  // its reading at the fault's first sample
          y[u] = stuck_value_[u];
        }
        stuck_[u] = faults[u].stuck;
        if (faults[u].dropout) y[u] = 0.0;
      }
    }
    // Delay line.
    if (d.real) {
      ring_[slot] = std::to_array(y);
      for (int u = 0; u < NUnits; ++u) g[u] = ring_[read][u];
    } else {
      for (int u = 0; u < NUnits; ++u) g[u] = y[u];
    }
    // Accelerometer.
    if (d.real) {
      if (d.accel_filter && !first_) {
        for (int u = 0; u < NUnits; ++u) acc_f_[u] = d.accel_a * acc_f_[u] + (1.0 - d.accel_a) * accel[u];
      } else {
        for (int u = 0; u < NUnits; ++u) acc_f_[u] = accel[u];
      }
      for (int u = 0; u < NUnits; ++u) a[u] = acc_f_[u] + d.accel_bias;
      if (d.accel_sigma > 0.0) {
        const double* n = accel_noise_.next();
        for (int u = 0; u < NUnits; ++u) a[u] += d.accel_sigma * n[u];
      }
    } else {
      for (int u = 0; u < NUnits; ++u) a[u] = accel[u];
    }
    if (faults)
      for (int u = 0; u < NUnits; ++u)
        if (faults[u].accel_off) a[u] = 0.0;
    // Current sensor.
    if (d.real && d.current_sigma > 0.0) {
      const double* n = current_noise_.next();
      for (int u = 0; u < NUnits; ++u) out[u].current = current[u] + d.current_sigma * n[u];
    } else {
      for (int u = 0; u < NUnits; ++u) out[u].current = current[u];
    }
    // Gap rate.
    if (d.rate == RateKind::difference) {
      for (int u = 0; u < NUnits; ++u) {
        const double raw = first_ ? 0.0 : (g[u] - gap_prev_[u]) / d.period;
        rate_f_[u] = first_ || !d.rate_filter ? raw : d.rate_a * rate_f_[u] + (1.0 - d.rate_a) * raw;
        out[u].gap_rate = rate_f_[u];
      }
    } else if (d.rate == RateKind::observer) {
      for (int u = 0; u < NUnits; ++u) {
        if (first_) {
          obs_g_[u] = g[u], obs_r_[u] = 0.0;
        } else {
          const double og = obs_g_[u], orr = obs_r_[u];
          obs_g_[u] = d.phi[0][0] * og + d.phi[0][1] * orr + d.gamma[0][0] * g[u] + d.gamma[0][1] * a[u];
          obs_r_[u] = d.phi[1][0] * og + d.phi[1][1] * orr + d.gamma[1][0] * g[u] + d.gamma[1][1] * a[u];
        }
        out[u].gap_rate = obs_r_[u];
      }
    } else {
      for (int u = 0; u < NUnits; ++u) out[u].gap_rate = rate[u];
    }
    for (int u = 0; u < NUnits; ++u) {
      gap_prev_[u] = g[u];
      out[u].gap = g[u];
      out[u].accel = a[u];
    }
    first_ = false;
    ++n_;
  }

 private:
  SensorDesign d_;
  std::int64_t n_ = 0;
  bool first_ = true;
  std::array<double, NUnits> gap_f_{}, acc_f_{}, rate_f_{}, gap_prev_{}, obs_g_{}, obs_r_{};
  std::array<double, NUnits> stuck_value_{};
  std::array<bool, NUnits> stuck_{};
  std::array<std::array<double, NUnits>, kMaxDelay + 1> ring_{};
  NoiseBlock<NUnits> gap_noise_, accel_noise_, current_noise_;
};

}  // namespace maglev::sensor
