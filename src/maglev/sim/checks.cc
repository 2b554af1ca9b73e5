#include "maglev/sim/checks.h"

#include <cmath>

#include "maglev/simd.h"

namespace maglev::sim::detail {

MAGLEV_TARGET_CLONES bool anyBeyond(const double* v, int n, double bound) {
  // Branch-free over the whole array (n is small: 46 states at most), so the loop vectorises;
  // !(|v| <= bound) is true for NaN.
  int bad = 0;
  for (int i = 0; i < n; ++i) bad |= static_cast<int>(!(std::abs(v[i]) <= bound));
  return bad != 0;
}

MAGLEV_TARGET_CLONES bool anyEventOn(const plant::Contact* contact, const bool* deep,
                                     const bool* out_of_fit, int coils, const double* current,
                                     int units, double current_max) {
  int on = 0;
  for (int c = 0; c < coils; ++c)
    on |= static_cast<int>(contact[c]) | static_cast<int>(deep[c]) | static_cast<int>(out_of_fit[c]);
  for (int u = 0; u < units; ++u)
    on |= static_cast<int>(current[u] >= current_max) | static_cast<int>(current[u] <= 0.0);
  return on != 0;
}

}  // namespace maglev::sim::detail
