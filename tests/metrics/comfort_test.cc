// Ride comfort (SPEC 13): the Wk and Wb weightings against their closed form evaluated here
// independently, the realised discrete filter against the analog response, pure sines, and the
// MTVV / VDV / crest factor / N_z statistics of constructed signals against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "maglev/io/config.h"
#include "maglev/metrics/comfort.h"
#include "maglev/sim/run.h"

namespace {

using maglev::metrics::Weighting;
constexpr double kPi = std::numbers::pi;

// The one-third-octave centre frequencies (nominal) from 0.5 to 80 Hz.
const std::vector<double> kCentres = {0.5, 0.63, 0.8, 1.0,  1.25, 1.6,  2.0,  2.5,
                                      3.15, 4.0, 5.0, 6.3,  8.0,  10.0, 12.5, 16.0,
                                      20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0};

struct Constants {
  double f3, f4, q4, f5, q5, f6, q6, k;
};
Constants constantsOf(Weighting w) {
  // SPEC 13 (ISO 8041-1:2017 Table 3), typed in again here rather than taken from the code.
  if (w == Weighting::Wk) return {12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0};
  return {16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024};
}

// |H(j 2 pi f)| from the closed-form magnitudes of each factor (real arithmetic in terms of the
// frequency ratio r = f / f_c): |1 + j r/Q - r^2| = sqrt((1 - r^2)^2 + (r/Q)^2).
double quadMag(double f, double fc, double q) {
  const double r = f / fc;
  return std::sqrt((1.0 - r * r) * (1.0 - r * r) + (r / q) * (r / q));
}
double closedForm(Weighting w, double f) {
  const Constants c = constantsOf(w);
  const double qb = 1.0 / std::sqrt(2.0);
  const double highpass = (f / 0.4) * (f / 0.4) / quadMag(f, 0.4, qb);
  const double lowpass = 1.0 / quadMag(f, 100.0, qb);
  const double transition = c.k * std::sqrt(1.0 + (f / c.f3) * (f / c.f3)) / quadMag(f, c.f4, c.q4);
  const double step = quadMag(f, c.f5, c.q5) / quadMag(f, c.f6, c.q6) * (c.f5 / c.f6) * (c.f5 / c.f6);
  return highpass * lowpass * transition * step;
}

TEST(ComfortWeighting, AnalogMatchesTheClosedFormAtTheThirdOctaveCentres) {
  for (Weighting w : {Weighting::Wk, Weighting::Wb})
    for (double f : kCentres) {
      const double want = closedForm(w, f);
      EXPECT_NEAR(std::abs(maglev::metrics::weightingResponse(w, f)), want, 1e-12 * want)
          << maglev::metrics::weightingName(w) << " at " << f << " Hz";
    }
}

TEST(ComfortWeighting, WkReadsAsIso2631Table3) {
  // ISO 2631-1:1997 Table 3, Wk weighting factors (x 1000) at the nominal 0.5 ... 80 Hz, as
  // published to three decimals: the SPEC 13 transfer function agrees within one unit of the
  // last (at 1.25 and 16 Hz it reads 484.5 and 768.7 against the table's 484 and 768).
  const std::vector<int> table = {418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054,
                                  1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132};
  ASSERT_EQ(table.size(), kCentres.size());
  for (std::size_t i = 0; i < kCentres.size(); ++i)
    EXPECT_NEAR(std::abs(maglev::metrics::weightingResponse(Weighting::Wk, kCentres[i])) * 1000.0,
                table[i], 1.0)
        << kCentres[i] << " Hz";
}

TEST(ComfortWeighting, RealisedFilterAt1kHzStaysWithinATenthOfAPercent) {
  // The impulse-invariant filter's response (its exact transfer function) against the analog
  // closed form; the figures quoted in comfort.h and docs/formats.md.
  for (Weighting w : {Weighting::Wk, Weighting::Wb}) {
    double worst_low = 0.0;
    for (double f : kCentres) {
      const double analog = closedForm(w, f);
      const double sampled = std::abs(maglev::metrics::weightingResponseSampled(w, f, 1000.0));
      const double rel = sampled / analog - 1.0;
      EXPECT_LT(std::abs(rel), 1e-3) << maglev::metrics::weightingName(w) << " at " << f << " Hz";
      if (f <= 31.5) worst_low = std::max(worst_low, std::abs(rel));
      if (f == 80.0)
        std::printf("  %s at 80 Hz, 1 kHz rows: realised / analog - 1 = %+.3e\n",
                    maglev::metrics::weightingName(w), rel);
    }
    std::printf("  %s, 0.5-31.5 Hz: largest |realised / analog - 1| = %.3e\n",
                maglev::metrics::weightingName(w), worst_low);
    EXPECT_LT(worst_low, 1.2e-4);
  }
}

double rms(const std::vector<double>& y) {
  double s = 0.0;
  for (double v : y) s += v * v;
  return std::sqrt(s / static_cast<double>(y.size()));
}

std::vector<double> sine(double amp, double f, double fs, double seconds, double phase) {
  const auto n = static_cast<std::size_t>(std::llround(seconds * fs));
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i)
    x[i] = amp * std::sin(2.0 * kPi * f * static_cast<double>(i) / fs + phase);
  return x;
}

