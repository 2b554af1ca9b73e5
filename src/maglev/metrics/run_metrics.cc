#include "maglev/metrics/run_metrics.h"

namespace maglev::metrics {

const char* sperlingRating(double w) {
  if (w < 2.5) return "excellent";
  if (w < 2.75) return "good";
  if (w < 3.0) return "pass";
  return "fail";
}

}  // namespace maglev::metrics
