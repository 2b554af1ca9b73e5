#pragma once
/// Whole-window metrics of a run (SPEC 7), accumulated step by step without storing the time
/// series: only the accelerations that the Sperling index needs are kept, one value per
/// recorded row.

#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace maglev::metrics {

/// Streaming statistics of one signal: max |x|, RMS (not mean-removed), count.
struct Stat {
  double max_abs = 0.0, sum_sq = 0.0;
  long long n = 0;
  void add(double v) {
    const double a = std::abs(v);
    if (a > max_abs) max_abs = a;
    sum_sq += v * v;
    ++n;
  }
  double rms() const { return n ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0; }
};

/// Per control unit: gap error and current statistics, time at the current limits.
struct UnitStats {
  Stat error;    ///< e = sensor gap - target [m]
  Stat current;  ///< [A]
  long long steps_at_limit = 0;
};

/// Sperling rating of GB/T 5599: excellent < 2.5 <= good < 2.75 <= pass < 3 <= fail (+inf:
/// fail). Throws std::invalid_argument for a NaN W (no rating, rather than "fail").
const char* sperlingRating(double w);

}  // namespace maglev::metrics
