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

MAGLEV_TARGET_CLONES void unitWindowPairs(const double* gap, const double* current, int units,
                                          double target, double current_max, const UnitWindow& w) {
  unitWindowLoop<2>(gap, current, units, target, current_max, w.err_max, w.err_sq, w.cur_max,
                    w.cur_sq, w.at_limit);
}

}  // namespace maglev::sim::detail
