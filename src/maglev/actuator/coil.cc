#include "maglev/actuator/coil.h"

#include <complex>
#include <stdexcept>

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

}  // namespace maglev::actuator