TEST(ComfortWeighting, PureSineWeightedRmsIsAmplitudeOverRootTwoTimesTheFactor) {
  const double fs = 1000.0, amp = 0.7;
  for (Weighting w : {Weighting::Wk, Weighting::Wb})
    for (double f : kCentres) {
      const double want = amp / std::sqrt(2.0) * closedForm(w, f);
      // Whole periods (100 s: every centre frequency has at most two decimals) and a record
      // of 60.37 s that ends mid-period; the phase is arbitrary.
      for (double seconds : {100.0, 60.37}) {
        const auto x = sine(amp, f, fs, seconds, 0.3);
        const double got = rms(maglev::metrics::weightedSignal(x, fs, w));
        EXPECT_NEAR(got, want, 0.005 * want)
            << maglev::metrics::weightingName(w) << " " << f << " Hz, " << seconds << " s";
        if (seconds == 100.0) {
          EXPECT_NEAR(got, want, 1e-3 * want) << f << " Hz, whole periods";
        }
      }
    }
}

TEST(ComfortWeighting, FilterRealisesItsOwnTransferFunction) {
  // A sine of whole periods through the filter gives |H_d(f)| to rounding.
  const double fs = 1000.0;
  for (double f : {0.5, 4.0, 80.0}) {
    const auto x = sine(1.0, f, fs, 20.0, 0.0);
    const double got = rms(maglev::metrics::weightedSignal(x, fs, Weighting::Wb)) * std::sqrt(2.0);
    const double want = std::abs(maglev::metrics::weightingResponseSampled(Weighting::Wb, f, fs));
    EXPECT_NEAR(got, want, 1e-9 * want) << f << " Hz";
  }
}

TEST(ComfortStats, MtvvVdvCrestOfAConstructedSignal) {
  // fs = 4 Hz, so the 1-s MTVV window holds 4 samples. y: 1 s of zeros, 1 s of 2, 1 s of zeros,
  // 1 s of 1 (16 samples, 4 s).
  std::vector<double> y(16, 0.0);
  for (int i = 4; i < 8; ++i) y[i] = 2.0;
  for (int i = 12; i < 16; ++i) y[i] = 1.0;
  const auto s = maglev::metrics::weightedStats(y, 4.0);
  // sum y^2 = 4*4 + 4*1 = 20 over 16 samples.
  EXPECT_DOUBLE_EQ(s.a_w, std::sqrt(20.0 / 16.0));
  // The 4-sample window over the 2's: RMS 2.
  EXPECT_DOUBLE_EQ(s.mtvv, 2.0);
  // VDV = (sum y^4 dt)^(1/4) = ((4*16 + 4*1) / 4)^(1/4) = 17^(1/4).
  EXPECT_NEAR(s.vdv, std::pow(17.0, 0.25), 1e-15);
  EXPECT_DOUBLE_EQ(s.peak, 2.0);
  EXPECT_NEAR(s.crest, 2.0 / std::sqrt(1.25), 1e-15);
  EXPECT_EQ(s.rows, 16);

  // A window straddling two pulses: y = 3 at sample 2 and 4 at sample 5 (fs 4 Hz): the best
  // 4-sample window holds both: sqrt((9 + 16) / 4) = 2.5.
  std::vector<double> z(12, 0.0);
  z[2] = 3.0, z[5] = -4.0;
  const auto t = maglev::metrics::weightedStats(z, 4.0);
  EXPECT_DOUBLE_EQ(t.mtvv, 2.5);
  EXPECT_NEAR(t.vdv, std::pow((81.0 + 256.0) / 4.0, 0.25), 1e-14);
  EXPECT_DOUBLE_EQ(t.peak, 4.0);

  // Shorter than the window: MTVV is the record's RMS.
  const std::vector<double> shortrec = {1.0, -1.0};
  EXPECT_DOUBLE_EQ(maglev::metrics::weightedStats(shortrec, 4.0).mtvv, 1.0);
}

