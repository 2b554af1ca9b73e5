#include "maglev/metrics/sperling.h"
#include "maglev/metrics/run_metrics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <numbers>
#include <utility>
#include <stdexcept>
#include <thread>
#include <vector>

namespace maglev::metrics {
namespace {

constexpr double kFs = 1000.0;  // [Hz]

/// A sine of amplitude a [m/s^2] at f [Hz], `seconds` long at kFs, plus an offset.
std::vector<double> sine(double a, double f, double seconds, double offset = 0.0,
                         double phase = 0.3) {
  const auto n = static_cast<std::size_t>(std::llround(seconds * kFs));
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = offset + a * std::sin(2.0 * std::numbers::pi * f * static_cast<double>(i) / kFs + phase);
  }
  return x;
}

/// SPEC 7 check value: a pure sine of amplitude a at f has W = 3.57 (a^3/f F(f))^(1/10).
double expectedW(double a, double f) {
  return 3.57 * std::pow(a * a * a / f * sperlingWeightVertical(f), 0.1);
}

TEST(SperlingWeight, Bands) {
  EXPECT_EQ(sperlingWeightVertical(0.0), 0.0);
  EXPECT_EQ(sperlingWeightVertical(0.49), 0.0);
  EXPECT_EQ(sperlingWeightVertical(-3.0), 0.0);
  EXPECT_DOUBLE_EQ(sperlingWeightVertical(0.5), 0.325 * 0.25);
  EXPECT_DOUBLE_EQ(sperlingWeightVertical(2.0), 0.325 * 4.0);
  EXPECT_DOUBLE_EQ(sperlingWeightVertical(5.9), 400.0 / (5.9 * 5.9));
  EXPECT_DOUBLE_EQ(sperlingWeightVertical(10.0), 4.0);
  EXPECT_DOUBLE_EQ(sperlingWeightVertical(20.0), 1.0);
  EXPECT_DOUBLE_EQ(sperlingWeightVertical(300.0), 1.0);
  // Not a frequency: propagated (issue 16), not read as "below the band".
  EXPECT_TRUE(std::isnan(sperlingWeightVertical(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(sperlingWeightVertical(std::numeric_limits<double>::infinity())));
}

TEST(AmplitudeSpectrum, OnBinSineAndLayout) {
  const auto x = sine(0.7, 12.0, 10.0, 3.0);  // N = 10000, df = 0.1 Hz, bin 120
  const Spectrum sp = amplitudeSpectrum(x, kFs);
  ASSERT_EQ(sp.freq.size(), 5000u);
  ASSERT_EQ(sp.amplitude.size(), 5000u);
  EXPECT_DOUBLE_EQ(sp.freq[0], 0.1);
  EXPECT_DOUBLE_EQ(sp.freq.back(), 500.0);
  EXPECT_NEAR(sp.amplitude[119], 0.7, 1e-9);
  EXPECT_NEAR(sp.freq[119], 12.0, 1e-12);
  for (std::size_t i = 0; i < sp.amplitude.size(); ++i) {
    if (i != 119) {
      EXPECT_LT(sp.amplitude[i], 1e-9) << "bin " << i + 1;
    }
  }
}

TEST(AmplitudeSpectrum, OddLengthAndNyquist) {
  // Odd N: bins 1..(N-1)/2, no Nyquist bin.
  std::vector<double> odd(999);
  for (std::size_t i = 0; i < odd.size(); ++i) {
    odd[i] = 0.2 * std::cos(2.0 * std::numbers::pi * 37.0 * static_cast<double>(i) / 999.0);
  }
  const Spectrum so = amplitudeSpectrum(odd, 999.0);
  ASSERT_EQ(so.amplitude.size(), 499u);
  EXPECT_NEAR(so.amplitude[36], 0.2, 1e-12);
  // Even N, a cosine at Nyquist (+a, -a, ...) reads a, not 2a.
  std::vector<double> nyq(64);
  for (std::size_t i = 0; i < nyq.size(); ++i) nyq[i] = (i % 2 == 0) ? 0.5 : -0.5;
  const Spectrum sn = amplitudeSpectrum(nyq, 64.0);
  ASSERT_EQ(sn.amplitude.size(), 32u);
  EXPECT_NEAR(sn.amplitude.back(), 0.5, 1e-12);
}

TEST(Sperling, OnBinSineInEachBand) {
  // 10 s at 1 kHz: df = 0.1 Hz; 2, 10 and 30 Hz lie on bins, one in each weighting band.
  for (double f : {2.0, 10.0, 30.0}) {
    for (double a : {0.05, 0.3}) {
      const double w = sperlingIndex(sine(a, f, 10.0), kFs);
      EXPECT_NEAR(w, expectedW(a, f), 0.01 * expectedW(a, f)) << "f=" << f << " a=" << a;
      EXPECT_NEAR(w, expectedW(a, f), 1e-9) << "on-bin is exact; f=" << f;
    }
  }
}

TEST(Sperling, TwoSinesCombineAsTenthPowerSum) {
  const auto x1 = sine(0.2, 1.5, 10.0);
  const auto x2 = sine(0.1, 8.0, 10.0, 0.0, 1.1);
  std::vector<double> x(x1.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = x1[i] + x2[i];
  const double w1 = expectedW(0.2, 1.5), w2 = expectedW(0.1, 8.0);
  const double expected = std::pow(std::pow(w1, 10.0) + std::pow(w2, 10.0), 0.1);
  EXPECT_NEAR(sperlingIndex(x, kFs), expected, 1e-3 * expected);
}

TEST(Sperling, DcOffsetDoesNotChangeW) {
  const double w0 = sperlingIndex(sine(0.2, 4.0, 10.0), kFs);
  const double w1 = sperlingIndex(sine(0.2, 4.0, 10.0, 9.81), kFs);
  EXPECT_NEAR(w1, w0, 1e-9 * w0);
  const double s0 = sperlingIndex(sine(0.2, 4.0, 20.0), kFs, SperlingMethod::segmented);
  const double s1 = sperlingIndex(sine(0.2, 4.0, 20.0, 9.81), kFs, SperlingMethod::segmented);
  EXPECT_NEAR(s1, s0, 1e-9 * s0);
}

TEST(Sperling, OffBinReadsAtMostSixPercentLow) {
  // Frequencies from on-bin to half-bin (df = 0.1 Hz): the read is never high and at most ~6 % low.
  double worst = 1.0;
  for (double f : {3.0, 3.01, 3.025, 3.04, 3.05, 12.05, 25.05}) {
    const double ratio = sperlingIndex(sine(0.2, f, 10.0), kFs) / expectedW(0.2, f);
    EXPECT_LE(ratio, 1.0 + 1e-6) << "f=" << f;
    EXPECT_GE(ratio, 0.935) << "f=" << f;  // half-bin: 0.9407
    worst = std::min(worst, ratio);
  }
  EXPECT_LT(worst, 0.97);  // the half-bin case really is low (the check above is not vacuous)
}

TEST(Sperling, SegmentedOnLongOnBinSine) {
  // 60 s; 5-s segments give df = 0.2 Hz, so 2, 8 and 24 Hz are on bins of every segment.
  for (double f : {2.0, 8.0, 24.0}) {
    const double w = sperlingIndex(sine(0.15, f, 60.0), kFs, SperlingMethod::segmented);
    EXPECT_NEAR(w, expectedW(0.15, f), 0.03 * expectedW(0.15, f)) << "f=" << f;
    EXPECT_GE(w, expectedW(0.15, f)) << "Hann on-bin reads high; f=" << f;
  }
  // The power mean over segments does not depend on the record length for a stationary signal.
  const double w20 = sperlingIndex(sine(0.15, 2.0, 20.0), kFs, SperlingMethod::segmented);
  const double w60 = sperlingIndex(sine(0.15, 2.0, 60.0), kFs, SperlingMethod::segmented);
  EXPECT_NEAR(w20, w60, 1e-6 * w60);
  // A record shorter than 5 s is one segment of its own length (here 4 s, df = 0.25 Hz).
  const double w4 = sperlingIndex(sine(0.15, 2.0, 4.0), kFs, SperlingMethod::segmented);
  EXPECT_NEAR(w4, expectedW(0.15, 2.0), 0.03 * expectedW(0.15, 2.0));
}

TEST(Sperling, BandLimitsAreApplied) {
  const auto x = sine(0.2, 45.0, 10.0);
  // Outside 0.5-40 Hz: only FFT round-off (~1e-16) is left, and W = 3.57 (.)^(1/10) of it.
  EXPECT_LT(sperlingIndex(x, kFs), 1e-3);
  EXPECT_NEAR(sperlingIndex(x, kFs, 0.5, 50.0), expectedW(0.2, 45.0), 1e-9);
  EXPECT_NEAR(sperlingIndex(x, kFs, SperlingMethod::single_fft, 0.5, 50.0),
              expectedW(0.2, 45.0), 1e-9);
}

TEST(Sperling, BadInputsThrow) {
  const auto x = sine(0.2, 2.0, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(sperlingIndex(x, 0.0), std::invalid_argument);
  EXPECT_THROW(sperlingIndex(x, -1000.0), std::invalid_argument);
  EXPECT_THROW(sperlingIndex(x, nan), std::invalid_argument);
  EXPECT_NO_THROW(sperlingIndex(x, kFs, SperlingMethod::segmented));  // 1 s: one segment
  const std::vector<double> one{1.0}, none;
  EXPECT_THROW(sperlingIndex(one, kFs), std::invalid_argument);
  EXPECT_THROW(sperlingIndex(none, kFs), std::invalid_argument);
  EXPECT_THROW(amplitudeSpectrum(one, kFs), std::invalid_argument);
  auto bad = x;
  bad[17] = nan;
  EXPECT_THROW(sperlingIndex(bad, kFs), std::invalid_argument);
  bad[17] = inf;
  EXPECT_THROW(sperlingIndex(bad, kFs, SperlingMethod::segmented), std::invalid_argument);
  EXPECT_THROW(amplitudeSpectrum(bad, kFs), std::invalid_argument);
  EXPECT_THROW(sperlingIndex(x, kFs, 40.0, 0.5), std::invalid_argument);
  EXPECT_THROW(sperlingIndex(x, kFs, -1.0, 40.0), std::invalid_argument);
  // The message names what is wrong.
  try {
    sperlingIndex(bad, kFs);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sample 17"), std::string::npos) << e.what();
  }
  try {
    sperlingIndex(x, 0.0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fs"), std::string::npos) << e.what();
  }
}

// The DFT of a real record against the textbook sum, for lengths that take each path: small
// primes only (mixed radix), a large prime factor (Bluestein), primes.
TEST(RealDft, MatchesTheDefiningSumForEveryKindOfLength) {
  for (const std::size_t n : {2u, 3u, 7u, 8u, 127u, 1000u, 1009u, 2003u, 4001u, 6007u}) {
    std::vector<double> x(n);
    std::uint64_t state = 12345;
    for (auto& v : x) {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      v = static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5;
    }
    const auto X = realDftHalf(x);
    ASSERT_EQ(X.size(), n / 2 + 1) << n;
    std::vector<std::complex<long double>> root(n);  // exp(-2 pi i r / n), r = 0..n-1
    for (std::size_t r = 0; r < n; ++r) {
      const long double a = -2.0L * std::numbers::pi_v<long double> * static_cast<long double>(r) /
                            static_cast<long double>(n);
      root[r] = {std::cos(a), std::sin(a)};
    }
    double scale = 0.0, worst = 0.0;
    for (std::size_t k = 0; k <= n / 2; ++k) {
      std::complex<long double> sum = 0.0L;
      for (std::size_t j = 0; j < n; ++j) sum += static_cast<long double>(x[j]) * root[(j * k) % n];
      const std::complex<double> ref(static_cast<double>(sum.real()), static_cast<double>(sum.imag()));
      scale = std::max(scale, std::abs(ref));
      worst = std::max(worst, std::abs(X[k] - ref));
    }
    EXPECT_LT(worst, 1e-12 * scale * std::log2(static_cast<double>(n) + 1.0) + 1e-15) << "n = " << n;
  }
}

// Bluestein's chirp, conjugate chirp spectrum and FFT twiddles are kept per thread and length
// (at most 4 lengths): a transform from a kept plan, from a plan rebuilt after eviction, and
// from threads running at the same time are the same bits, and the same bits as before plans
// were kept (values of commit 1183947, which built the chirp per call: glibc's sin/cos and
// Eigen 3.4's kissfft, as Debian 12 ships them).
TEST(RealDft, KeptBluesteinPlansGiveTheSameBits) {
  auto record = [](std::size_t n) {
    std::vector<double> x(n);
    for (std::size_t i = 0; i < n; ++i) x[i] = std::sin(0.37 * static_cast<double>(i * i % 1013));
    return x;
  };
  const std::vector<double> x = record(4001);  // prime: Bluestein
  const auto first = realDftHalf(x);
  ASSERT_EQ(first.size(), 2001u);
  EXPECT_EQ(first[0], std::complex<double>(-0x1.776de5e688da5p+6, 0x1.2e0f160a07804p-47));
  EXPECT_EQ(first[1], std::complex<double>(-0x1.22addac7e5f0cp+1, 0x1.09b66e69c0acfp-4));
  EXPECT_EQ(first[777], std::complex<double>(-0x1.3947b48f6764p+2, -0x1.8ccbf020caa2fp+2));
  EXPECT_EQ(first[2000], std::complex<double>(0x1.277f8f68d43dap+1, -0x1.62ad65eaef6ffp+0));
  const auto y = record(14001);  // 3 x 13 x 359: Bluestein
  const auto second = realDftHalf(y);
  EXPECT_EQ(second[1], std::complex<double>(-0x1.3dc9f576b2d4bp+3, 0x1.6866dc9da6a12p-2));
  EXPECT_EQ(second[2000], std::complex<double>(0x1.9ba27ff09cddp+3, 0x1.a8d6acd9568b8p+1));
  EXPECT_EQ(realDftHalf(x), first);  // the kept plan
  for (const std::size_t n : {1009u, 2003u, 6007u, 8009u, 10007u}) (void)realDftHalf(record(n));
  EXPECT_EQ(realDftHalf(x), first);  // rebuilt: 4001 was evicted by five other lengths
  // Two threads at once, each with its own plans, alternating the two lengths.
  bool same[2] = {true, true};
  std::thread a([&] {
    for (int r = 0; r < 6; ++r) same[0] = same[0] && realDftHalf(r % 2 ? y : x) == (r % 2 ? second : first);
  });
  std::thread b([&] {
    for (int r = 0; r < 6; ++r) same[1] = same[1] && realDftHalf(r % 2 ? x : y) == (r % 2 ? first : second);
  });
  a.join();
  b.join();
  EXPECT_TRUE(same[0]);
  EXPECT_TRUE(same[1]);
}

// A one-hour record at 1 kHz has 3,600,001 samples, a prime: the mixed-radix FFT alone would
// need ~1.3e13 operations (hours). Here a 1,000,003-sample record (prime, ~1e12 operations the
// old way): Bluestein keeps it O(N log N), and an on-bin sine still reads exactly.
TEST(Sperling, PrimeLengthLongRecord) {
  const std::size_t n = 1000003;
  const double fs = 1000.0, f = 6000.0 * fs / static_cast<double>(n);  // bin 6000
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = 0.3 * std::sin(2.0 * std::numbers::pi * f * static_cast<double>(i) / fs);
  const Spectrum sp = amplitudeSpectrum(x, fs);
  ASSERT_EQ(sp.amplitude.size(), n / 2);
  EXPECT_NEAR(sp.amplitude[5999], 0.3, 1e-9);
  EXPECT_NEAR(sperlingIndex(x, fs), expectedW(0.3, f), 1e-9);
}

std::vector<double> noise(std::size_t n, std::uint64_t state) {
  std::vector<double> x(n);
  for (auto& v : x) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    v = static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5 + 0.2;  // mean 0.2
  }
  return x;
}

// A band of bins by the block-wise chirp-z transform equals the same bins of the whole DFT, for
// one block and many (N > 32768), primes and smooth lengths, bands at 0, inside and up to N/2.
TEST(DftBand, MatchesTheWholeDftOnEveryBand) {
  struct Case {
    std::size_t n, k0, count;
  };
  const Case cases[] = {{2, 0, 2},        {7, 1, 3},          {1009, 0, 505},
                        {8000, 4, 320},   {8001, 1, 4000},    {14001, 7, 560},
                        {100003, 0, 17},  {100003, 50, 4000}, {200000, 99000, 1001},
                        {131101, 12, 65539}};
  for (const Case& c : cases) {
    const std::vector<double> x = noise(c.n, 99 + c.n);
    double mean = 0.0;
    for (double v : x) mean += v;
    mean /= static_cast<double>(c.n);
    std::vector<double> centred(x);
    for (double& v : centred) v -= mean;
    const auto whole = realDftHalf(centred);
    const auto band = dftBand(x, mean, c.k0, c.count);
    ASSERT_EQ(band.size(), c.count);
    double scale = 0.0, worst = 0.0;
    for (std::size_t q = 0; q < c.count; ++q) {
      scale = std::max(scale, std::abs(whole[c.k0 + q]));
      worst = std::max(worst, std::abs(band[q] - whole[c.k0 + q]));
    }
    EXPECT_LT(worst, 1e-12 * std::max(scale, 1.0) * std::log2(static_cast<double>(c.n) + 1.0))
        << "n = " << c.n << ", bins " << c.k0 << " + " << c.count;
  }
  EXPECT_TRUE(dftBand(noise(10, 1), 0.0, 3, 0).empty());
  EXPECT_THROW(dftBand(noise(10, 1), 0.0, 4, 3), std::invalid_argument);  // bin 6 > N/2
  EXPECT_THROW(dftBand(noise(1, 1), 0.0, 0, 1), std::invalid_argument);
}

// Long records take the band path (memory O(band)); it gives the whole DFT's W to rounding, on
// noise and on an on-bin sine, including a band that ends at the Nyquist bin and an empty band.
TEST(Sperling, BandPathEqualsTheWholeDft) {
  const std::size_t none = std::numeric_limits<std::size_t>::max();
  for (const std::size_t n : {4001u, 60000u, 100003u}) {
    const std::vector<double> x = noise(n, 7 * n);
    for (const auto& [lo, hi] : {std::pair{0.5, 40.0}, std::pair{0.0, 500.0},
                                std::pair{13.0, 13.001}}) {
      double ref = 0.0;
      try {
        ref = sperlingIndex(x, kFs, lo, hi, none);
      } catch (const SperlingUndefined&) {  // no bin in the band: the band path says so too
        EXPECT_THROW(sperlingIndex(x, kFs, lo, hi, 0), SperlingUndefined) << n << " [" << lo << ", " << hi << "]";
        continue;
      }
      const double band = sperlingIndex(x, kFs, lo, hi, 0);
      EXPECT_NEAR(band, ref, 1e-12 * ref + 1e-300) << n << " [" << lo << ", " << hi << "]";
    }
  }
  // Above the default threshold the band path is taken without asking: a 2^20 + 1 record.
  const std::size_t n = kSperlingBandAbove + 1;
  const double f = 6000.0 * kFs / static_cast<double>(n);  // bin 6000
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = 0.3 * std::sin(2.0 * std::numbers::pi * f * static_cast<double>(i) / kFs);
  const double w = sperlingIndex(x, kFs);
  EXPECT_NEAR(w, expectedW(0.3, f), 1e-9);
  EXPECT_NEAR(w, sperlingIndex(x, kFs, 0.5, 40.0, none), 1e-12 * w);
  // The method overload (maglev sperling, Python) takes the same path: the same bits.
  EXPECT_EQ(sperlingIndex(x, kFs, SperlingMethod::single_fft), w);
}

TEST(AmplitudeSpectrumUpTo, WholeAndBandPathsGiveAmplitudeSpectrumsBins) {
  const std::size_t none = std::numeric_limits<std::size_t>::max();
  for (const std::size_t n : {2u, 3u, 64u, 999u, 4001u, 60000u}) {
    const std::vector<double> x = noise(n, 3 * n + 1);
    const Spectrum full = amplitudeSpectrum(x, kFs);
    double peak = 0.0;
    for (const double a : full.amplitude) peak = std::max(peak, a);
    for (const double f_max : {1e-3, 0.5, 40.0, 100.0, 123.456, 499.0, 500.0, 1e6}) {
      std::size_t expect = 0;
      while (expect < full.freq.size() && full.freq[expect] <= f_max) ++expect;
      const Spectrum whole = amplitudeSpectrumUpTo(x, kFs, f_max, none);
      ASSERT_EQ(whole.freq.size(), expect) << n << " " << f_max;
      ASSERT_EQ(whole.amplitude.size(), expect);
      const Spectrum band = amplitudeSpectrumUpTo(x, kFs, f_max, 0);
      ASSERT_EQ(band.freq.size(), expect) << n << " " << f_max;
      for (std::size_t i = 0; i < expect; ++i) {
        EXPECT_EQ(whole.freq[i], full.freq[i]);
        EXPECT_EQ(whole.amplitude[i], full.amplitude[i]) << "the short path is amplitudeSpectrum's";
        EXPECT_EQ(band.freq[i], full.freq[i]);
        EXPECT_NEAR(band.amplitude[i], full.amplitude[i], 1e-12 * peak) << n << " bin " << i + 1;
      }
    }
  }
  // The Nyquist bin gets |X|/N on the band path too: an alternating record of amplitude 1.
  std::vector<double> alt(64);
  for (std::size_t i = 0; i < alt.size(); ++i) alt[i] = i % 2 ? -1.0 : 1.0;
  const Spectrum ny = amplitudeSpectrumUpTo(alt, 64.0, 32.0, 0);
  ASSERT_EQ(ny.freq.size(), 32u);
  EXPECT_NEAR(ny.amplitude.back(), 1.0, 1e-12);
  const std::vector<double> x = noise(100, 5);
  EXPECT_THROW(amplitudeSpectrumUpTo(x, kFs, 0.0), std::invalid_argument);
  EXPECT_THROW(amplitudeSpectrumUpTo(x, kFs, std::nan("")), std::invalid_argument);
  EXPECT_THROW(amplitudeSpectrumUpTo(x, -1.0, 10.0), std::invalid_argument);
  EXPECT_THROW(amplitudeSpectrumUpTo(std::vector<double>{1.0}, kFs, 10.0), std::invalid_argument);
}

// Issue 16, case 12: no bin in the band is "cannot be computed", with the reason, on every path
// (never W = 0, "excellent").
TEST(Sperling, NoBinInTheBandIsUndefinedWithTheReason) {
  const std::vector<double> four = {0.1, -0.2, 0.3, 0.0};
  try {
    sperlingIndex(four, 1e6);
    ADD_FAILURE() << "computed";
  } catch (const SperlingUndefined& e) {
    EXPECT_NE(std::string(e.what()).find("no spectral bin lies in the band 0.5-40 Hz: 4 samples at 1e+06 Hz"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("a longer record is needed"), std::string::npos) << e.what();
  }
  const auto shortrec = sine(1.0, 30.0, 1.0);  // 1 s at 1 kHz: df = 1 Hz, a band of 0.2-0.3 Hz has no bin
  EXPECT_THROW(sperlingIndex(shortrec, kFs, 0.2, 0.3), SperlingUndefined);
  EXPECT_THROW(sperlingIndex(shortrec, kFs, 0.2, 0.3, 0), SperlingUndefined);  // the band path
  EXPECT_THROW(sperlingIndex(shortrec, kFs, SperlingMethod::segmented, 0.2, 0.3), SperlingUndefined);
  EXPECT_NO_THROW(sperlingIndex(shortrec, kFs));
}

// Issue 16, case 11: finite but extreme records give the exactly scaled index, never inf or NaN;
// records inside [2^-300, 2^300] keep the plain path (the same bits as before).
TEST(Sperling, ExtremeRecordsAreScaledExactly) {
  const auto x = sine(1.0, 10.0, 10.0);
  const double w = sperlingIndex(x, kFs);
  for (double c : {1e-310, 1e-200, 1e200, 1e300, 1.7e308}) {
    std::vector<double> y(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) y[i] = c * x[i];
    for (SperlingMethod m : {SperlingMethod::single_fft, SperlingMethod::segmented}) {
      const double wy = sperlingIndex(y, kFs, m);
      ASSERT_TRUE(std::isfinite(wy)) << c;
      EXPECT_NEAR(wy / std::pow(c, 0.3), sperlingIndex(x, kFs, m), 1e-9 * w) << c;
    }
    EXPECT_NEAR(sperlingIndex(y, kFs, 0.5, 40.0, 0) / std::pow(c, 0.3), w, 1e-9 * w) << c;  // band path
    if (c < 1e300) {
      const Spectrum sx = amplitudeSpectrum(x, kFs), sy = amplitudeSpectrum(y, kFs);
      EXPECT_NEAR(sy.amplitude[99] / c, sx.amplitude[99], 1e-12) << c;  // the 10 Hz bin
    }
  }
  // Scaled by 2^k inside the plain range: the index scales by 2^(0.3 k) to rounding.
  std::vector<double> z(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) z[i] = std::ldexp(x[i], 200);
  EXPECT_NEAR(sperlingIndex(z, kFs) / std::exp2(60.0), w, 1e-12 * w);
  // Amplitudes past the largest double are an error, not inf.
  std::vector<double> huge(64, 1.7e308);
  for (std::size_t i = 0; i < huge.size(); i += 2) huge[i] = -1.7e308;
  EXPECT_NO_THROW(amplitudeSpectrum(huge, kFs));  // the Nyquist amplitude is 1.7e308: it fits
  std::vector<double> step(64, 1.7e308);
  for (std::size_t i = 0; i < 32; ++i) step[i] = -1.7e308;  // a square wave: 4/pi 1.7e308 > DBL_MAX
  EXPECT_THROW(amplitudeSpectrum(step, kFs), std::invalid_argument);
}

TEST(Sperling, RatingOfNaNIsAnError) {
  EXPECT_STREQ(sperlingRating(std::numeric_limits<double>::infinity()), "fail");
  EXPECT_THROW(sperlingRating(std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace maglev::metrics
