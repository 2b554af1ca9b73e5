#include "maglev/track/random_profile.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#include <unsupported/Eigen/FFT>
#pragma GCC diagnostic pop

namespace maglev::track {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

double maxAbs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}

TEST(GermanLowPsd, Formula) {
  const double Av = 4.032e-7, Wc = 0.8246, Wr = 0.0206;
  EXPECT_DOUBLE_EQ(germanLowPsd(0.0, Av, Wc, Wr), Av / (Wr * Wr));
  const double w = 1.3;
  EXPECT_DOUBLE_EQ(germanLowPsd(w, Av, Wc, Wr),
                   Av * Wc * Wc / ((w * w + Wr * Wr) * (w * w + Wc * Wc)));
  // Falls as Omega^-4 far above Omega_c.
  EXPECT_NEAR(germanLowPsd(100.0, Av, Wc, Wr) / germanLowPsd(200.0, Av, Wc, Wr), 16.0, 0.01);
}

TEST(NaturalRms, MatchesSpecFigures) {
  // SPEC 6: ~2.6 mm over 1-120 m, ~0.8 mm over 1-20 m.
  RandomProfileSpec p;
  EXPECT_NEAR(naturalRms(p), 2.6e-3, 0.1e-3);
  p.lambda_max = 20.0;
  EXPECT_NEAR(naturalRms(p), 0.8e-3, 0.1e-3);
}

TEST(RandomProfile, SameSeedSameProfileBitForBit) {
  RandomProfileSpec p;
  p.seed = 42;
  const SampledProfile a = synthesizeRandomProfile(p, 3.0, 60.0);
  const SampledProfile b = synthesizeRandomProfile(p, 3.0, 60.0);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.dz, b.dz);
  EXPECT_EQ(a.s0, 3.0);
  EXPECT_EQ(a.ds, p.grid);
  p.seed = 43;
  const SampledProfile c = synthesizeRandomProfile(p, 3.0, 60.0);
  ASSERT_EQ(c.z.size(), a.z.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.z.size(); ++i) differ += (a.z[i] != c.z[i]);
  EXPECT_GT(differ, a.z.size() * 9 / 10);
}

TEST(RandomProfile, GridCoversTheRange) {
  RandomProfileSpec p;
  p.bands = 10;
  const SampledProfile a = synthesizeRandomProfile(p, 0.0, 1.0);  // exactly 100 cells
  EXPECT_EQ(a.z.size(), 101u);
  const SampledProfile b = synthesizeRandomProfile(p, 0.0, 1.005);  // rounded up
  EXPECT_EQ(b.z.size(), 102u);
  EXPECT_GE(b.s0 + static_cast<double>(b.z.size() - 1) * b.ds, 1.005);
  const SampledProfile c = synthesizeRandomProfile(p, 5.0, 5.0);  // degenerate: 2 nodes
  EXPECT_EQ(c.z.size(), 2u);
}

TEST(RandomProfile, PeakEqualsRequestedAmplitude) {
  for (std::uint64_t seed : {1u, 2u, 7u}) {
    RandomProfileSpec p;
    p.seed = seed;
    p.peak = 0.003;
    const SampledProfile a = synthesizeRandomProfile(p, 0.0, 250.0);
    EXPECT_NEAR(maxAbs(a.z), 0.003, 1e-12) << "seed " << seed;
  }
  // peak <= 0: unscaled, the sample's natural size.
  RandomProfileSpec p;
  p.peak = 0.0;
  const SampledProfile u = synthesizeRandomProfile(p, 0.0, 250.0);
  p.peak = 0.003;
  const SampledProfile s = synthesizeRandomProfile(p, 0.0, 250.0);
  const double k = 0.003 / maxAbs(u.z);
  for (std::size_t i = 0; i < u.z.size(); i += 97) {
    EXPECT_NEAR(s.z[i], k * u.z[i], 1e-15);
    EXPECT_NEAR(s.dz[i], k * u.dz[i], 1e-14);
  }
}

