#include "maglev/magnet/force.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <deque>
#include <mutex>
#include <utility>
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
  if (model_ == ForceModel::classic) {
    peak_table_.fill(std::numeric_limits<double>::infinity());
  } else {
    // The table depends on the fit's coefficients only; reproduce and sweeps build the same law
    // for many runs, so tables are remembered per process (the last few), identical either way.
    static std::mutex mu;
    static std::deque<std::pair<std::array<double, 11>, std::array<double, kPeakTableSize>>> cache;
    bool found = false;
    {
      std::lock_guard<std::mutex> lock(mu);
      for (const auto& e : cache)
        if (e.first == p_) peak_table_ = e.second, found = true;
    }
    if (!found) {
      buildPeakTable();
      std::lock_guard<std::mutex> lock(mu);
      cache.emplace_back(p_, peak_table_);
      if (cache.size() > 4) cache.pop_front();
    }
  }
  peak_monotone_ = model_ != ForceModel::classic;
  for (int i = 1; i < kPeakTableSize; ++i) peak_monotone_ = peak_monotone_ && !(peak_table_[i] < peak_table_[i - 1]);
}

void LevitationForce::buildPeakTable() {
  for (int i = 0; i < kPeakTableSize; ++i) {
    const double gap = table_gap0_ + i * table_dgap_;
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

namespace {

/// Smallest gap and largest current of m coils, and whether any value is NaN or infinite
/// (then the extremes are not to be used). Reduced in independent lanes: a serial min/max chain
/// over the coils cost more than the rational law itself. Same extremes as a serial scan when
/// no value is NaN (min and max do not depend on the order then). NaN or infinite is found on
/// the bit patterns: the largest magnitude pattern (sign cleared) reaches +inf's exactly then
/// (magnitudeBits, maglev/simd.h).

/// The scalar part of extremes(): folds coils [i, m) into the running smallest gap l, largest
/// current h and largest magnitude pattern k, and gives the result.
inline bool extremesTail(const double* g, const double* c, int i, int m, double l, double h,
                         std::uint64_t k, double& g_lo, double& c_hi) {
  for (; i < m; ++i) {
    l = g[i] < l ? g[i] : l, h = c[i] > h ? c[i] : h;
    const std::uint64_t a = magnitudeBits(g[i]), b = magnitudeBits(c[i]);
    k = a > k ? a : k, k = b > k ? b : k;
  }
  g_lo = l, c_hi = h;
  return k >= kInfBits;  // some value is NaN or infinite
}

#if defined(__GNUC__) && !defined(__clang__)
MAGLEV_TARGET_CLONES bool extremes(const double* g, const double* c, int m, double& g_lo,
                                   double& c_hi) {
  // GCC vector extension, 4 lanes. 8 lanes measured about 1 % slower in whole runs (and the
  // function's share of the profile rose 3.8 -> 5.2 %), probably because one AVX-512 load then
  // spans two of the kinematics' 4-coil stores of the gaps and cannot be forwarded from them.
  constexpr int kLanes = 4;
  typedef double V __attribute__((vector_size(8 * kLanes)));
  typedef std::uint64_t U __attribute__((vector_size(8 * kLanes)));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  V lo, hi;
  U top = {}, mag;
  for (int j = 0; j < kLanes; ++j) lo[j] = kInf, hi[j] = -kInf, mag[j] = kMagnitudeMask;
  int i = 0;
  for (; i + kLanes <= m; i += kLanes) {
    V gv, cv;
    std::memcpy(&gv, g + i, sizeof gv);
    std::memcpy(&cv, c + i, sizeof cv);
    lo = gv < lo ? gv : lo;
    hi = cv > hi ? cv : hi;
    U gu, cu;  // the same values as integers (a std::bit_cast of a vector trips -Wpsabi)
    std::memcpy(&gu, &gv, sizeof gu);
    std::memcpy(&cu, &cv, sizeof cu);
    const U ga = gu & mag, ca = cu & mag;
    top = ga > top ? ga : top;
    top = ca > top ? ca : top;
  }
  double l = kInf, h = -kInf;
  std::uint64_t k = 0;
  for (int j = 0; j < kLanes; ++j)
    l = lo[j] < l ? lo[j] : l, h = hi[j] > h ? hi[j] : h, k = top[j] > k ? top[j] : k;
  return extremesTail(g, c, i, m, l, h, k, g_lo, c_hi);
}
#else
bool extremes(const double* g, const double* c, int m, double& g_lo, double& c_hi) {
  const double inf = std::numeric_limits<double>::infinity();
  return extremesTail(g, c, 0, m, inf, -inf, 0, g_lo, c_hi);
}
#endif

/// The saturated law over arrays: d = gap already floored at the minimum gap, c = current
/// already limited to the envelope. The same functions as the one-coil law, so every clone
/// gives its bits.
MAGLEV_TARGET_CLONES void saturatedBatch(const double* p, double k, const double* d_in,
                                        const double* c_in, const double* phi, double* out, int n) {
  for (int i = 0; i < n; ++i) {
    double num, den;
    LevitationForce::xiParts(p, d_in[i], c_in[i], num, den);
    out[i] = LevitationForce::saturatedFrom(num, den, d_in[i], c_in[i], phi[i], k);
  }
}

}  // namespace

MAGLEV_TARGET_CLONES void LevitationForce::forces(const double* gap, const double* current, const double* phi,
                             double* out, int n, bool* deep, bool* out_of_fit) const {
  if (model_ == ForceModel::classic) {
    for (int i = 0; i < n; ++i) out[i] = classicForce(minGap(gap[i]), current[i]);
    if (deep) {
      for (int i = 0; i < n; ++i) deep[i] = false, out_of_fit[i] = false;
    }
    return;
  }
  constexpr int kBlock = 64;
  double d[kBlock], c[kBlock];
  for (int b = 0; b < n; b += kBlock) {
    const int m = n - b < kBlock ? n - b : kBlock;
    const double* gb = gap + b;
    const double* cb = current + b;
    for (int i = 0; i < m; ++i) d[i] = minGap(gb[i]);
    // I_peak rises with the gap (checked when the table is built): when even the smallest
    // gap's peak is above every current, no coil reaches the envelope and the table lookups
    // are skipped (the same values: min(I, I_peak) = I). A NaN or infinite gap or current sends
    // the block to the per-coil path.
    double g_lo, c_hi;
    const bool non_finite = extremes(gb, cb, m, g_lo, c_hi);
    const double* cur_in = c;
    if (!non_finite && peak_monotone_ && c_hi < peakCurrent(minGap(g_lo))) {
      cur_in = cb;  // no coil is limited: the currents as given
      if (deep) {
        for (int i = 0; i < m; ++i) deep[b + i] = false;
      }
    } else {
      for (int i = 0; i < m; ++i) {
        const double peak = peakCurrent(d[i]), cur = cb[i];
        c[i] = cur > peak ? peak : cur;  // as force(): a NaN current stays NaN
        if (deep) deep[b + i] = cur > peak;
      }
    }
    saturatedBatch(p_.data(), k_, d, cur_in, phi + b, out + b, m);
    if (deep) {
      // | not ||: no branches, so the loop vectorises (the same flags).
      const double g_min = gap_min_, g_max = gap_max_, c_max = current_max_;
      for (int i = 0; i < m; ++i) {
        const double g = gap[b + i], cur = current[b + i];
        out_of_fit[b + i] = (g < g_min) | (g > g_max) | (cur < 0.0) | (cur > c_max);
      }
    }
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
