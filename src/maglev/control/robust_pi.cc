#include "maglev/control/robust_pi.h"

#include <cmath>

namespace maglev::control {

RobustPi::RobustPi(const RobustPiParams& p, double beta1, double current_max, double target_gap,
                   double period)
    : p_(p), beta1_(beta1), u_max_(current_max * current_max), target_(target_gap),
      period_(period), b_hat_(p.b_hat0) {}

void RobustPi::reset() {
  integral_ = 0.0;
  b_hat_ = p_.b_hat0;
  tel_ = Telemetry{};
  s_ = u_ = 0.0;
}

double RobustPi::update(const Measurement& m) {
  const double eps1 = m.gap - target_;
  const double eps2 = m.gap_rate;  // the target gap is constant: y_d' = 0
  const double omega = beta1_ * eps1 + eps2;
  const double s = omega + p_.integral_ratio * integral_;
  const double psi = 1.0 + p_.varphi + std::abs(eps1) + std::abs(eps2);
  const double denom = psi * std::abs(s) + p_.zeta;
  const double dkp = b_hat_ * psi * psi / denom;
  const double u = (p_.kp + dkp) * s;  // eq. (13) written as eq. (17), sign fixed
  double uc = u;
  bool clamped = false;
  if (uc > u_max_) uc = u_max_, clamped = true;
  if (uc < 0.0) uc = 0.0, clamped = true;
  if (!clamped) {
    integral_ += omega * period_;
    b_hat_ += period_ * (-p_.sigma * p_.gamma * b_hat_ + p_.sigma * psi * psi * s * s / denom);
  }
  tel_.current = std::sqrt(uc);
  tel_.at_limit = clamped;
  tel_.b_hat = b_hat_;
  tel_.adaptive_gain = dkp;
  s_ = s, u_ = u;
  return tel_.current;
}

}  // namespace maglev::control