TEST(RandomProfile, RecurrenceAgreesWithDirectSummation) {
  RandomProfileSpec p;
  p.seed = 9;
  p.peak = 0.0;
  const double s_begin = 1234.5, s_end = 1264.5;  // 3001 samples: three re-anchor periods
  const SampledProfile a = synthesizeRandomProfile(p, s_begin, s_end);
  ASSERT_EQ(a.z.size(), 3001u);
  // The documented construction, evaluated with cos/sin for every band and sample.
  const double lo = kTwoPi / p.lambda_max, hi = kTwoPi / p.lambda_min;
  const double dW = (hi - lo) / p.bands;
  std::vector<double> w(p.bands), amp(p.bands), phi(p.bands);
  std::mt19937_64 gen(p.seed);
  for (int k = 0; k < p.bands; ++k) {
    w[k] = lo + (k + 0.5) * dW;
    amp[k] = std::sqrt(2.0 * germanLowPsd(w[k], p.A_v, p.Omega_c, p.Omega_r) * dW);
    phi[k] = kTwoPi * (static_cast<double>(gen() >> 11) * 0x1.0p-53);
  }
  double worst_z = 0.0, worst_dz = 0.0;
  for (std::size_t j = 0; j < a.z.size(); j += 7) {
    const double s = s_begin + static_cast<double>(j) * p.grid;
    double z = 0.0, dz = 0.0;
    for (int k = 0; k < p.bands; ++k) {
      z += amp[k] * std::cos(w[k] * s + phi[k]);
      dz -= amp[k] * w[k] * std::sin(w[k] * s + phi[k]);
    }
    worst_z = std::max(worst_z, std::abs(z - a.z[j]));
    worst_dz = std::max(worst_dz, std::abs(dz - a.dz[j]));
  }
  EXPECT_LT(worst_z, 1e-9);
  EXPECT_LT(worst_dz, 1e-9);
  EXPECT_GT(maxAbs(a.z), 1e-4);  // not trivially small
}

TEST(RandomProfile, UnscaledRmsIsCloseToNaturalRms) {
  // 4 km on a 0.1 m grid (waves down to 1 m are still resolved), several seeds.
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    RandomProfileSpec p;
    p.seed = seed;
    p.peak = 0.0;
    p.grid = 0.1;
    const SampledProfile a = synthesizeRandomProfile(p, 0.0, 4000.0);
    EXPECT_NEAR(rms(a.z), naturalRms(p), 0.1 * naturalRms(p)) << "seed " << seed;
  }
}

TEST(RandomProfile, DerivativeMatchesFiniteDifference) {
  RandomProfileSpec p;
  p.seed = 5;
  const SampledProfile a = synthesizeRandomProfile(p, 10.0, 70.0);
  const double h = a.ds, dmax = maxAbs(a.dz);
  double worst = 0.0;
  for (std::size_t j = 2; j + 2 < a.z.size(); ++j) {
    // Fourth-order central difference: error ~ (Omega h)^4 / 30 <= 5e-5 at the 1 m waves.
    const double fd = (-a.z[j + 2] + 8.0 * a.z[j + 1] - 8.0 * a.z[j - 1] + a.z[j - 2]) / (12.0 * h);
    worst = std::max(worst, std::abs(fd - a.dz[j]));
  }
  EXPECT_LT(worst, 1e-3 * dmax);
}

