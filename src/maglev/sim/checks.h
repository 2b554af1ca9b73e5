#pragma once
/// The per-step checks of the simulation loop over plain arrays, out of line so that they are
/// compiled for the CPU's vector width (MAGLEV_TARGET_CLONES): `simulate` is a template
/// instantiated in the baseline's SSE2, where the same loops ran one or two values at a time.

#include <cmath>

#include "maglev/plant/common.h"

namespace maglev::sim::detail {

/// The checks' loops, branch-free so that they vectorise; the out-of-line clones below and the
/// inline forms for a few values share them.
/// True when some |v[i]| > bound or v[i] is not finite (!(|v| <= bound) is true for NaN).
[[gnu::always_inline]] inline bool beyondLoop(const double* v, int n, double bound) {
  int bad = 0;
  for (int i = 0; i < n; ++i) bad |= static_cast<int>(!(std::abs(v[i]) <= bound));
  return bad != 0;
}

/// True when some coil is in contact (contact[i] != 0), deeply saturated or outside the fit, or
/// some unit's current is at a limit (current >= current_max or <= 0): the events' "anything
/// on" test.
[[gnu::always_inline]] inline bool eventOnLoop(const plant::Contact* contact, const bool* deep,
                                               const bool* out_of_fit, int coils,
                                               const double* current, int units,
                                               double current_max) {
  int on = 0;
  for (int c = 0; c < coils; ++c)
    on |= static_cast<int>(contact[c]) | static_cast<int>(deep[c]) | static_cast<int>(out_of_fit[c]);
  for (int u = 0; u < units; ++u)
    on |= static_cast<int>(current[u] >= current_max) | static_cast<int>(current[u] <= 0.0);
  return on != 0;
}

/// beyondLoop and eventOnLoop compiled for the CPU's vector width (checks.cc).
bool anyBeyond(const double* v, int n, double bound);
bool anyEventOn(const plant::Contact* contact, const bool* deep, const bool* out_of_fit, int coils,
                const double* current, int units, double current_max);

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

}  // namespace maglev::sim::detail
