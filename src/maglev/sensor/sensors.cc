#include "maglev/sensor/sensors.h"

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

namespace maglev::sensor {

namespace {
constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
double lowPassPole(double cutoff, double ts) { return std::exp(-kTwoPi * cutoff * ts); }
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

}  // namespace maglev::sensor