TEST(SampledProfile, HermiteNodesExactAndC1) {
  RandomProfileSpec p;
  p.seed = 11;
  const SampledProfile a = synthesizeRandomProfile(p, 2.5, 42.5);
  const std::size_t n = a.z.size();
  for (std::size_t i = 0; i < n; ++i) {
    double d = -1.0;
    const double s = a.s0 + static_cast<double>(i) * a.ds;
    ASSERT_EQ(a.eval(s, &d), a.z[i]) << "node " << i;
    ASSERT_EQ(d, a.dz[i]) << "node " << i;
  }
  // Continuous in value and slope across nodes; the slope is the derivative of the value.
  const double zmax = maxAbs(a.z), dmax = maxAbs(a.dz);
  for (std::size_t i = 1; i + 1 < n; i += 13) {
    const double s = a.s0 + static_cast<double>(i) * a.ds;
    const double e = 1e-7 * a.ds;
    double dl = 0.0, dr = 0.0;
    const double zl = a.eval(s - e, &dl), zr = a.eval(s + e, &dr);
    EXPECT_NEAR(zl, a.z[i], 1e-6 * zmax);
    EXPECT_NEAR(zr, a.z[i], 1e-6 * zmax);
    EXPECT_NEAR(dl, a.dz[i], 1e-5 * dmax);
    EXPECT_NEAR(dr, a.dz[i], 1e-5 * dmax);
    const double sm = s + 0.37 * a.ds, hh = 1e-5 * a.ds;
    double dm = 0.0;
    a.eval(sm, &dm);
    const double fd = (a.eval(sm + hh, nullptr) - a.eval(sm - hh, nullptr)) / (2.0 * hh);
    EXPECT_NEAR(dm, fd, 1e-6 * dmax);
  }
  // Outside the sampled range: zero, slope zero.
  double d = 1.0;
  EXPECT_EQ(a.eval(a.s0 - 1e-9, &d), 0.0);
  EXPECT_EQ(d, 0.0);
  d = 1.0;
  EXPECT_EQ(a.eval(a.s0 + static_cast<double>(n - 1) * a.ds + 1e-9, &d), 0.0);
  EXPECT_EQ(d, 0.0);
  EXPECT_TRUE(std::isnan(a.eval(std::nan(""), nullptr)));  // not a position: propagated (issue 16)
  EXPECT_TRUE(std::isnan(a.eval(std::numeric_limits<double>::infinity(), &d)));
  EXPECT_TRUE(std::isnan(d));
  EXPECT_EQ(SampledProfile{}.eval(0.0, &d), 0.0);
}

