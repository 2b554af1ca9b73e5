#pragma once
/// Scalar functions of time for the external loads (SPEC 11), evaluated in the loop's
/// derivative (no allocation, no string lookup there):
///   step   A for t >= t_0, else 0
///   ramp   0 before t_0, A (t - t_0) / T over T, then A
///   sine   A sin(2 pi (t - t_0) / P) for t >= t_0, else 0
///   gust   A (1 - cos(2 pi (t - t_0) / T)) / 2 for t_0 <= t <= t_0 + T, else 0 (peak A at
///          mid-gust)
///   table  linear interpolation in a CSV file of (t, value) rows (first column t, strictly
///          increasing; second column the value), the end values held outside it

#include <string>
#include <utility>
#include <vector>

#include "maglev/io/scenario.h"

namespace maglev::load {

/// The (t, value) rows of the CSV table file `path`: two columns, at least one row, t strictly
/// increasing. Throws std::invalid_argument "PATH: what is wrong" (a missing file, not a regular
/// file, a malformed table). Scenario validation calls it, so a bad table is refused when the
/// scenario is read (exit status 2, nothing written), not when the run starts.
std::pair<std::vector<double>, std::vector<double>> readTable(const std::string& path);

class TimeFunction {
 public:
  enum class Kind { none, step, ramp, sine, gust, table };
  /// The zero function.
  TimeFunction() = default;
  /// From the keys of table `key` (e.g. "load.force"); reads the CSV file of a table now.
  /// Throws std::invalid_argument naming `key` for an unreadable or malformed table.
  TimeFunction(const TimeFunctionParams& p, const std::string& key);
  /// A table from its rows (t strictly increasing, at least one row).
  static TimeFunction fromTable(std::vector<double> t, std::vector<double> value);
  bool active() const { return kind_ != Kind::none; }
  Kind kind() const { return kind_; }
  double at(double t) const;

 private:
  Kind kind_ = Kind::none;
  double amplitude_ = 0.0, t0_ = 0.0, duration_ = 1.0, period_ = 1.0;
  std::vector<double> t_, v_;
};

}  // namespace maglev::load
