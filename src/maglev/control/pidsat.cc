#include "maglev/control/pidsat.h"

namespace maglev::control {

PidSat::PidSat(const PidSatParams& p, double current_max, double target_gap,
               double feedforward_current, double period)
    : p_(p), current_max_(current_max), target_(target_gap), ff_(feedforward_current),
      period_(period) {}

void PidSat::reset() {
  integral_ = 0.0;
  tel_ = Telemetry{};
}

double PidSat::update(const Measurement& m) {
  const double e = m.gap - target_;  // positive: gap too large, more current lifts the magnet
  const double raw = ff_ + p_.kp * e + p_.ki * integral_ + p_.kd * m.gap_rate;
  double cur = raw;
  bool clamped = false;
  if (cur > current_max_) cur = current_max_, clamped = true;
  if (cur < 0.0) cur = 0.0, clamped = true;
  // Anti-windup: the integral advances only while the output is not clamped.
  if (!clamped) integral_ += e * period_;
  tel_.current = cur;
  tel_.at_limit = clamped;
  return cur;
}

}  // namespace maglev::control