// The batch read (vectorised, branch-free) gives eval's bits: on nodes, between, outside; from
// z and dz, and from the interleaved copy (read 8 points at a time when the count allows).
TEST(SampledProfile, EvalAtEqualsEvalBitForBit) {
  RandomProfileSpec p;
  p.seed = 21;
  const SampledProfile plain = synthesizeRandomProfile(p, 2.5, 42.5);
  SampledProfile inter = plain;
  inter.interleave();
  ASSERT_EQ(inter.zd.size(), 2 * inter.z.size());
  std::vector<double> off;
  for (int i = -30; i <= 30; ++i) off.push_back(0.35 * i + (i % 3 == 0 ? 0.0 : 0.0013 * i));
  off.push_back(0.0);
  std::vector<double> off64 = off;  // 64: whole 8-point groups
  off64.push_back(-0.004);
  off64.push_back(13.0 * p.grid);  // on a node when pos is
  for (const SampledProfile* a : {&plain, static_cast<const SampledProfile*>(&inter)})
    for (const std::vector<double>* o : {&off, &off64}) {
      std::vector<double> z(o->size()), dz(o->size());
      for (double pos = -20.0; pos < 65.0; pos += 0.0173) {
        a->evalAt(pos, o->data(), o->size(), z.data(), dz.data());
        for (std::size_t k = 0; k < o->size(); ++k) {
          double d;
          ASSERT_EQ(z[k], a->eval(pos + (*o)[k], &d)) << pos << " " << (*o)[k] << " " << o->size();
          ASSERT_EQ(dz[k], d) << pos << " " << (*o)[k] << " " << o->size();
        }
      }
    }
  for (const SampledProfile* a : {&plain, static_cast<const SampledProfile*>(&inter)}) {
    // Exactly on nodes: one point, and groups of 8 (nodes i, i + 3, ..., i + 21).
    std::vector<double> node8(8);
    for (int j = 0; j < 8; ++j) node8[j] = 3.0 * j * a->ds;
    for (std::size_t i = 0; i < a->z.size(); i += 7) {
      const double s = a->s0 + static_cast<double>(i) * a->ds;
      const double zero = 0.0;
      double zi, dzi;
      a->evalAt(s, &zero, 1, &zi, &dzi);
      ASSERT_EQ(zi, a->z[i]) << i;
      ASSERT_EQ(dzi, a->dz[i]) << i;
      double z8[8], dz8[8];
      a->evalAt(s, node8.data(), 8, z8, dz8);
      for (int j = 0; j < 8; ++j) {
        double d;
        ASSERT_EQ(z8[j], a->eval(s + node8[j], &d)) << i << " " << j;
        ASSERT_EQ(dz8[j], d) << i << " " << j;
      }
    }
  }
  std::vector<double> z(off64.size()), dz(off64.size());
  const SampledProfile empty;
  inter.evalAt(3.0, off64.data(), 0, z.data(), dz.data());
  empty.evalAt(3.0, off64.data(), off64.size(), z.data(), dz.data());
  for (std::size_t k = 0; k < off64.size(); ++k) {
    EXPECT_EQ(z[k], 0.0);
    EXPECT_EQ(dz[k], 0.0);
  }
  SampledProfile stale = inter;  // zd no longer matches: z and dz are read
  stale.z.push_back(0.0);
  stale.dz.push_back(0.0);
  stale.evalAt(10.0, off64.data(), off64.size(), z.data(), dz.data());
  for (std::size_t k = 0; k < off64.size(); ++k) {
    double d;
    ASSERT_EQ(z[k], stale.eval(10.0 + off64[k], &d)) << k;
    ASSERT_EQ(dz[k], d) << k;
  }
}

// On a dyadic grid every position below is exact, so every lane of every 8-point group lands on
// a node (the first and the last included) or exactly half-way: the node branch of the
// interleaved read in all lanes, against eval's bits.
TEST(SampledProfile, InterleavedReadOnExactNodesEqualsEval) {
  SampledProfile a;
  a.s0 = 0.0;
  a.ds = 0.25;
  a.inv_ds = 4.0;
  for (int i = 0; i < 41; ++i) {  // nodes 0 .. 10 m
    a.z.push_back(std::sin(0.7 * i) * 1e-3);
    a.dz.push_back(std::cos(1.3 * i) * 1e-3);
  }
  a.interleave();
  ASSERT_EQ(a.zd.size(), kInterleavedRead ? 82u : 0u);
  std::vector<double> off(16);
  for (int j = 0; j < 16; ++j) off[j] = 0.125 * j;  // nodes and mid-cells
  std::vector<double> z(16), dz(16);
  for (int k = -20; k <= 100; ++k) {  // pos from -2.5 m to 12.5 m: before, on and past the ends
    const double pos = 0.125 * k;
    a.evalAt(pos, off.data(), off.size(), z.data(), dz.data());
    for (int j = 0; j < 16; ++j) {
      double d;
      ASSERT_EQ(z[j], a.eval(pos + off[j], &d)) << pos << " " << off[j];
      ASSERT_EQ(dz[j], d) << pos << " " << off[j];
      const double sj = pos + off[j], u = sj / a.ds;
      if (sj >= 0.0 && sj <= 10.0 && u == std::floor(u)) {
        ASSERT_EQ(z[j], a.z[static_cast<std::size_t>(u)]) << sj;  // the node's own values
        ASSERT_EQ(dz[j], a.dz[static_cast<std::size_t>(u)]) << sj;
      }
    }
  }
}

