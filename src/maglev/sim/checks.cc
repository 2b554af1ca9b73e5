#include "maglev/sim/checks.h"

#include "maglev/simd.h"

namespace maglev::sim::detail {

MAGLEV_TARGET_CLONES bool anyBeyond(const double* v, int n, double bound) {
  return beyondLoop(v, n, bound);
}

MAGLEV_TARGET_CLONES bool anyEventOn(const plant::Contact* contact, const bool* deep,
                                     const bool* out_of_fit, int coils, const double* current,
                                     int units, double current_max) {
  return eventOnLoop(contact, deep, out_of_fit, coils, current, units, current_max);
}

}  // namespace maglev::sim::detail
