#pragma once
/// The per-step checks of the simulation loop over plain arrays, out of line so that they are
/// compiled for the CPU's vector width (MAGLEV_TARGET_CLONES): `simulate` is a template
/// instantiated in the baseline's SSE2, where the same loops ran one or two values at a time.

#include <cmath>
#include <cstdint>

#include "maglev/plant/common.h"
#include "maglev/simd.h"

namespace maglev::sim::detail {

/// The checks' loops, branch-free so that they vectorise; the out-of-line clones below and the
/// inline forms for a few values share them.
/// True when some |v[i]| > bound or v[i] is not finite (!(|v| <= bound), true for NaN), computed
/// on the bit patterns: for doubles >= 0 the IEEE order is the order of their patterns as
/// unsigned integers, and every NaN with its sign cleared lies above +inf. So the test is the
/// largest |v| pattern (an unsigned max reduction: in the AVX-512 clone 3 instructions per 8
/// values; AVX2 has no unsigned 64-bit max and takes a few more) against
/// the bound's. A negative or NaN bound makes every value beyond it, as !(|v| <= bound) does.
[[gnu::always_inline]] inline bool beyondLoop(const double* v, int n, double bound) {
  if (!(bound >= 0.0)) return n > 0;
  const std::uint64_t limit = magnitudeBits(bound);  // -0.0 as 0.0
  std::uint64_t top = 0;
  for (int i = 0; i < n; ++i) {
    const std::uint64_t a = magnitudeBits(v[i]);
    top = a > top ? a : top;
  }
  return top > limit;
}

/// True when some coil is in contact (contact[i] != 0), deeply saturated or outside the fit, or
/// some unit's current is at a limit (current >= current_max or <= 0): the events' "anything
/// on" test. The coils' flags are ORed as bytes (64 coils per AVX-512 instruction).
[[gnu::always_inline]] inline bool eventOnLoop(const plant::Contact* contact, const bool* deep,
                                               const bool* out_of_fit, int coils,
                                               const double* current, int units,
                                               double current_max) {
  std::uint8_t flags = 0;
  for (int c = 0; c < coils; ++c)
    flags |= static_cast<std::uint8_t>(static_cast<std::uint8_t>(contact[c]) | deep[c] | out_of_fit[c]);
  int on = 0;
  for (int u = 0; u < units; ++u)
    on |= static_cast<int>(current[u] >= current_max) | static_cast<int>(current[u] <= 0.0);
  return (flags | on) != 0;
}

/// Per-unit window statistics of one step (metrics::Stat::add, unit by unit): unit u's gap is
/// the mean of its coils CoilsPerUnit u .. CoilsPerUnit u + CoilsPerUnit - 1; its error from
/// `target` and its current update the largest magnitudes, the sums of squares and the count of
/// steps at a current limit.
struct UnitWindow {
  double* err_max;
  double* err_sq;
  double* cur_max;
  double* cur_sq;
  long long* at_limit;
};
/// The loop; every array distinct (restrict parameters: GCC does not vectorise it otherwise).
template <int CoilsPerUnit>
[[gnu::always_inline]] inline void unitWindowLoop(
    const double* __restrict gap, const double* __restrict current, int units, double target,
    double current_max, double* __restrict err_max, double* __restrict err_sq,
    double* __restrict cur_max, double* __restrict cur_sq, long long* __restrict at_limit) {
  for (int u = 0; u < units; ++u) {
    double g = 0.0;
    for (int k = 0; k < CoilsPerUnit; ++k) g += gap[CoilsPerUnit * u + k];
    g /= CoilsPerUnit;
    const double e = g - target, i = current[u];
    const double ae = std::abs(e), ai = std::abs(i);
    err_max[u] = ae > err_max[u] ? ae : err_max[u];
    err_sq[u] += e * e;
    cur_max[u] = ai > cur_max[u] ? ai : cur_max[u];
    cur_sq[u] += i * i;
    at_limit[u] += (i >= current_max || i <= 0.0) ? 1LL : 0LL;
  }
}

/// beyondLoop, eventOnLoop and unitWindowLoop<2> compiled for the CPU's vector width
/// (checks.cc).
bool anyBeyond(const double* v, int n, double bound);
bool anyEventOn(const plant::Contact* contact, const bool* deep, const bool* out_of_fit, int coils,
                const double* current, int units, double current_max);
void unitWindowPairs(const double* gap, const double* current, int units, double target,
                     double current_max, const UnitWindow& w);

/// anyBeyond for an array of compile-time size N: inline for a few values (the single point,
/// where the out-of-line call costs more than the loop), the vectorised clone for the vehicle.
template <int N>
bool beyond(const double* v, double bound) {
  if constexpr (N > 8) {
    return anyBeyond(v, N, bound);
  } else {
    return beyondLoop(v, N, bound);
  }
}

/// anyEventOn for compile-time sizes, inline for a few coils (as beyond()).
template <int Coils, int Units>
bool eventOn(const plant::Contact* contact, const bool* deep, const bool* out_of_fit,
             const double* current, double current_max) {
  if constexpr (Coils > 8) {
    return anyEventOn(contact, deep, out_of_fit, Coils, current, Units, current_max);
  } else {
    return eventOnLoop(contact, deep, out_of_fit, Coils, current, Units, current_max);
  }
}

/// The window statistics of Units units of CoilsPerUnit coils: the clone for many units of
/// two coils (the vehicle), inline otherwise (as beyond()).
template <int Units, int CoilsPerUnit>
void unitWindow(const double* gap, const double* current, double target, double current_max,
                const UnitWindow& w) {
  if constexpr (Units > 8 && CoilsPerUnit == 2) {
    unitWindowPairs(gap, current, Units, target, current_max, w);
  } else {
    unitWindowLoop<CoilsPerUnit>(gap, current, Units, target, current_max, w.err_max, w.err_sq,
                                 w.cur_max, w.cur_sq, w.at_limit);
  }
}

}  // namespace maglev::sim::detail
