#include "maglev/sensor/sensors.h"

#include <Eigen/Core>

#include "maglev/simd.h"
#include <unsupported/Eigen/MatrixFunctions>

namespace maglev::sensor {

namespace {
constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
double lowPassPole(double cutoff, double ts) { return std::exp(-kTwoPi * cutoff * ts); }

/// One sample of n first-order low-passes: y_n = a y_{n-1} + (1 - a) u_n; the input itself at
/// the first sample (the filters start at their first input) or without a filter.
inline void lowPass(bool filter, bool first, double a, int n, const double* in, double* y) {
  if (filter && !first) {
    for (int u = 0; u < n; ++u) y[u] = a * y[u] + (1.0 - a) * in[u];
  } else {
    for (int u = 0; u < n; ++u) y[u] = in[u];
  }
}
}  // namespace

SensorDesign designSensors(const Scenario& sc) {
  const SensorParams& p = sc.sensor;
  SensorDesign d;
  d.real = p.type == "real";
  d.rate = p.rate == "difference" ? RateKind::difference
           : p.rate == "observer" ? RateKind::observer
                                  : RateKind::truth;
  d.period = sc.sim.control_period;
  const double ts = d.period;
  if (d.real) {
    d.gap_filter = p.gap_cutoff > 0.0;
    d.gap_a = d.gap_filter ? lowPassPole(p.gap_cutoff, ts) : 0.0;
    d.gap_bias = p.gap_bias;
    d.gap_sigma = p.gap_noise;
    d.gap_quantum = p.gap_quantum;
    d.gap_delay = static_cast<int>(p.gap_delay);
    d.accel_filter = p.accel_cutoff > 0.0;
    d.accel_a = d.accel_filter ? lowPassPole(p.accel_cutoff, ts) : 0.0;
    d.accel_bias = p.accel_bias;
    d.accel_sigma = p.accel_noise;
    d.current_sigma = p.current_noise;
  }
  d.rate_filter = p.rate_cutoff > 0.0;
  d.rate_a = d.rate_filter ? lowPassPole(p.rate_cutoff, ts) : 0.0;
  const double wo = kTwoPi * p.observer_bandwidth;
  d.l1 = 2.0 * p.observer_damping * wo;
  d.l2 = wo * wo;
  // Phi and Gamma from the exponential of the augmented matrix [[A, B], [0, 0]] T_s (Eigen's
  // scaling-and-squaring Pade evaluation).
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m(0, 0) = -d.l1, m(0, 1) = 1.0, m(1, 0) = -d.l2;
  m(0, 2) = d.l1, m(1, 2) = d.l2, m(1, 3) = 1.0;
  const Eigen::Matrix4d e = (m * ts).exp();
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) d.phi[r][c] = e(r, c), d.gamma[r][c] = e(r, c + 2);
  d.noise_seed = p.noise_seed;
  return d;
}

void NoiseBlock::refill() {
  double one[kBlock];
  for (int u = 0; u < units_; ++u) {
    fillNormals(streams_[u], one, kBlock);
    for (int k = 0; k < kBlock; ++k) block_[k][u] = one[k];
  }
  pos_ = 0;
}

