#pragma once
/// Robust adaptive generalized-PI controller ("RobustPI", paper eqs. 9-15, SPEC 5), with the
/// sign fixed so that more current lifts the magnet (docs/model.md):
///   eps1 = delta - delta_d, eps2 = d(delta)/dt, omega = beta1 eps1 + eps2,
///   s = omega + theta int(omega),  u = (kp + dkp) s  (u = I^2),  I = sqrt(clamp(u, 0, I_max^2)),
///   dkp = b_hat psi^2 / (psi |s| + zeta),  b_hat' = -sigma gamma b_hat + sigma psi^2 s^2 / (psi |s| + zeta),
///   psi = 1 + varphi + |eps1| + |eps2|.
/// Integral and b_hat are advanced by forward Euler over the control period, and frozen while the
/// current is at a limit (anti-windup).

#include <cmath>

#include "maglev/control/controller.h"
#include "maglev/io/scenario.h"

namespace maglev::control {

class RobustPi {
 public:
  /// `beta1` [1/s] is the resolved filter gain (the scenario's, or the design rule's).
  RobustPi(const RobustPiParams& p, double beta1, double current_max, double target_gap,
           double period);
  /// Clears the integral and sets b_hat to b_hat(0).
  void reset();
  /// One control sample: returns the current to hold until the next sample [A].
  double update(const Measurement& m);
  /// The last update's telemetry. Its adaptive_share, a division that only recorded rows and
  /// the final metrics read, is computed here rather than in every update (the same value).
  Telemetry telemetry() const {
    Telemetry t = tel_;
    t.adaptive_share = u_ != 0.0 ? std::abs(tel_.adaptive_gain * s_) / std::abs(u_) : 0.0;
    return t;
  }
  double integral() const { return integral_; }
  double bHat() const { return b_hat_; }

 private:
  RobustPiParams p_;
  double beta1_, u_max_, target_, period_;
  double integral_ = 0.0, b_hat_ = 0.0;
  double s_ = 0.0, u_ = 0.0;  ///< the last update's s and u (for telemetry().adaptive_share)
  Telemetry tel_;
};

}  // namespace maglev::control
