#include "maglev/control/custom.h"

#include <stdexcept>

namespace maglev::control {

CustomController::CustomController(ControlLaw law, double current_max)
    : law_(std::move(law)), current_max_(current_max) {
  if (!law_) throw std::invalid_argument("CustomController: empty control law");
}

CustomController CustomController::voltageLaw(ControlLaw law) {
  CustomController c(std::move(law), 0.0);
  c.voltage_ = true;
  return c;
}

void CustomController::reset() { tel_ = Telemetry{}; }

double CustomController::update(const Measurement& m) {
  double cur = law_(m);
  if (voltage_) {
    tel_.current = m.current;  // the measured current: the law commands a voltage
    tel_.at_limit = false;
    return cur;
  }
  bool clamped = false;
  // Written as two comparisons (not std::clamp) so that NaN passes through unchanged.
  if (cur > current_max_) cur = current_max_, clamped = true;
  if (cur < 0.0) cur = 0.0, clamped = true;
  tel_.current = cur;
  tel_.at_limit = clamped;
  return cur;
}

}  // namespace maglev::control