TEST(SampledProfile, HermiteInterpolatesASmoothFunctionToFourthOrder) {
  // z = sin(k s) with exact slopes: Hermite error <= h^4 max|z''''| / 384.
  SampledProfile p;
  p.s0 = -1.0;
  p.ds = 0.05;
  const double k = 3.0;
  for (int i = 0; i <= 200; ++i) {
    const double s = p.s0 + i * p.ds;
    p.z.push_back(std::sin(k * s));
    p.dz.push_back(k * std::cos(k * s));
  }
  const double bound = std::pow(p.ds, 4) * std::pow(k, 4) / 384.0;
  for (double s = -1.0; s <= 8.9; s += 0.0123) {
    double d = 0.0;
    EXPECT_NEAR(p.eval(s, &d), std::sin(k * s), 1.01 * bound) << s;
    EXPECT_NEAR(d, k * std::cos(k * s), 10.0 * bound / p.ds) << s;
  }
}

TEST(RandomProfile, SpectrumFollowsPsdInMidBand) {
  // Welch periodogram (Hann, 50 % overlap) of a long unscaled sample vs S(Omega) at 0.5-3 rad/m.
  RandomProfileSpec p;
  p.seed = 3;
  p.peak = 0.0;
  p.grid = 0.1;
  const SampledProfile a = synthesizeRandomProfile(p, 0.0, 8000.0);
  const std::size_t L = 1024, hop = L / 2;
  std::vector<double> win(L);
  double w2 = 0.0;
  for (std::size_t i = 0; i < L; ++i) {
    win[i] = 0.5 * (1.0 - std::cos(kTwoPi * static_cast<double>(i) / static_cast<double>(L)));
    w2 += win[i] * win[i];
  }
  std::vector<double> psd(L / 2 + 1, 0.0);
  std::size_t segments = 0;
  Eigen::FFT<double> fft;
  std::vector<double> buf(L);
  std::vector<std::complex<double>> X;
  for (std::size_t start = 0; start + L <= a.z.size(); start += hop) {
    for (std::size_t i = 0; i < L; ++i) buf[i] = a.z[start + i] * win[i];
    fft.fwd(X, buf);
    for (std::size_t i = 0; i < psd.size(); ++i) psd[i] += std::norm(X[i]);
    ++segments;
  }
  ASSERT_GT(segments, 100u);
  const double dOmega_bin = kTwoPi / (static_cast<double>(L) * p.grid);
  int checked = 0;
  for (std::size_t i = 1; i < psd.size(); ++i) {
    const double Omega = static_cast<double>(i) * dOmega_bin;
    if (Omega < 0.5 || Omega > 3.0) continue;
    // One-sided PSD per (rad/m): 2 |X|^2 ds / sum(w^2) / (2 pi).
    const double est = 2.0 * psd[i] / static_cast<double>(segments) * p.grid / w2 / kTwoPi;
    const double ratio = est / germanLowPsd(Omega, p.A_v, p.Omega_c, p.Omega_r);
    EXPECT_GT(ratio, 0.5) << "Omega " << Omega;
    EXPECT_LT(ratio, 2.0) << "Omega " << Omega;
    ++checked;
  }
  EXPECT_GT(checked, 30);
}

TEST(RandomProfile, BadSpecThrows) {
  auto bad = [](auto mutate) {
    RandomProfileSpec p;
    mutate(p);
    return p;
  };
  EXPECT_THROW(synthesizeRandomProfile(bad([](auto& p) { p.A_v = 0.0; }), 0, 1),
               std::invalid_argument);
  EXPECT_THROW(synthesizeRandomProfile(bad([](auto& p) { p.lambda_min = 200.0; }), 0, 1),
               std::invalid_argument);
  EXPECT_THROW(synthesizeRandomProfile(bad([](auto& p) { p.bands = 0; }), 0, 1),
               std::invalid_argument);
  EXPECT_THROW(synthesizeRandomProfile(bad([](auto& p) { p.grid = 0.0; }), 0, 1),
               std::invalid_argument);
  EXPECT_THROW(synthesizeRandomProfile(RandomProfileSpec{}, 2.0, 1.0), std::invalid_argument);
  EXPECT_THROW(naturalRms(bad([](auto& p) { p.Omega_c = -1.0; })), std::invalid_argument);
}

