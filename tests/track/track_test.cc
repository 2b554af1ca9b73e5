// Track input (SPEC 6): sine irregularity, raised-cosine onset, the paper's vertical curve and
// the random profile as seen through Track (seeds, peak scaling, left/right rails).

#include "maglev/track/track.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "maglev/io/scenario.h"

namespace maglev::track {
namespace {

constexpr double kPi = std::numbers::pi;

TrackParams sineParams(double onset) {
  TrackParams p;
  p.speed = 40.0;
  p.irregularity.type = "sine";
  p.irregularity.amplitude = 0.003;
  p.irregularity.wavelength = 23.0;
  p.irregularity.onset_length = onset;
  return p;
}

TrackParams curveParams() {
  TrackParams p;
  p.speed = 25.0;
  p.irregularity.type = "none";
  p.curve.type = "vertical";
  p.curve.start = 50.0;
  p.curve.radius = 1000.0;
  p.curve.transition_length = 70.0;
  p.curve.grade_length = 140.0;
  return p;
}

TEST(TrackSine, ValueAndSlopeAtPoints) {
  const Track trk(sineParams(0.0), -10.0, 500.0);
  const double a = 0.003, kw = 2.0 * kPi / 23.0;
  for (double s : {0.0, 1.0, 5.75, 11.5, 17.25, 23.0, 100.3, 444.4}) {
    double z, dz;
    trk.irregularity(0, s, z, dz);
    EXPECT_NEAR(z, a * std::sin(kw * s), 1e-15) << s;
    EXPECT_NEAR(dz, a * kw * std::cos(kw * s), 1e-15) << s;
    double zr, dzr;
    trk.irregularity(1, s, zr, dzr);
    EXPECT_EQ(zr, z) << "a sine is the same under both rails";
  }
  // Quarter wavelength: the crest, slope zero.
  double z, dz;
  trk.irregularity(0, 23.0 / 4.0, z, dz);
  EXPECT_NEAR(z, a, 1e-15);
  EXPECT_NEAR(dz, 0.0, 1e-15);
}

TEST(TrackSine, ZeroBeforeTheTrackStarts) {
  const Track trk(sineParams(0.0), -100.0, 500.0);
  for (double s : {-100.0, -11.5, -5.75, -1e-9}) {
    double z = 1.0, dz = 1.0;
    trk.irregularity(0, s, z, dz);
    EXPECT_EQ(z, 0.0) << s;
    EXPECT_EQ(dz, 0.0) << s;
    trk.rail(0, s, z, dz);
    EXPECT_EQ(z, 0.0) << s;
  }
  // The reference point reaches s = 0 at t = t_track.
  EXPECT_DOUBLE_EQ(trk.position(1.0), 0.0);
  EXPECT_DOUBLE_EQ(trk.position(2.0), 40.0);
  EXPECT_DOUBLE_EQ(trk.position(0.0), -40.0);
}

TEST(TrackOnset, RaisedCosineIsSmooth) {
  const double len = 10.0;
  double w, dw;
  onsetWeight(-1.0, len, w, dw);
  EXPECT_EQ(w, 0.0);
  EXPECT_EQ(dw, 0.0);
  onsetWeight(0.0, len, w, dw);
  EXPECT_EQ(w, 0.0);
  EXPECT_NEAR(dw, 0.0, 1e-15);  // w' continuous at 0
  onsetWeight(len, len, w, dw);
  EXPECT_EQ(w, 1.0);
  EXPECT_EQ(dw, 0.0);
  onsetWeight(5.0, len, w, dw);
  EXPECT_NEAR(w, 0.5, 1e-15);
  EXPECT_NEAR(dw, kPi / (2.0 * len), 1e-15);  // steepest in the middle
  // w and w' continuous at both ends (left and right limits agree).
  const double e = 1e-7;
  double wl, dwl, wr, dwr;
  onsetWeight(len - e, len, wl, dwl);
  onsetWeight(len + e, len, wr, dwr);
  EXPECT_NEAR(wl, wr, 1e-12);
  EXPECT_NEAR(dwl, dwr, 1e-7);
  onsetWeight(-e, len, wl, dwl);
  onsetWeight(e, len, wr, dwr);
  EXPECT_NEAR(wl, wr, 1e-12);
  EXPECT_NEAR(dwl, dwr, 1e-7);
  // w' is the derivative of w; w rises monotonically from 0 to 1.
  double prev = -1.0;
  for (double s = 0.0; s <= len; s += 0.05) {
    double w1, w2, d1, d2;
    onsetWeight(s - 1e-6, len, w1, d1);
    onsetWeight(s + 1e-6, len, w2, d2);
    onsetWeight(s, len, w, dw);
    if (s > 1e-6 && s < len - 1e-6) {
      EXPECT_NEAR(dw, (w2 - w1) / 2e-6, 1e-7) << s;
    }
    EXPECT_GE(w, prev) << s;
    prev = w;
  }
  // length 0 disables the onset.
  onsetWeight(0.1, 0.0, w, dw);
  EXPECT_EQ(w, 1.0);
  EXPECT_EQ(dw, 0.0);
}

TEST(TrackOnset, TaperedSineSlopeMatchesValue) {
  const Track trk(sineParams(10.0), -10.0, 100.0);
  const double a = 0.003, kw = 2.0 * kPi / 23.0;
  for (double s = 0.05; s < 30.0; s += 0.37) {
    double z, dz, zm, dzm, zp, dzp;
    trk.irregularity(0, s, z, dz);
    trk.irregularity(0, s - 1e-6, zm, dzm);
    trk.irregularity(0, s + 1e-6, zp, dzp);
    EXPECT_NEAR(dz, (zp - zm) / 2e-6, 1e-9) << s;
    double w, dw;
    onsetWeight(s, 10.0, w, dw);
    EXPECT_NEAR(z, w * a * std::sin(kw * s), 1e-15) << s;
  }
  // Full amplitude after the onset.
  double z, dz;
  trk.irregularity(0, 23.0 + 23.0 / 4.0, z, dz);
  EXPECT_NEAR(z, a, 1e-15);
}

TEST(TrackCurve, ElevationGradeCurvatureInEachSection) {
  const VerticalCurve vc(curveParams().curve);
  ASSERT_TRUE(vc.enabled());
  EXPECT_DOUBLE_EQ(vc.grade(), 0.07);
  struct Point {
    double s, h, dh, ddh;
  };
  const double r = 1000.0;
  const Point points[] = {
      {-5.0, 0.0, 0.0, 0.0},                                  // before the track
      {20.0, 0.0, 0.0, 0.0},                                  // level
      {85.0, 35.0 * 35.0 / (2 * r), 0.035, 1.0 / r},          // sag, mid
      {119.0, 69.0 * 69.0 / (2 * r), 0.069, 1.0 / r},         // sag, end
      {150.0, 2.45 + 0.07 * 30.0, 0.07, 0.0},                 // grade
      {259.0, 2.45 + 0.07 * 139.0, 0.07, 0.0},                // grade, end
      {295.0, 12.25 + 0.07 * 35.0 - 35.0 * 35.0 / (2 * r), 0.035, -1.0 / r},  // crest, mid
      {329.0, 12.25 + 0.07 * 69.0 - 69.0 * 69.0 / (2 * r), 0.001, -1.0 / r},  // crest, end
      {400.0, 14.7, 0.0, 0.0},                                // level again
  };
  for (const auto& p : points) {
    double h, dh, ddh;
    vc.eval(p.s, h, dh, ddh);
    EXPECT_NEAR(h, p.h, 1e-12) << p.s;
    EXPECT_NEAR(dh, p.dh, 1e-14) << p.s;
    EXPECT_NEAR(ddh, p.ddh, 1e-15) << p.s;
  }
  // Total rise 2 * 70^2 / (2 R) + 0.07 * 140 = 14.7 m.
  double h, dh, ddh;
  vc.eval(1e4, h, dh, ddh);
  EXPECT_NEAR(h, 2.0 * 70.0 * 70.0 / 2000.0 + 0.07 * 140.0, 1e-12);
  EXPECT_NEAR(h, 14.7, 1e-12);
}

TEST(TrackCurve, ElevationAndGradeContinuousAtSectionEnds) {
  const VerticalCurve vc(curveParams().curve);
  for (double s : {50.0, 120.0, 260.0, 330.0}) {
    double h1, d1, c1, h2, d2, c2;
    vc.eval(s - 1e-9, h1, d1, c1);
    vc.eval(s + 1e-9, h2, d2, c2);
    EXPECT_NEAR(h1, h2, 1e-9) << s;
    EXPECT_NEAR(d1, d2, 1e-9) << s;
  }
  // The grade is the integral of the curvature, the elevation the integral of the grade.
  double h0, g0, c0;
  vc.eval(0.0, h0, g0, c0);
  double h_int = 0.0, g_int = 0.0;
  const double ds = 0.001;
  for (double s = 0.0; s < 400.0 - 1e-9; s += ds) {
    double h, g, c, hm, gm, cm;
    vc.eval(s + 0.5 * ds, hm, gm, cm);
    vc.eval(s, h, g, c);
    g_int += cm * ds;
    h_int += gm * ds;
  }
  EXPECT_NEAR(g_int, 0.0, 1e-6);
  EXPECT_NEAR(h_int, 14.7, 1e-5);
}

TEST(TrackCurve, RailIsMinusElevationPlusIrregularity) {
  TrackParams p = curveParams();
  p.irregularity.type = "sine";
  p.irregularity.onset_length = 10.0;
  const Track trk(p, -10.0, 500.0);
  const VerticalCurve vc(p.curve);
  for (double s = -5.0; s < 450.0; s += 3.3) {
    double h, dh, ddh, zi, dzi, z, dz, zg, dzg, d2zg;
    vc.eval(s, h, dh, ddh);
    trk.irregularity(0, s, zi, dzi);
    trk.rail(0, s, z, dz);
    EXPECT_NEAR(z, -h + zi, 1e-15) << s;
    EXPECT_NEAR(dz, -dh + dzi, 1e-15) << s;
    trk.geometry(s, zg, dzg, d2zg);
    EXPECT_EQ(zg, -h);
    EXPECT_EQ(dzg, -dh);
    EXPECT_EQ(d2zg, -ddh);
  }
  // z points down: on the climb the rail moves to negative z.
  double z, dz;
  trk.rail(0, 400.0, z, dz);
  EXPECT_LT(z, -14.0);
}

TrackParams randomParams(std::int64_t seed, const char* rails) {
  TrackParams p;
  p.speed = 40.0;
  p.irregularity.type = "random";
  p.irregularity.amplitude = 0.003;
  p.irregularity.seed = seed;
  p.irregularity.rails = rails;
  p.irregularity.onset_length = 0.0;
  p.irregularity.bands = 2000;
  return p;
}

TEST(TrackRandom, SeedsRailsAndPeak) {
  const double s_min = 0.0, s_max = 200.0;
  const Track a(randomParams(7, "same"), s_min, s_max);
  const Track b(randomParams(7, "same"), s_min, s_max);
  const Track c(randomParams(8, "same"), s_min, s_max);
  const Track ind(randomParams(7, "independent"), s_min, s_max);
  double peak = 0.0, diff_seed = 0.0, diff_rails = 0.0, diff_same_rails = 0.0;
  for (int i = 0; i <= 20002; ++i) {  // the 1 cm grid over [0, 200] m and its margin node
    const double s = 0.01 * i;
    double za, dza, zb, dzb, zc, dzc, zl, dzl, zr, dzr, za1, dza1;
    a.irregularity(0, s, za, dza);
    a.irregularity(1, s, za1, dza1);
    b.irregularity(0, s, zb, dzb);
    c.irregularity(0, s, zc, dzc);
    ind.irregularity(0, s, zl, dzl);
    ind.irregularity(1, s, zr, dzr);
    ASSERT_EQ(za, zb) << s;
    ASSERT_EQ(dza, dzb) << s;
    peak = std::max(peak, std::abs(za));
    diff_seed = std::max(diff_seed, std::abs(za - zc));
    diff_rails = std::max(diff_rails, std::abs(zl - zr));
    diff_same_rails = std::max(diff_same_rails, std::abs(za - za1));
  }
  EXPECT_NEAR(peak, 0.003, 0.003 * 1e-6) << "max |z_r| over the traversed track";
  EXPECT_GT(diff_seed, 1e-3) << "a different seed must give a different profile";
  EXPECT_GT(diff_rails, 1e-3) << "independent rails must differ";
  EXPECT_EQ(diff_same_rails, 0.0) << "rails = same gives identical left and right";
}

TEST(TrackRandom, SlopeConsistentWithValue) {
  const Track a(randomParams(3, "same"), 0.0, 50.0);
  for (double s = 0.123; s < 49.0; s += 0.731) {
    double z, dz, zm, dzm, zp, dzp;
    a.irregularity(0, s, z, dz);
    a.irregularity(0, s - 1e-5, zm, dzm);
    a.irregularity(0, s + 1e-5, zp, dzp);
    EXPECT_NEAR(dz, (zp - zm) / 2e-5, 1e-6) << s;
  }
}

// The batched probe equals Track::rail point by point (to rounding: angle addition for the sine,
// offsets summed first) for every irregularity kind, on a curve, in the onset and before s = 0.
TEST(RailProbe, MatchesRailAtEveryOffset) {
  const std::vector<double> offsets = {15.4, 14.7, 14.0, 13.3, 7.7, 0.35, 0.0, -0.35, -7.7,
                                       -13.3, -14.0, -14.7, -15.4};
  struct Case {
    const char* name;
    TrackParams p;
  };
  TrackParams sine_curve = sineParams(30.0);
  sine_curve.curve = curveParams().curve;
  TrackParams random_curve = randomParams(3, "independent");
  random_curve.irregularity.onset_length = 20.0;
  random_curve.curve = curveParams().curve;
  TrackParams random_onset = randomParams(5, "same");
  random_onset.irregularity.onset_length = 20.0;
  const Case cases[] = {{"none", curveParams()},
                        {"sine", sineParams(0.0)},
                        {"sine onset", sineParams(30.0)},  // no curve: the probe's early exit
                        {"sine onset curve", sine_curve},
                        {"random", randomParams(5, "same")},
                        {"random onset", random_onset},
                        {"random independent onset curve", random_curve}};
  for (const auto& c : cases) {
    const Track trk(c.p, -20.0, 420.0);
    for (int side = 0; side < 2; ++side) {
      const RailProbe probe(trk, offsets, side);
      ASSERT_EQ(probe.size(), offsets.size());
      std::vector<double> z(offsets.size()), dz(offsets.size());
      double worst_z = 0.0, worst_dz = 0.0;
      for (double pos = -16.0; pos < 400.0; pos += 0.377) {
        probe.eval(pos, z.data(), dz.data());
        for (std::size_t i = 0; i < offsets.size(); ++i) {
          double zr, dzr;
          trk.rail(side, pos + offsets[i], zr, dzr);
          worst_z = std::max(worst_z, std::abs(z[i] - zr));
          worst_dz = std::max(worst_dz, std::abs(dz[i] - dzr));
          if (pos + offsets[i] < 0.0) {
            EXPECT_EQ(z[i], zr) << c.name << " before the track starts";
          }
        }
      }
      EXPECT_LT(worst_z, 4e-15) << c.name;  // [m]: a few ulps of the curve's ~15 m rise
      EXPECT_LT(worst_dz, 1e-13) << c.name;
    }
  }
}

// A long track's random profile is streamed (StreamedProfile) instead of held whole: the rail
// and the probe read the same bits either way, on both rails, with onset and curve.
TEST(TrackRandom, StreamedProfileGivesTheSameRail) {
  TrackParams p = randomParams(4, "independent");
  p.irregularity.onset_length = 10.0;
  p.curve = curveParams().curve;
  const Track whole(p, -20.0, 420.0);
  const Track streamed(p, -20.0, 420.0, /*whole_limit=*/1000);
  const Track copy = streamed;  // a copy has its own cache
  EXPECT_FALSE(whole.streamed(0));
  EXPECT_TRUE(streamed.streamed(0));
  EXPECT_TRUE(streamed.streamed(1));
  const std::vector<double> offsets = {15.4, 14.7, 7.7, 0.0, -7.7, -14.7, -15.4};
  for (int side = 0; side < 2; ++side) {
    const RailProbe pw(whole, offsets, side), ps(streamed, offsets, side);
    std::vector<double> zw(offsets.size()), dw(offsets.size()), zs(offsets.size()),
        ds(offsets.size());
    for (double pos = -16.0; pos < 400.0; pos += 0.0377) {
      pw.eval(pos, zw.data(), dw.data());
      ps.eval(pos, zs.data(), ds.data());
      ASSERT_EQ(zw, zs) << pos;
      ASSERT_EQ(dw, ds) << pos;
      double a, da, b, db, c, dc;
      whole.rail(side, pos, a, da);
      streamed.rail(side, pos, b, db);
      copy.rail(side, pos, c, dc);
      ASSERT_EQ(a, b) << pos;
      ASSERT_EQ(da, db) << pos;
      ASSERT_EQ(a, c) << pos;
      ASSERT_EQ(da, dc) << pos;
    }
  }
}

}  // namespace
}  // namespace maglev::track
