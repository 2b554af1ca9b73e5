#pragma once
/// PID with feedforward, output saturation and conditional-integration anti-windup ("PIDSAT",
/// SPEC 5): I = I_ff + kP e + kI int(e) + kD de/dt, e = delta - delta_d, clamped to [0, I_max].

#include "maglev/control/controller.h"
#include "maglev/io/scenario.h"

namespace maglev::control {

class PidSat {
 public:
  /// `feedforward_current` [A]: static-equilibrium current at the target gap (0 if disabled);
  /// `period` [s]: the control period T_s used to integrate the error.
  PidSat(const PidSatParams& p, double current_max, double target_gap, double feedforward_current,
         double period);
  /// Clears the integral.
  void reset();
  /// One control sample: returns the current to hold until the next sample [A].
  double update(const Measurement& m);
  const Telemetry& telemetry() const { return tel_; }
  double integral() const { return integral_; }

 private:
  PidSatParams p_;
  double current_max_, target_, ff_, period_;
  double integral_ = 0.0;
  Telemetry tel_;
};

}  // namespace maglev::control