// A block of the synthesis does not depend on which blocks were made before it, and the whole
// profile is made of these blocks: any block alone gives the whole profile's unscaled nodes.
TEST(ProfileSynth, BlocksAreIndependentAndMakeTheWholeProfile) {
  RandomProfileSpec p;
  p.seed = 11;
  p.peak = 0.0;  // unscaled, to compare with the blocks directly
  const double s0 = 1.25, s1 = 57.3;  // 5606 nodes: five full blocks and a partial one
  const SampledProfile whole = synthesizeRandomProfile(p, s0, s1);
  ProfileSynth synth(p, s0, s1);
  ASSERT_EQ(synth.nodes(), whole.z.size());
  ASSERT_EQ(synth.blocks(), 6u);
  std::vector<double> z(ProfileSynth::kBlock), dz(ProfileSynth::kBlock);
  for (std::size_t b : {5u, 2u, 0u, 2u, 4u, 1u, 3u}) {  // any order, repeated
    const std::size_t c = synth.block(b, z.data(), dz.data());
    ASSERT_EQ(c, b == 5 ? 606u : ProfileSynth::kBlock);
    for (std::size_t i = 0; i < c; ++i) {
      ASSERT_EQ(z[i], whole.z[b * ProfileSynth::kBlock + i]) << b << " " << i;
      ASSERT_EQ(dz[i], whole.dz[b * ProfileSynth::kBlock + i]) << b << " " << i;
    }
  }
  EXPECT_EQ(synth.block(6, z.data(), dz.data()), 0u);
}

// The scale from one pass over the blocks is the whole profile's, whatever the thread count.
TEST(ProfileSynth, ScaleIsTheWholeProfilesOnAnyThreadCount) {
  RandomProfileSpec p;
  p.seed = 5;
  RandomProfileSpec raw = p;
  raw.peak = 0.0;
  const SampledProfile unscaled = synthesizeRandomProfile(raw, 0.0, 123.4);
  const double expect = p.peak / maxAbs(unscaled.z);
  for (unsigned t : {1u, 2u, 3u, 7u}) EXPECT_EQ(profileScale(p, 0.0, 123.4, t), expect) << t;
  EXPECT_EQ(profileScale(raw, 0.0, 123.4, 2), 1.0);
}

// The streamed profile reads the same bits as the whole one: at nodes, between them, across
// block edges, outside the range, reading forward (as a run does) and jumping around.
TEST(StreamedProfile, SameBitsAsTheWholeProfile) {
  RandomProfileSpec p;
  p.seed = 9;
  const double s0 = 3.0, s1 = 250.0;
  const SampledProfile whole = synthesizeRandomProfile(p, s0, s1);
  const StreamedProfile streamed(p, s0, s1, profileScale(p, s0, s1));
  ASSERT_EQ(streamed.size(), whole.z.size());
  auto same = [&](double s) {
    double d1 = -1.0, d2 = -2.0;
    const double z1 = whole.eval(s, &d1), z2 = streamed.eval(s, &d2);
    ASSERT_EQ(z1, z2) << s;
    ASSERT_EQ(d1, d2) << s;
    ASSERT_EQ(whole.eval(s, nullptr), streamed.eval(s, nullptr)) << s;
  };
  for (std::size_t i = 0; i < whole.z.size(); ++i) same(s0 + static_cast<double>(i) * p.grid);
  const std::size_t after_forward = streamed.blocksMade();
  EXPECT_EQ(after_forward, (whole.z.size() + ProfileSynth::kBlock - 1) / ProfileSynth::kBlock)
      << "a forward sweep makes each block once";
  for (double s = s0 - 1.0; s < s1 + 1.0; s += 0.00737) same(s);  // forward, between nodes
  for (std::size_t b = 1; b < 24; ++b) {  // block edges: nodes b kBlock - 1 and b kBlock
    const double edge = s0 + static_cast<double>(b * ProfileSynth::kBlock) * p.grid;
    same(edge), same(edge - 0.5 * p.grid), same(edge - 1e-9), same(edge + 1e-9);
  }
  std::mt19937_64 gen(3);
  std::uniform_real_distribution<double> pos(s0 - 2.0, s1 + 2.0);
  for (int k = 0; k < 300; ++k) same(pos(gen));  // random jumps: misses, still the same bits
  EXPECT_GT(streamed.blocksMade(), after_forward);
}

