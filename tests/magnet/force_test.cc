// Physics checks of the levitation force law (SPEC 2, paper eqs. 2, 4-6): the xi fit at the
// SPEC's sanity points, static and lift-off currents, the monotone saturation envelope, the
// deep-saturation and out-of-fit flags, the classic law and the eddy factor phi_lead(v).

#include "maglev/magnet/force.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <memory>
#include <limits>
#include <stdexcept>
#include <string>

#include "maglev/io/scenario.h"

namespace maglev::magnet {
namespace {

ForceParams paramsFor(const std::string& model) {
  ForceParams p;
  p.model = model;
  return p;
}

/// The fit's xi I^2 (unclamped, no envelope): what the envelope is built from.
double xiI2(const LevitationForce& f, double gap, double current) {
  return f.xi(gap, current) * current * current;
}

TEST(ForceLawXi, SanityPointsOfSpec) {
  const LevitationForce f(paramsFor("saturation"));
  EXPECT_NEAR(f.xi(0.010, 30.0), 0.8076, 5e-4);
  EXPECT_NEAR(f.xi(0.015, 40.0), 0.8924, 5e-4);
  // xi exceeds 1 over much of the domain and must not be clamped.
  EXPECT_NEAR(f.xi(0.010, 10.0), 1.085, 5e-4);
  EXPECT_GT(f.xi(0.010, 10.0), 1.0);
}

TEST(ForceLawXi, CoilConstant) {
  const LevitationForce f(paramsFor("saturation+eddy"));
  EXPECT_NEAR(f.k(), 5.49653e-4, 5e-9);  // mu0 N^2 A / 4, N = 270, A = 0.024 m^2
}

TEST(ForceLawEquilibrium, SinglePointStaticCurrentAt10mm) {
  const LevitationForce f(paramsFor("saturation"));
  const double load = 750.0 * 9.81 / 2.0;  // two coils in series carry m g
  const double i0 = f.equilibriumCurrent(0.010, load);
  EXPECT_NEAR(i0, 28.4, 0.05);
  EXPECT_NEAR(f.force(0.010, i0, 1.0), load, 1e-6 * load);
}

TEST(ForceLawEquilibrium, VehicleCoilStaticAndLiftOffCurrents) {
  const LevitationForce f(paramsFor("saturation"));
  const double load = (16770.0 + 10.0 * 1000.0) * 9.81 / 40.0;  // 6565 N per coil
  EXPECT_NEAR(load, 6565.0, 0.5);
  const double i0 = f.equilibriumCurrent(0.010, load);
  EXPECT_NEAR(i0, 43.0, 0.1);
  EXPECT_NEAR(f.force(0.010, i0, 1.0), load, 1e-6 * load);
  const double lift = f.equilibriumCurrent(0.020, load);
  EXPECT_NEAR(lift, 84.0, 1.0);
  // The eddy factor needs more current for the same load; a load past the peak cannot be carried.
  EXPECT_GT(f.equilibriumCurrent(0.010, load, 0.8), i0);
  EXPECT_THROW(f.equilibriumCurrent(0.005, 1e6), std::domain_error);
}

TEST(ForceLawEnvelope, FiniteNonNegativeAndMonotoneInCurrent) {
  const LevitationForce f(paramsFor("saturation"));
  int checked = 0;
  for (double gap_mm = 1.0; gap_mm <= 40.0 + 1e-9; gap_mm += 0.25) {
    const double gap = gap_mm * 1e-3;
    double prev = 0.0;
    for (int k = 0; k <= 20000; ++k) {
      const double cur = 0.01 * k;  // 0..200 A
      const double force = f.force(gap, cur, 1.0);
      ASSERT_TRUE(std::isfinite(force)) << "gap " << gap_mm << " mm, I " << cur << " A";
      ASSERT_GE(force, 0.0) << "gap " << gap_mm << " mm, I " << cur << " A";
      ASSERT_GE(force, prev) << "force falls as current rises at gap " << gap_mm << " mm, I "
                             << cur << " A";
      prev = force;
      ++checked;
    }
  }
  EXPECT_GT(checked, 3000000);
}

/// Largest |F(x + h) - F(x)| over a uniform walk of [lo, hi] with step h.
template <class F>
double maxStepChange(F&& fn, double lo, double hi, double h) {
  double worst = 0.0, prev = fn(lo);
  const auto n = static_cast<long long>(std::llround((hi - lo) / h));
  for (long long i = 1; i <= n; ++i) {
    const double v = fn(lo + static_cast<double>(i) * h);
    worst = std::max(worst, std::abs(v - prev));
    prev = v;
  }
  return worst;
}

TEST(ForceLawEnvelope, ContinuousInCurrentAndGap) {
  // A continuous (Lipschitz) function: refining the walk ten times cuts the largest step change
  // about ten times. A jump J keeps the largest step change >= J at every resolution.
  const LevitationForce f(paramsFor("saturation"));
  for (double gap_mm : {1.0, 3.0, 4.2, 5.0, 7.9, 10.0, 15.0, 25.0, 40.0}) {
    const double gap = gap_mm * 1e-3;
    auto in_current = [&](double cur) { return f.force(gap, cur, 1.0); };
    const double coarse = maxStepChange(in_current, 0.0, 200.0, 0.01);
    const double fine = maxStepChange(in_current, 0.0, 200.0, 0.001);
    EXPECT_LT(fine, 0.2 * coarse) << "force jumps in I at gap " << gap_mm << " mm";
  }
  for (double cur : {0.0, 5.0, 28.4, 43.0, 68.0, 84.0, 100.0, 126.0, 150.0, 200.0}) {
    auto in_gap = [&](double gap) { return f.force(gap, cur, 1.0); };
    const double coarse = maxStepChange(in_gap, 1e-3, 40e-3, 1e-6);
    const double fine = maxStepChange(in_gap, 1e-3, 40e-3, 1e-7);
    if (coarse == 0.0) continue;  // I = 0: no force anywhere
    EXPECT_LT(fine, 0.2 * coarse) << "force jumps in the gap at I " << cur << " A";
  }
}

TEST(ForceLawEnvelope, ContinuousAcrossThePeakCurrent) {
  const LevitationForce f(paramsFor("saturation"));
  for (double gap_mm : {3.0, 5.0, 7.0, 10.0, 15.0, 20.0}) {
    const double gap = gap_mm * 1e-3;
    const double ip = f.peakCurrent(gap);
    ASSERT_TRUE(std::isfinite(ip)) << gap_mm;
    const double below = f.force(gap, ip * (1.0 - 1e-9), 1.0);
    const double above = f.force(gap, ip * (1.0 + 1e-9), 1.0);
    const double far_above = f.force(gap, ip * 1.5, 1.0);
    EXPECT_NEAR(below, above, 1e-6 * std::max(above, 1.0)) << gap_mm;
    // Past the peak the envelope is flat: the force stays at its peak value.
    EXPECT_DOUBLE_EQ(far_above, f.force(gap, ip, 1.0)) << gap_mm;
  }
}

TEST(ForceLawEnvelope, PeakCurrentMaximisesXiI2) {
  const LevitationForce f(paramsFor("saturation"));
  EXPECT_NEAR(f.peakCurrent(0.010), 126.0, 1.0);
  EXPECT_NEAR(f.peakCurrent(0.005), 68.0, 1.0);
  // The peak enters the 0-100 A range below a gap the SPEC gives as "~7.9 mm"; the fit puts it
  // at 7.74 mm (I_peak is nearly linear in the gap, 67.8 A at 5 mm and 126.5 A at 10 mm).
  EXPECT_LT(f.peakCurrent(0.0077), 100.0);
  EXPECT_GT(f.peakCurrent(0.0078), 100.0);
  EXPECT_GT(f.peakCurrent(0.0079), 100.0);
  double lo = 0.005, hi = 0.010;  // bisection for I_peak = 100 A (I_peak rises with the gap)
  for (int it = 0; it < 60; ++it) (f.peakCurrent(0.5 * (lo + hi)) < 100.0 ? lo : hi) = 0.5 * (lo + hi);
  EXPECT_NEAR(0.5 * (lo + hi), 7.74e-3, 0.05e-3);
  for (double gap_mm = 1.0; gap_mm < 40.0; gap_mm += 0.5)
    EXPECT_LT(f.peakCurrent(gap_mm * 1e-3), f.peakCurrent((gap_mm + 0.5) * 1e-3)) << gap_mm;
  for (double gap_mm : {2.0, 5.0, 7.9, 10.0, 12.5, 20.0}) {
    const double gap = gap_mm * 1e-3;
    const double ip = f.peakCurrent(gap);
    const double g_peak = xiI2(f, gap, ip);
    // Brute-force global maximum of the fit over 0-500 A on a 0.01 A grid.
    double best = -std::numeric_limits<double>::infinity(), best_i = 0.0;
    for (int k = 0; k <= 50000; ++k) {
      const double cur = 0.01 * k;
      const double g = xiI2(f, gap, cur);
      if (g > best) best = g, best_i = cur;
    }
    EXPECT_NEAR(ip, best_i, 0.05) << gap_mm;
    EXPECT_GE(g_peak, best * (1.0 - 1e-7)) << gap_mm;
  }
}

TEST(ForceLawFlags, DeepSaturationExactlyPastThePeak) {
  const LevitationForce f(paramsFor("saturation"));
  for (double gap_mm = 3.0; gap_mm <= 25.0; gap_mm += 0.5) {
    const double gap = gap_mm * 1e-3;
    const double ip = f.peakCurrent(gap);
    for (double cur = 0.0; cur <= 200.0; cur += 0.5) {
      ForceFlags fl;
      f.force(gap, cur, 1.0, &fl);
      ASSERT_EQ(fl.deep_saturation, cur > ip) << "gap " << gap_mm << " mm, I " << cur << " A";
    }
    ForceFlags below, above;
    f.force(gap, std::nextafter(ip, 0.0), 1.0, &below);
    f.force(gap, std::nextafter(ip, 1e9), 1.0, &above);
    EXPECT_FALSE(below.deep_saturation) << gap_mm;
    EXPECT_TRUE(above.deep_saturation) << gap_mm;
  }
  // At 10 mm the whole 0-100 A range is below the peak; at 5 mm 80 A is past it.
  ForceFlags fl;
  f.force(0.010, 100.0, 1.0, &fl);
  EXPECT_FALSE(fl.deep_saturation);
  f.force(0.005, 80.0, 1.0, &fl);
  EXPECT_TRUE(fl.deep_saturation);
}

TEST(ForceLawFlags, OutOfFitOutsideTheDeclaredDomain) {
  const LevitationForce f(paramsFor("saturation"));
  auto out = [&](double gap, double cur) {
    ForceFlags fl;
    f.force(gap, cur, 1.0, &fl);
    return fl.out_of_fit;
  };
  EXPECT_FALSE(out(0.010, 30.0));
  EXPECT_FALSE(out(0.005, 0.0));
  EXPECT_FALSE(out(0.025, 100.0));
  EXPECT_TRUE(out(0.0049, 30.0));
  EXPECT_TRUE(out(0.0251, 30.0));
  EXPECT_TRUE(out(0.010, 100.1));
  EXPECT_TRUE(out(0.010, -0.1));
  EXPECT_TRUE(out(0.002, 150.0));
}

TEST(ForceLawClassic, InverseSquareLaw) {
  const LevitationForce f(paramsFor("classic"));
  for (double gap : {0.005, 0.010, 0.020}) {
    for (double cur : {0.0, 10.0, 28.4, 100.0, 250.0}) {
      ForceFlags fl;
      fl.deep_saturation = fl.out_of_fit = true;
      const double force = f.force(gap, cur, 1.0, &fl);
      EXPECT_DOUBLE_EQ(force, f.k() * cur * cur / (gap * gap));
      EXPECT_FALSE(fl.deep_saturation);
    }
  }
  EXPECT_TRUE(std::isinf(f.peakCurrent(0.010)));
  EXPECT_FALSE(f.usesEddy());
}

TEST(ForceLawEddy, LeadingCoilFactor) {
  constexpr double tau = 3.5e-3, lc = 0.7;
  EXPECT_NEAR(eddyFactorLead(40.0, tau, lc), 0.80, 0.005);   // 144 km/h
  EXPECT_NEAR(eddyFactorLead(25.0, tau, lc), 0.875, 0.002);  // 90 km/h
  EXPECT_EQ(eddyFactorLead(0.0, tau, lc), 1.0);
  EXPECT_EQ(eddyFactorLead(40.0, 0.0, lc), 1.0);
  // Closed form of SPEC 2 and the expected trend: more loss at higher speed.
  const double r = 40.0 * tau / lc;
  EXPECT_NEAR(eddyFactorLead(40.0, tau, lc), 1.0 - r * (1.0 - std::exp(-1.0 / r)), 1e-15);
  double prev = 1.0;
  for (double v = 1.0; v <= 150.0; v += 1.0) {
    const double phi = eddyFactorLead(v, tau, lc);
    EXPECT_LT(phi, prev);
    EXPECT_GT(phi, 0.0);
    prev = phi;
  }
  // phi scales the force linearly.
  const LevitationForce f(paramsFor("saturation+eddy"));
  EXPECT_TRUE(f.usesEddy());
  EXPECT_NEAR(f.force(0.010, 30.0, 0.8), 0.8 * f.force(0.010, 30.0, 1.0), 1e-9);
}

// The batches (what the plants call) equal the coil-by-coil law bit for bit, flags included, for
// batches entirely below the envelope (the fast path without table lookups), batches with some
// coils past the peak, out-of-fit values, and every force model.
TEST(ForceLawBatch, EqualsCoilByCoilBitForBit) {
  for (const char* model : {"classic", "saturation", "saturation+eddy"}) {
    ForceParams p;
    p.model = model;
    const LevitationForce f(p);
    if (std::string(model) != "classic") {
      EXPECT_TRUE(f.peakRisesWithGap()) << "Table 1's I_peak should rise with the gap";
    }
    std::uint64_t state = 99;
    auto uniform = [&state](double lo, double hi) {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return lo + (hi - lo) * static_cast<double>(state >> 11) * 0x1.0p-53;
    };
    for (int batch = 0; batch < 400; ++batch) {
      constexpr int n = 40;
      double gap[n], cur[n], phi[n], out[n];
      bool deep[n], off[n];
      const double i_hi = batch % 3 == 0 ? 50.0 : (batch % 3 == 1 ? 250.0 : 1500.0);
      for (int i = 0; i < n; ++i) {
        gap[i] = uniform(batch % 5 == 0 ? 0.0 : 0.004, 0.024);
        cur[i] = uniform(batch % 7 == 0 ? -5.0 : 0.0, i_hi);
        phi[i] = i % 4 == 0 ? 0.8 : 1.0;
      }
      f.forces(gap, cur, phi, out, n, deep, off);
      double out2[n];
      f.forces(gap, cur, phi, out2, n);
      // The shared-state form (the single point's two coils) for coil 0's gap and current.
      double shared[n];
      ForceFlags shared_flags;
      f.forcesShared(gap[0], cur[0], phi, shared, n, &shared_flags);
      for (int i = 0; i < n; ++i) {
        ASSERT_EQ(shared[i], f.force(gap[0], cur[0], phi[i])) << model << " batch " << batch << " coil " << i;
      }
      ASSERT_EQ(shared_flags.deep_saturation, deep[0]) << model << " batch " << batch;
      ASSERT_EQ(shared_flags.out_of_fit, off[0]) << model << " batch " << batch;
      for (int i = 0; i < n; ++i) {
        ForceFlags fl;
        const double ref = f.force(gap[i], cur[i], phi[i], &fl);
        ASSERT_EQ(out[i], ref) << model << " batch " << batch << " coil " << i;
        ASSERT_EQ(out2[i], ref) << model << " batch " << batch << " coil " << i;
        ASSERT_EQ(deep[i], fl.deep_saturation) << model << " batch " << batch << " coil " << i;
        ASSERT_EQ(off[i], fl.out_of_fit) << model << " batch " << batch << " coil " << i;
      }
    }
  }
}


// Any batch length (the lanes' tail, more than one block of 64) and batches holding a NaN or an
// infinite gap or current: every coil still gets force() and its flags (a NaN force for a NaN
// input), whichever path the batch takes.
TEST(ForceLawBatch, AnyLengthAndNonFiniteInputsEqualCoilByCoil) {
  ForceParams p;
  const LevitationForce f(p);
  std::uint64_t state = 7;
  auto uniform = [&state](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  int slow_cases = 0;
  for (int n = 1; n <= 140; ++n) {
    for (int variant = 0; variant < 7; ++variant) {
      std::vector<double> gap(n), cur(n), phi(n, 1.0), out(n);
      for (int i = 0; i < n; ++i) gap[i] = uniform(0.006, 0.02), cur[i] = uniform(0.0, 40.0);
      const int at = (n * 5 + variant) % n;
      if (variant >= 1 && variant <= 3) gap[at] = bad[variant - 1];
      if (variant >= 4 && variant <= 6) cur[at] = bad[variant - 4];
      // Flag arrays (std::vector<bool> has no data()).
      std::unique_ptr<bool[]> deep(new bool[n]), off(new bool[n]);
      f.forces(gap.data(), cur.data(), phi.data(), out.data(), n, deep.get(), off.get());
      for (int i = 0; i < n; ++i) {
        ForceFlags fl;
        const double ref = f.force(gap[i], cur[i], phi[i], &fl);
        if (std::isnan(ref)) {
          ASSERT_TRUE(std::isnan(out[i])) << "n " << n << " variant " << variant << " coil " << i;
        } else {
          ASSERT_EQ(out[i], ref) << "n " << n << " variant " << variant << " coil " << i;
        }
        ASSERT_EQ(deep[i], fl.deep_saturation) << "n " << n << " variant " << variant << " coil " << i;
        ASSERT_EQ(off[i], fl.out_of_fit) << "n " << n << " variant " << variant << " coil " << i;
        slow_cases += fl.deep_saturation;
      }
    }
  }
  // +inf currents reach the envelope: the per-coil path was exercised.
  EXPECT_GT(slow_cases, 0);
}

}  // namespace
}  // namespace maglev::magnet
