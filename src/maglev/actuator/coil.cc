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

namespace {

/// unitCurrentRates' body for `units` units of two coils (compile-time sizes where the caller
/// knows them: the loops then have no remainders).
template <int Units>
[[gnu::always_inline]] inline void unitRatesPairs(const Circuit& c, const UnitRates& in, int units,
                                                  double* didt, double* power) {
  const int n = Units > 0 ? Units : units;
  const double two_k = c.two_k, leak2 = 2.0 * c.leakage, r = c.resistance;
  double num[kMaxCoils], fac[kMaxCoils], den[kMaxCoils], pin[kMaxCoils + kLanes], pr[kMaxCoils + kLanes];
  for (int u = 0; u < n; ++u) {
    const double g1 = in.gap[2 * u], g2 = in.gap[2 * u + 1];
    const double d1 = g1 < 1.0e-4 ? 1.0e-4 : g1, d2 = g2 < 1.0e-4 ? 1.0e-4 : g2;
    const double p = d1 * d2;
    num[u] = two_k * (in.gap_rate[2 * u] * d2 * d2 + in.gap_rate[2 * u + 1] * d1 * d1);
    den[u] = p * (two_k * (d1 + d2) + leak2 * p);
    fac[u] = p * p;  // the factor on U - R I
  }
  // The circuits (no conditional loads or branches: the loop vectorises). With den > 0 the
  // diodes' rule "at I <= 0 a negative drive gives 0" is max(rate, 0) where I <= 0.
  for (int u = 0; u < n; ++u) {
    const double i = in.current[u];
    const double v = in.voltage[u];
    const double drive = fac[u] * (v - r * i) + i * num[u];  // the drive times fac
    const double rate = drive / den[u];
    const double held_at_zero = rate > 0.0 ? rate : 0.0;
    didt[u] = i > 0.0 ? rate : held_at_zero;
    pin[u] = v * i;
    pr[u] = r * i * i;
  }
  // Frozen units (current_stuck; rare): dI/dt = 0, held by U = R I minus the motion EMF.
  if (in.any_frozen) {
    for (int u = 0; u < n; ++u) {
      if (in.frozen[u] == 0) continue;
      const double i = in.current[u];
      didt[u] = 0.0;
      pin[u] = (r * i - i * num[u] / fac[u]) * i;
    }
  }
  // Partial sums: element i into lane i % 4 (the arrays padded with zeros to whole blocks).
  double pm[2 * kMaxCoils + kLanes];
  const int coils = 2 * n;
  for (int k = 0; k < coils; ++k) pm[k] = in.force[k] * in.gap_rate[k];
  const int n4 = (n + kLanes - 1) / kLanes * kLanes, c4 = (coils + kLanes - 1) / kLanes * kLanes;
  for (int u = n; u < n4; ++u) pin[u] = pr[u] = 0.0;
  for (int k = coils; k < c4; ++k) pm[k] = 0.0;
  double p_in[kLanes] = {}, p_r[kLanes] = {}, p_m[kLanes] = {};
  for (int u = 0; u < n4; u += kLanes)
    for (int j = 0; j < kLanes; ++j) p_in[j] += pin[u + j], p_r[j] += pr[u + j];
  for (int k = 0; k < c4; k += kLanes)
    for (int j = 0; j < kLanes; ++j) p_m[j] -= pm[k + j];
  power[0] = laneSum(p_in);
  power[1] = laneSum(p_r);
  power[2] = laneSum(p_m);
}

MAGLEV_TARGET_CLONES void unitRates20(const Circuit& c, const UnitRates& in, double* didt, double* power) {
  unitRatesPairs<20>(c, in, 20, didt, power);
}
MAGLEV_TARGET_CLONES void unitRatesAny(const Circuit& c, const UnitRates& in, int units, double* didt,
                                       double* power) {
  unitRatesPairs<0>(c, in, units, didt, power);
}

}  // namespace

void unitCurrentRates(const Circuit& c, const UnitRates& in, int units, int per_unit, double* didt,
                      double* power) {
  if (per_unit == 2 && units == 20) return unitRates20(c, in, didt, power);
  if (per_unit == 2 && units <= kMaxCoils && units > 0) return unitRatesAny(c, in, units, didt, power);
  // Other unit sizes (no plant has them): Circuit::currentRate unit by unit.
  double p_in = 0.0, p_r = 0.0, p_m = 0.0;
  for (int u = 0; u < units; ++u) {
    const double i = in.current[u];
    const double* gap = in.gap + per_unit * u;
    const double* rate = in.gap_rate + per_unit * u;
    const double v = in.frozen[u] ? c.resistance * i - c.motionEmf(i, gap, rate, per_unit) : in.voltage[u];
    didt[u] = in.frozen[u] ? 0.0 : c.currentRate(v, i, gap, rate, per_unit);
    p_in += v * i;
    p_r += c.resistance * i * i;
  }
  for (int k = 0; k < units * per_unit; ++k) p_m -= in.force[k] * in.gap_rate[k];
  power[0] = p_in, power[1] = p_r, power[2] = p_m;
}

}  // namespace maglev::actuator