MAGLEV_TARGET_CLONES void sampleSensors(const SensorDesign& d, SensorState& s, int units,
                                        const double* gap, const double* rate, const double* accel,
                                        const double* current, const SensorFaults* faults,
                                        control::Measurement* out) {
  const int n = units;
  const int slot = static_cast<int>(s.n % (SensorState::kMaxDelay + 1));
  const int read = static_cast<int>((s.n >= d.gap_delay ? s.n - d.gap_delay : 0) % (SensorState::kMaxDelay + 1));
  double y[kMaxSensorUnits], a[kMaxSensorUnits], g[kMaxSensorUnits];
  // Gap sensor head: low-pass, bias, noise.
  if (d.real) {
    lowPass(d.gap_filter, s.first, d.gap_a, n, gap, s.gap_f.data());
    for (int u = 0; u < n; ++u) y[u] = s.gap_f[u] + d.gap_bias;
    if (d.gap_sigma > 0.0) {
      const double* w = s.gap_noise.next();
      if (faults) {
        for (int u = 0; u < n; ++u) y[u] += d.gap_sigma * faults[u].noise_factor * w[u];
      } else {
        for (int u = 0; u < n; ++u) y[u] += d.gap_sigma * w[u];
      }
    }
  } else {
    for (int u = 0; u < n; ++u) y[u] = gap[u];
  }
  if (faults)
    for (int u = 0; u < n; ++u) y[u] += faults[u].bias;
  // Quantiser.
  if (d.real && d.gap_quantum > 0.0) {
    const double q = d.gap_quantum;
    for (int u = 0; u < n; ++u) y[u] = q * std::floor(y[u] / q + 0.5);
  }
  if (faults) {
    for (int u = 0; u < n; ++u) {
      if (faults[u].stuck) {
        if (!s.stuck[u]) s.stuck_value[u] = y[u];  // its reading at the fault's first sample
        y[u] = s.stuck_value[u];
      }
      s.stuck[u] = faults[u].stuck;
      if (faults[u].dropout) y[u] = 0.0;
    }
  }
  // Delay line.
  if (d.real) {
    for (int u = 0; u < n; ++u) s.ring[slot][u] = y[u];
    for (int u = 0; u < n; ++u) g[u] = s.ring[read][u];
  } else {
    for (int u = 0; u < n; ++u) g[u] = y[u];
  }
  // Accelerometer.
  if (d.real && d.accel_read) {
    lowPass(d.accel_filter, s.first, d.accel_a, n, accel, s.acc_f.data());
    for (int u = 0; u < n; ++u) a[u] = s.acc_f[u] + d.accel_bias;
    if (d.accel_sigma > 0.0) {
      const double* w = s.accel_noise.next();
      for (int u = 0; u < n; ++u) a[u] += d.accel_sigma * w[u];
    }
  } else {
    for (int u = 0; u < n; ++u) a[u] = accel[u];
  }
  if (faults)
    for (int u = 0; u < n; ++u)
      if (faults[u].accel_off) a[u] = 0.0;
  // Current sensor.
  if (d.real && d.current_read && d.current_sigma > 0.0) {
    const double* w = s.current_noise.next();
    for (int u = 0; u < n; ++u) out[u].current = current[u] + d.current_sigma * w[u];
  } else {
    for (int u = 0; u < n; ++u) out[u].current = current[u];
  }
  // Gap rate.
  if (d.rate == RateKind::difference) {
    for (int u = 0; u < n; ++u) {
      const double raw = s.first ? 0.0 : (g[u] - s.gap_prev[u]) / d.period;
      s.rate_f[u] = s.first || !d.rate_filter ? raw : d.rate_a * s.rate_f[u] + (1.0 - d.rate_a) * raw;
      out[u].gap_rate = s.rate_f[u];
    }
  } else if (d.rate == RateKind::observer) {
    if (s.first) {
      for (int u = 0; u < n; ++u) s.obs_g[u] = g[u], s.obs_r[u] = 0.0;
    } else {
      for (int u = 0; u < n; ++u) {
        const double og = s.obs_g[u], orr = s.obs_r[u];
        s.obs_g[u] = d.phi[0][0] * og + d.phi[0][1] * orr + d.gamma[0][0] * g[u] + d.gamma[0][1] * a[u];
        s.obs_r[u] = d.phi[1][0] * og + d.phi[1][1] * orr + d.gamma[1][0] * g[u] + d.gamma[1][1] * a[u];
      }
    }
    for (int u = 0; u < n; ++u) out[u].gap_rate = s.obs_r[u];
  } else {
    for (int u = 0; u < n; ++u) out[u].gap_rate = rate[u];
  }
  for (int u = 0; u < n; ++u) {
    s.gap_prev[u] = g[u];
    out[u].gap = g[u];
    out[u].accel = a[u];
  }
  s.first = false;
  ++s.n;
}

}  // namespace maglev::sensor
