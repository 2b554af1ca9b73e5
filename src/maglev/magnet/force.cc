#include "maglev/magnet/force.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace maglev::magnet {

ForceModel parseForceModel(const std::string& name) {
  if (name == "classic") return ForceModel::classic;
  if (name == "saturation") return ForceModel::saturation;
  if (name == "saturation+eddy") return ForceModel::saturation_eddy;
  throw std::invalid_argument("unknown force model '" + name +
                              "' (valid: classic, saturation, saturation+eddy)");
}

namespace {
constexpr double kTableGapMin = 0.5e-3;      // I_peak table range [m]
constexpr double kTableGapMax = 50.5e-3;
constexpr double kPeakSearchMax = 2000.0;    // [A]; beyond this the peak is "none"
}  // namespace

LevitationForce::LevitationForce(const ForceParams& p)
    : model_(parseForceModel(p.model)),
      k_(p.mu0 * p.turns * p.turns * p.pole_area / 4.0),
      gap_min_(p.fit_gap_min),
      gap_max_(p.fit_gap_max),
      current_max_(p.fit_current_max) {
  std::copy(std::begin(p.p), std::end(p.p), p_.begin());
  table_gap0_ = kTableGapMin;
  table_dgap_ = (kTableGapMax - kTableGapMin) / (kPeakTableSize - 1);
  table_inv_dgap_ = 1.0 / table_dgap_;
  for (int i = 0; i < kPeakTableSize; ++i) {
    const double gap = table_gap0_ + i * table_dgap_;
    if (model_ == ForceModel::classic) {
      peak_table_[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    // Coarse scan of g(I) = xi I^2 for its global maximum, then bisection on dg/dI = 0.
    const double step = 2.0;
    double best_i = 0.0, best_g = -std::numeric_limits<double>::infinity();
    for (double cur = step; cur <= kPeakSearchMax; cur += step) {
      const double g = xi(gap, cur) * cur * cur;
      if (g > best_g) { best_g = g; best_i = cur; }
    }
    if (best_i >= kPeakSearchMax - step) {
      peak_table_[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    double lo = std::max(best_i - step, 1e-9), hi = best_i + step;
    for (int it = 0; it < 80; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (riseIndicator(gap, mid) > 0.0) lo = mid; else hi = mid;
    }
    peak_table_[i] = 0.5 * (lo + hi);
  }
}

double LevitationForce::riseIndicator(double gap, double current) const {
  // xi = N/D with N = a0 + a1 I + a2 I^2, D = b0 + b1 I + b2 I^2 (both in I at fixed gap).
  const double d = gap, c = current;
  const double a0 = p_[0] + p_[2] * d + p_[6] * d * d, a1 = p_[4] + p_[10] * d, a2 = p_[8];
  const double b0 = 1.0 + p_[1] * d + p_[5] * d * d, b1 = p_[3] + p_[9] * d, b2 = p_[7];
  const double n = a0 + a1 * c + a2 * c * c, dn = a1 + 2.0 * a2 * c;
  const double den = b0 + b1 * c + b2 * c * c, dden = b1 + 2.0 * b2 * c;
  // d(N/D I^2)/dI * D^2 / I = (N' I + 2 N) D - N I D'
  return (dn * c + 2.0 * n) * den - n * c * dden;
}

double LevitationForce::equilibriumCurrent(double gap, double load, double phi) const {
  double hi = std::min(peakCurrent(gap), kPeakSearchMax);
  if (!(force(gap, hi, phi) >= load)) {
    throw std::domain_error("a load of " + std::to_string(load) + " N cannot be carried at gap " +
                            std::to_string(gap * 1e3) + " mm by one coil (force peaks at " +
                            std::to_string(force(gap, hi, phi)) + " N)");
  }
  double lo = 0.0;
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (force(gap, mid, phi) < load) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

double eddyFactorLead(double speed, double tau, double coil_length) {
  if (speed <= 0.0 || tau <= 0.0) return 1.0;
  const double r = speed * tau / coil_length;  // ratio of time constant to transit time
  return 1.0 - r * (1.0 - std::exp(-1.0 / r));
}

}  // namespace maglev::magnet
