// The loop's vectorised per-step checks against their definitions, at every position of arrays
// of every length up to 70 (whole vectors and remainders of each clone's width).
#include "maglev/sim/checks.h"

#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace maglev::sim {
namespace {

constexpr double kBound = 1e30;

TEST(LoopChecks, AnyBeyondFindsEveryBadValueAtEveryPosition) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(), 2e30, -1.0000001e30};
  for (int n = 0; n <= 70; ++n) {
    std::vector<double> v(static_cast<std::size_t>(n), 0.0);
    for (int i = 0; i < n; ++i) v[i] = (i % 3 - 1) * 1e29;  // finite, within the bound
    EXPECT_FALSE(detail::anyBeyond(v.data(), n, kBound)) << n;
    if (n > 0) {
      v[0] = kBound, v[n - 1] = -kBound;  // the bound itself is allowed
      EXPECT_FALSE(detail::anyBeyond(v.data(), n, kBound)) << n;
    }
    for (int i = 0; i < n; ++i)
      for (double b : bad) {
        const double keep = v[i];
        v[i] = b;
        EXPECT_TRUE(detail::anyBeyond(v.data(), n, kBound)) << n << " " << i << " " << b;
        v[i] = keep;
      }
  }
}

TEST(LoopChecks, SizedBeyondMatchesOutOfLineOnSmallAndLargeArrays) {
  std::array<double, 46> big{};
  std::array<double, 4> small{};
  EXPECT_FALSE(detail::beyond<46>(big.data(), kBound));
  EXPECT_FALSE(detail::beyond<4>(small.data(), kBound));
  big[45] = std::numeric_limits<double>::quiet_NaN();
  small[3] = -3e30;
  EXPECT_TRUE(detail::beyond<46>(big.data(), kBound));
  EXPECT_TRUE(detail::beyond<4>(small.data(), kBound));
}

TEST(LoopChecks, AnyEventOnFindsEveryConditionAtEveryCoilAndUnit) {
  constexpr double kImax = 100.0;
  for (int coils = 1; coils <= 70; coils += 3) {
    const int units = (coils + 1) / 2;
    std::vector<plant::Contact> contact(static_cast<std::size_t>(coils), plant::Contact::none);
    std::array<bool, 70> deep{}, fit{};  // (std::vector<bool> has no bool array)
    std::vector<double> cur(static_cast<std::size_t>(units), 50.0);
    auto on = [&] {
      return detail::anyEventOn(contact.data(), deep.data(), fit.data(), coils, cur.data(), units,
                                kImax);
    };
    EXPECT_FALSE(on()) << coils;
    for (int c = 0; c < coils; ++c) {
      for (plant::Contact k : {plant::Contact::skid, plant::Contact::rail}) {
        contact[c] = k;
        EXPECT_TRUE(on()) << coils << " " << c;
        contact[c] = plant::Contact::none;
      }
      deep[c] = true;
      EXPECT_TRUE(on()) << coils << " " << c;
      deep[c] = false;
      fit[c] = true;
      EXPECT_TRUE(on()) << coils << " " << c;
      fit[c] = false;
    }
    for (int u = 0; u < units; ++u) {
      for (double i : {kImax, 2 * kImax, 0.0, -1.0}) {
        cur[u] = i;
        EXPECT_TRUE(on()) << coils << " " << u << " " << i;
      }
      cur[u] = std::nextafter(kImax, 0.0);  // just below the limit: off
      EXPECT_FALSE(on()) << coils << " " << u;
      cur[u] = 50.0;
    }
    EXPECT_FALSE(on()) << coils;
  }
}

}  // namespace
}  // namespace maglev::sim
