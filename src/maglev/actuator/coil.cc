#include "maglev/actuator/coil.h"

#include <complex>
#include <stdexcept>

#include "maglev/simd.h"

namespace maglev::actuator {

Type parseType(const std::string& name) {
  if (name == "ideal") return Type::ideal;
  if (name == "coil") return Type::coil;
  if (name == "voltage") return Type::voltage;
  throw std::invalid_argument("unknown actuator.type '" + name + "'");
}

Circuit circuitOf(const Scenario& sc) {
  Circuit c;
  // k as the force law computes it (magnet/force.cc): L = 2k/delta is its co-energy partner.
  const double k = sc.force.mu0 * sc.force.turns * sc.force.turns * sc.force.pole_area / 4.0;
  c.two_k = 2.0 * k;
  c.leakage = sc.actuator.leakage_inductance;
  c.resistance = sc.actuator.resistance;
  c.dc_voltage = sc.actuator.dc_voltage;
  return c;
}

LoopDesign designLoop(const Scenario& sc, int coils_per_unit) {
  const ActuatorParams& a = sc.actuator;
  const Circuit c = circuitOf(sc);
  LoopDesign d;
  d.period = sc.sim.control_period;
  d.inductance = coils_per_unit * c.coilInductance(sc.sim.target_gap);
  const double omega_c = 2.0 * 3.14159265358979323846 * a.loop_bandwidth;
  d.integral = a.current_loop == "pi";
  if (d.integral) {
    d.kp = a.loop_kp > 0.0 ? a.loop_kp : omega_c * d.inductance;
    d.ki = a.loop_ki > 0.0 ? a.loop_ki : omega_c * c.resistance;
  } else {
    d.kp = a.loop_kp;
    d.ki = 0.0;
  }
  // The loop at the target gap with the magnet held (no motion EMF): over one period the
  // circuit is exactly I+ = alpha I + beta U, alpha = exp(-R T / L), beta = (1 - alpha) / R.
  const double r = c.resistance, l = d.inductance, ts = d.period;
  const double alpha = std::exp(-r * ts / l), beta = (1.0 - alpha) / r;
  double pole = 0.0;
  if (!d.integral) {
    pole = alpha - beta * d.kp;  // (z - alpha) + beta K_p = 0
    d.static_gain = d.kp / (d.kp + r);
  } else {
    // (z - 1)(z - alpha) + beta (K_p (z - 1) + K_i T) = 0; the PI's zero sits at
    // 1 - K_i T / K_p (near alpha when designed): the pole that it does not cancel is the one
    // farther from it.
    const double b1 = beta * d.kp - 1.0 - alpha, b0 = alpha - beta * d.kp + beta * d.ki * ts;
    const std::complex<double> disc = std::sqrt(std::complex<double>(b1 * b1 - 4.0 * b0, 0.0));
    const std::complex<double> z1 = 0.5 * (-b1 + disc), z2 = 0.5 * (-b1 - disc);
    const double zero = 1.0 - d.ki * ts / d.kp;
    const std::complex<double> far = std::abs(z1 - zero) >= std::abs(z2 - zero) ? z1 : z2;
    pole = far.imag() == 0.0 ? far.real() : std::abs(far);
  }
  d.pole = pole;
  d.time_constant = (pole > 0.0 && pole < 1.0) ? -ts / std::log(pole) : 0.0;
  return d;
}

namespace {
constexpr int kMaxCoils = 64;
constexpr int kLanes = 4;  // partial sums: element i goes to lane i % 4, lanes added 0 + 1 + 2 + 3

double laneSum(const double (&lane)[kLanes]) { return (lane[0] + lane[1]) + (lane[2] + lane[3]); }
}  // namespace

MAGLEV_TARGET_CLONES void unitCurrentRates(const Circuit& c, const UnitRates& in, int units,
                                           int per_unit, double* didt, double* power) {
  // Branch-free loops over fixed strides so that they vectorise; every value is computed, then
  // selected.
  const double two_k = c.two_k, leak = c.leakage, r = c.resistance;
  double num[kMaxCoils], den[kMaxCoils];
  if (per_unit == 2) {
    for (int u = 0; u < units; ++u) {
      const double g1 = in.gap[2 * u], g2 = in.gap[2 * u + 1];
      const double d1 = g1 < 1.0e-4 ? 1.0e-4 : g1, d2 = g2 < 1.0e-4 ? 1.0e-4 : g2;
      const double p = d1 * d2;
      num[u] = two_k * (in.gap_rate[2 * u] * d2 * d2 + in.gap_rate[2 * u + 1] * d1 * d1);
      den[u] = p * (two_k * (d1 + d2) + 2.0 * leak * p);
      num[u + units] = p * p;  // the factor on U - R I
    }
  } else {
    for (int u = 0; u < units; ++u) {
      double l = 0.0, g = 0.0;
      for (int k = 0; k < per_unit; ++k) {
        const double gk = in.gap[per_unit * u + k];
        const double d = gk < 1.0e-4 ? 1.0e-4 : gk;
        l += two_k / d + leak;
        g += two_k * in.gap_rate[per_unit * u + k] / (d * d);
      }
      num[u] = g, den[u] = l, num[u + units] = 1.0;
    }
  }
  double pin[kMaxCoils], pr[kMaxCoils];
  for (int u = 0; u < units; ++u) {
    const double i = in.current[u];
    const double f = num[u + units];
    const bool frozen = in.frozen[u] != 0;
    const double held = in.voltage[u];
    const double hold = r * i - i * num[u] / f;  // the voltage that keeps a frozen unit's current
    const double u_v = frozen ? hold : held;
    const double drive = f * (u_v - r * i) + i * num[u];  // the drive times f
    const double rate = drive / den[u];
    didt[u] = ((i <= 0.0 && drive < 0.0) || frozen) ? 0.0 : rate;
    pin[u] = u_v * i;
    pr[u] = r * i * i;
  }
  double p_in[kLanes] = {}, p_r[kLanes] = {}, p_m[kLanes] = {};
  int u = 0;
  for (; u + kLanes <= units; u += kLanes)
    for (int j = 0; j < kLanes; ++j) p_in[j] += pin[u + j], p_r[j] += pr[u + j];
  for (int j = 0; u < units; ++u, ++j) p_in[j] += pin[u], p_r[j] += pr[u];
  const int coils = units * per_unit;
  int k = 0;
  for (; k + kLanes <= coils; k += kLanes)
    for (int j = 0; j < kLanes; ++j) p_m[j] -= in.force[k + j] * in.gap_rate[k + j];
  for (int j = 0; k < coils; ++k, ++j) p_m[j] -= in.force[k] * in.gap_rate[k];
  power[0] = laneSum(p_in);
  power[1] = laneSum(p_r);
  power[2] = laneSum(p_m);
}

}  // namespace maglev::actuator
