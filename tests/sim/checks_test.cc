// The loop's vectorised per-step checks against their definitions, at every position of arrays
// of every length up to 70 (whole vectors and remainders of each clone's width).
#include "maglev/sim/checks.h"

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace maglev::sim {
namespace {

constexpr double kBound = 1e30;

TEST(LoopChecks, AnyBeyondFindsEveryBadValueAtEveryPosition) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(),
                        std::nextafter(kBound, 2 * kBound), -std::nextafter(kBound, 2 * kBound)};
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

// Bounds the loop never uses, defined as !(|v| <= bound): a negative or NaN bound puts every
// value beyond it, -0.0 acts as 0.0 (only zeros within), +inf lets only NaN through.
TEST(LoopChecks, AnyBeyondOddBoundsFollowTheDefinition) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const double values[] = {0.0, -0.0, 1e-300, -2.5, 1e300, inf, -inf, nan};
  for (double bound : {-1.0, nan, -0.0, 0.0, inf, 1e-300})
    for (int n = 1; n <= 20; ++n)
      for (double x : values) {
        std::vector<double> v(static_cast<std::size_t>(n), 0.0);
        v[n - 1] = x;
        bool expect = false;
        for (double y : v) expect = expect || !(std::abs(y) <= bound);
        EXPECT_EQ(detail::anyBeyond(v.data(), n, bound), expect) << bound << " " << n << " " << x;
        EXPECT_EQ(detail::beyondLoop(v.data(), n, bound), expect) << bound << " " << n << " " << x;
      }
  EXPECT_FALSE(detail::anyBeyond(nullptr, 0, -1.0));
}

// The inline forms (a few values: the single point) and the out-of-line ones (the vehicle).
TEST(LoopChecks, SizedFormsFindEveryBadValue) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        -std::numeric_limits<double>::infinity(), -3e30};
  std::array<double, 46> big{};
  std::array<double, 4> small{};
  EXPECT_FALSE(detail::beyond<46>(big.data(), kBound));
  EXPECT_FALSE(detail::beyond<4>(small.data(), kBound));
  small.fill(kBound);
  EXPECT_FALSE(detail::beyond<4>(small.data(), kBound));
  small.fill(0.0);
  for (double b : bad)
    for (int i = 0; i < 4; ++i) {
      big[45 - i] = b, small[i] = b;
      EXPECT_TRUE(detail::beyond<46>(big.data(), kBound)) << b << " " << i;
      EXPECT_TRUE(detail::beyond<4>(small.data(), kBound)) << b << " " << i;
      big[45 - i] = small[i] = 0.0;
    }
  // eventOn: the single point's 2 coils and 1 unit (inline), the vehicle's 40 and 20.
  std::array<plant::Contact, 40> contact{};
  std::array<bool, 40> deep{}, fit{};
  std::array<double, 20> cur;
  cur.fill(50.0);
  auto small_on = [&] {
    return detail::eventOn<2, 1>(contact.data(), deep.data(), fit.data(), cur.data(), 100.0);
  };
  auto big_on = [&] {
    return detail::eventOn<40, 20>(contact.data(), deep.data(), fit.data(), cur.data(), 100.0);
  };
  EXPECT_FALSE(small_on());
  EXPECT_FALSE(big_on());
  contact[1] = plant::Contact::rail;
  EXPECT_TRUE(small_on());
  EXPECT_TRUE(big_on());
  contact[1] = plant::Contact::none;
  deep[0] = true;
  EXPECT_TRUE(small_on());
  deep[0] = false;
  fit[1] = true;
  EXPECT_TRUE(small_on());
  fit[1] = false;
  cur[0] = 0.0;
  EXPECT_TRUE(small_on());
  cur[0] = 100.0;
  EXPECT_TRUE(small_on());
  cur[0] = 50.0;
  fit[39] = true;  // beyond the single point's coils: only the vehicle's test sees it
  EXPECT_FALSE(small_on());
  EXPECT_TRUE(big_on());
}

TEST(LoopChecks, AnyEventOnFindsEveryConditionAtEveryCoilAndUnit) {
  constexpr double kImax = 100.0;
  for (int coils = 1; coils <= 70; ++coils) {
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


// The window statistics' clone (unitWindowPairs) against metrics::Stat's definitions, written
// out per unit here: every length 1-41 (whole vectors and remainders), currents at and past
// both limits, NaN gaps and currents (a NaN never becomes the largest value).
TEST(LoopChecks, UnitWindowPairsMatchTheStatisticsUnitByUnit) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double target = 0.010, current_max = 90.0;
  for (int units = 1; units <= 41; ++units) {
    std::vector<double> gap(2 * static_cast<std::size_t>(units)), cur(units);
    const std::size_t nu = static_cast<std::size_t>(units);
    std::vector<double> em(nu, 0.0), es(nu, 0.0), cm(nu, 0.0), cs(nu, 0.0);
    std::vector<long long> al(nu, 0);
    std::vector<double> rem(nu, 0.0), res(nu, 0.0), rcm(nu, 0.0), rcs(nu, 0.0);
    std::vector<long long> ral(nu, 0);
    for (int step = 0; step < 7; ++step) {
      for (int u = 0; u < units; ++u) {
        const int k = u * 7 + step * 3;
        gap[2 * u] = 0.010 + 1e-4 * ((k % 11) - 5);
        gap[2 * u + 1] = 0.009 + 1e-4 * (k % 7);
        if (k % 17 == 0) gap[2 * u + 1] = nan;
        const double pattern[] = {45.0, current_max, 0.0, -1.0, 95.0, nan, 12.5};
        cur[u] = pattern[k % 7];
      }
      detail::unitWindowPairs(gap.data(), cur.data(), units, target, current_max,
                              {em.data(), es.data(), cm.data(), cs.data(), al.data()});
      for (int u = 0; u < units; ++u) {  // the reference, one unit at a time
        const double e = (gap[2 * u] + gap[2 * u + 1]) / 2 - target, i = cur[u];
        if (std::abs(e) > rem[u]) rem[u] = std::abs(e);
        res[u] += e * e;
        if (std::abs(i) > rcm[u]) rcm[u] = std::abs(i);
        rcs[u] += i * i;
        if (i >= current_max || i <= 0.0) ++ral[u];
      }
    }
    for (int u = 0; u < units; ++u) {
      // Compared as bits (NaN sums equal NaN sums).
      auto same = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
      EXPECT_TRUE(same(em[u], rem[u])) << units << " " << u << " " << em[u] << " " << rem[u];
      EXPECT_TRUE(same(es[u], res[u])) << units << " " << u;
      EXPECT_TRUE(same(cm[u], rcm[u])) << units << " " << u;
      EXPECT_TRUE(same(cs[u], rcs[u])) << units << " " << u;
      EXPECT_EQ(al[u], ral[u]) << units << " " << u;
    }
  }
}

}  // namespace
}  // namespace maglev::sim