TEST(ComfortStats, MtvvOfALongRecordDoesNotDrift) {
  // 1 h at 1 kHz of a unit square wave (RMS 1 in every window) with one 1-s burst of 3 at the
  // end: the running sum is recomputed once per window, so the maximum is 3 to rounding.
  const std::size_t n = 3600000;
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i) y[i] = (i / 7) % 2 ? 1.0 : -1.0;
  for (std::size_t i = n - 1000; i < n; ++i) y[i] = 3.0;
  EXPECT_NEAR(maglev::metrics::weightedStats(y, 1000.0).mtvv, 3.0, 1e-12);
}

TEST(ComfortIndex, NzIsSixTimesThe95thPercentileOfTheFiveSecondRms) {
  // fs = 2 Hz: a 5-s block is 10 samples. Blocks of constant |y| = 1, 3, 2, then 4 samples of
  // 100 that make no whole block (not used).
  std::vector<double> y;
  for (double level : {1.0, 3.0, 2.0})
    for (int i = 0; i < 10; ++i) y.push_back(i % 2 ? level : -level);
  for (int i = 0; i < 4; ++i) y.push_back(100.0);
  const auto c = maglev::metrics::comfortIndexVertical(y, 2.0);
  EXPECT_EQ(c.blocks, 3);
  // Sorted 1, 2, 3; position 0.95 * 2 = 1.9: 2 + 0.9 (3 - 2) = 2.9.
  ASSERT_TRUE(c.a_wb_95 && c.n_z);
  EXPECT_NEAR(*c.a_wb_95, 2.9, 1e-15);
  EXPECT_NEAR(*c.n_z, 17.4, 1e-14);
  EXPECT_FALSE(maglev::metrics::comfortIndexVertical(std::vector<double>(9, 1.0), 2.0).n_z);
  EXPECT_STREQ(maglev::metrics::comfortRating(0.99), "very comfortable");
  EXPECT_STREQ(maglev::metrics::comfortRating(1.0), "comfortable");
  EXPECT_STREQ(maglev::metrics::comfortRating(2.0), "medium");
  EXPECT_STREQ(maglev::metrics::comfortRating(4.0), "uncomfortable");
  EXPECT_STREQ(maglev::metrics::comfortRating(5.0), "very uncomfortable");
}

TEST(ComfortOf, RejectsBadRecordsAndNamesTheWeightings) {
  EXPECT_THROW(maglev::metrics::comfortOf(std::vector<double>{1.0}, 1000.0), std::invalid_argument);
  EXPECT_THROW(maglev::metrics::comfortOf(std::vector<double>{1.0, NAN}, 1000.0), std::invalid_argument);
  EXPECT_THROW(maglev::metrics::comfortOf(std::vector<double>{1.0, 2.0}, 0.0), std::invalid_argument);
  EXPECT_EQ(maglev::metrics::weightingOf("wk"), Weighting::Wk);
  EXPECT_EQ(maglev::metrics::weightingOf("Wb"), Weighting::Wb);
  EXPECT_THROW(maglev::metrics::weightingOf("Wd"), std::invalid_argument);
}

TEST(ComfortOf, RunMetricsAreTheWindowRowsOfTheSperlingSignal) {
  // The single point: metrics.comfort.center is comfortOf() of the accel rows in the window
  // (no curve, so the recorded column is the rated signal), bit for bit.
  auto sc = maglev::loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_pid_sine.toml",
                                 {"sim.duration=8"});
  maglev::sim::RunOptions opt;
  opt.keep_series = true;
  const auto r = maglev::sim::runScenario(sc, opt);
  std::size_t ti = 0, ai = 0;
  for (std::size_t i = 0; i < r.columns.size(); ++i) {
    if (r.columns[i] == "t") ti = i;
    if (r.columns[i] == "accel") ai = i;
  }
  std::vector<double> a;
  for (std::size_t k = 0; k < r.series[ti].size(); ++k)
    if (r.series[ti][k] >= 2.0 - 0.5e-4) a.push_back(r.series[ai][k]);
  const auto c = maglev::metrics::comfortOf(a, 1000.0);
  const auto& j = r.report["metrics"]["comfort"]["center"];
  EXPECT_EQ(j["a_wk"].get<double>(), c.wk.a_w);
  EXPECT_EQ(j["a_wb"].get<double>(), c.wb.a_w);
  EXPECT_EQ(j["mtvv_wk"].get<double>(), c.wk.mtvv);
  EXPECT_EQ(j["vdv_wb"].get<double>(), c.wb.vdv);
  EXPECT_EQ(j["crest_wk"].get<double>(), c.wk.crest);
  EXPECT_EQ(j["n_z_blocks"].get<int>(), 1);  // 6 s of window: one whole 5-s block
  EXPECT_EQ(j["n_z"].get<double>(), 6.0 * *c.index.a_wb_95);
  EXPECT_FALSE(r.report["metrics"]["comfort"].contains("front_end"));
}

}  // namespace