// The batch read of the streamed profile gives the whole profile's bits too: a vehicle-like set
// of offsets moving forward (each block made once), backward, and points spread wider than the
// window (read one by one).
TEST(StreamedProfile, EvalAtSameBitsAsTheWholeProfile) {
  RandomProfileSpec p;
  p.seed = 13;
  const double s0 = 0.0, s1 = 400.0;
  const SampledProfile whole = synthesizeRandomProfile(p, s0, s1);
  const StreamedProfile streamed(p, s0, s1, profileScale(p, s0, s1));
  const std::vector<double> coils = {15.4, 14.7, 14.0, 13.3, 7.7, 0.35, -0.35, -7.7, -14.7, -15.4};
  const std::vector<double> spread = {-150.0, -3.0, 0.0, 2.5, 140.0};  // 290 m: > the window
  std::vector<double> zw(16), dw(16), zs(16), dzs(16);
  auto same = [&](const std::vector<double>& off, double pos) {
    whole.evalAt(pos, off.data(), off.size(), zw.data(), dw.data());
    streamed.evalAt(pos, off.data(), off.size(), zs.data(), dzs.data());
    for (std::size_t k = 0; k < off.size(); ++k) {
      ASSERT_EQ(zw[k], zs[k]) << pos << " " << off[k];
      ASSERT_EQ(dw[k], dzs[k]) << pos << " " << off[k];
      double d;
      ASSERT_EQ(zs[k], whole.eval(pos + off[k], &d));
      ASSERT_EQ(dzs[k], d);
    }
  };
  for (double pos = -20.0; pos < 420.0; pos += 0.002) same(coils, pos);  // a 40 m/s run's samples
  EXPECT_EQ(streamed.blocksMade(), (whole.z.size() + ProfileSynth::kBlock - 1) / ProfileSynth::kBlock)
      << "a forward run makes each block once";
  for (double pos = 420.0; pos > -20.0; pos -= 0.37) same(coils, pos);
  // Points spread over more than the 8-block window widen it, keeping what it holds: moving
  // forward makes each block about once (a few twice: the lowest point inside the profile jumps
  // back 147 m when pos - 150 enters it), not once per read.
  const std::size_t before = streamed.blocksMade();
  for (double pos = 0.0; pos < 400.0; pos += 7.3) same(spread, pos);
  const std::size_t blocks = (whole.z.size() + ProfileSynth::kBlock - 1) / ProfileSynth::kBlock;
  EXPECT_LE(streamed.blocksMade() - before, blocks + blocks / 4);
}

TEST(StreamedProfile, BadScaleThrows) {
  EXPECT_THROW(StreamedProfile(RandomProfileSpec{}, 0.0, 1.0, 0.0), std::invalid_argument);
  EXPECT_THROW(StreamedProfile(RandomProfileSpec{}, 0.0, 1.0, std::nan("")), std::invalid_argument);
  EXPECT_THROW(StreamedProfile(RandomProfileSpec{}, 2.0, 1.0, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace maglev::track
