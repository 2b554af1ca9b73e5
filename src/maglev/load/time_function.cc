#include "maglev/load/time_function.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "maglev/io/csv_reader.h"

namespace maglev::load {

namespace {
constexpr double kTwoPi = 2.0 * 3.14159265358979323846;
}

TimeFunction::TimeFunction(const TimeFunctionParams& p, const std::string& key)
    : amplitude_(p.amplitude), t0_(p.time), duration_(p.duration), period_(p.period) {
  if (p.type == "none") kind_ = Kind::none;
  else if (p.type == "step") kind_ = Kind::step;
  else if (p.type == "ramp") kind_ = Kind::ramp;
  else if (p.type == "sine") kind_ = Kind::sine;
  else if (p.type == "gust") kind_ = Kind::gust;
  else if (p.type == "table") kind_ = Kind::table;
  else throw std::invalid_argument("key '" + key + ".type': unknown function '" + p.type + "'");
  if (kind_ != Kind::table) return;
  try {
    std::tie(t_, v_) = readTable(p.table);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("key '" + key + ".table': " + e.what());
  }
}

std::pair<std::vector<double>, std::vector<double>> readTable(const std::string& path) {
  io::CsvTable tab;
  try {
    tab = io::readCsv(path);  // a regular file only (io/files.h): a FIFO or folder is refused
  } catch (const std::exception& e) {
    throw std::invalid_argument(e.what());
  }
  if (tab.columns.size() != 2 || tab.columns[0].empty())
    throw std::invalid_argument(path + ": expected two columns (t [s], value) and at least one row");
  for (std::size_t i = 1; i < tab.columns[0].size(); ++i)
    if (!(tab.columns[0][i] > tab.columns[0][i - 1]))
      throw std::invalid_argument(path + ": t must increase strictly (data row " + std::to_string(i + 1) + ")");
  return {std::move(tab.columns[0]), std::move(tab.columns[1])};
}

TimeFunction TimeFunction::fromTable(std::vector<double> t, std::vector<double> value) {
  TimeFunction f;
  f.kind_ = Kind::table;
  f.t_ = std::move(t);
  f.v_ = std::move(value);
  return f;
}

double TimeFunction::at(double t) const {
  switch (kind_) {
    case Kind::none:
      return 0.0;
    case Kind::step:
      return t >= t0_ ? amplitude_ : 0.0;
    case Kind::ramp:
      if (t < t0_) return 0.0;
      return t >= t0_ + duration_ ? amplitude_ : amplitude_ * (t - t0_) / duration_;
    case Kind::sine:
      return t >= t0_ ? amplitude_ * std::sin(kTwoPi * (t - t0_) / period_) : 0.0;
    case Kind::gust:
      if (t < t0_ || t > t0_ + duration_) return 0.0;
      return 0.5 * amplitude_ * (1.0 - std::cos(kTwoPi * (t - t0_) / duration_));
    case Kind::table: {
      if (t <= t_.front()) return v_.front();
      if (t >= t_.back()) return v_.back();
      const auto it = std::upper_bound(t_.begin(), t_.end(), t);
      const std::size_t i = static_cast<std::size_t>(it - t_.begin());  // t_[i-1] <= t < t_[i]
      const double f = (t - t_[i - 1]) / (t_[i] - t_[i - 1]);
      return v_[i - 1] + f * (v_[i] - v_[i - 1]);
    }
  }
  return 0.0;
}

}  // namespace maglev::load
