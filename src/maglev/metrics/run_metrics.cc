#include "maglev/metrics/run_metrics.h"

#include <cmath>
#include <stdexcept>

namespace maglev::metrics {

const char* sperlingRating(double w) {
  if (std::isnan(w)) throw std::invalid_argument("sperlingRating: W is NaN (no rating)");
  if (w < 2.5) return "excellent";
  if (w < 2.75) return "good";
  if (w < 3.0) return "pass";
  return "fail";
}

}  // namespace maglev::metrics
