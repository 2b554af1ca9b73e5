// End-to-end runs of the eight paper scenarios (shortened), determinism of the random cases,
// and the output column selection of the vehicle.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "maglev/io/config.h"
#include "maglev/sim/run.h"

namespace maglev::sim {
namespace {

const std::vector<std::string> kPaperScenarios = {
    "straight_sine_pidsat",   "straight_sine_robustpi", "straight_random_pidsat",
    "straight_random_robustpi", "vcurve_sine_pidsat",   "vcurve_sine_robustpi",
    "vcurve_random_pidsat",   "vcurve_random_robustpi"};

std::string scenarioPath(const std::string& stem) {
  return std::string(MAGLEV_SOURCE_DIR) + "/scenarios/paper/" + stem + ".toml";
}

/// The paper scenario, shortened to 2.2 s with a 0.2 s metrics window.
Scenario shortScenario(const std::string& stem, std::vector<std::string> extra = {}) {
  std::vector<std::string> ov = {"sim.duration=2.2", "sim.metrics_from=2.0", "output.every=1e-3"};
  ov.insert(ov.end(), extra.begin(), extra.end());
  return loadScenario(scenarioPath(stem), ov);
}

void expectFiniteNumber(const nlohmann::json& m, const char* key, const std::string& what) {
  ASSERT_TRUE(m.contains(key)) << what << ": no " << key;
  ASSERT_TRUE(m.at(key).is_number()) << what << ": " << key << " = " << m.at(key).dump();
  EXPECT_TRUE(std::isfinite(m.at(key).get<double>())) << what << ": " << key;
}

class VehicleRunPaper : public ::testing::TestWithParam<std::string> {};

TEST_P(VehicleRunPaper, ShortRunEndsOkWithFiniteMetrics) {
  const std::string stem = GetParam();
  const Scenario sc = shortScenario(stem);
  EXPECT_EQ(sc.sim.plant, "vehicle");
  EXPECT_DOUBLE_EQ(sc.sim.duration, 2.2);
  const RunResult r = runScenario(sc, RunOptions{});
  ASSERT_EQ(r.status, RunStatus::ok) << stem;
  EXPECT_EQ(r.report.at("status").get<std::string>(), "ok");
  const auto& m = r.report.at("metrics");
  for (const char* k : {"W", "W_front_end", "W_rear_end", "W_raw", "a_m_rms", "a_m_rms_raw",
                        "max_e_front_mm", "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm"})
    expectFiniteNumber(m, k, stem);
  EXPECT_TRUE(m.at("W_rating").is_string()) << stem;
  EXPECT_TRUE(m.at("contacts").is_number_integer()) << stem;
  EXPECT_GE(m.at("contacts").get<long long>(), 0);
  // The window: 2.0 .. 2.2 s, 2001 steps, 201 rows at 1 kHz.
  EXPECT_DOUBLE_EQ(m.at("window").at("from").get<double>(), 2.0);
  EXPECT_NEAR(m.at("window").at("to").get<double>(), 2.2, 1e-12);
  EXPECT_EQ(m.at("window").at("steps").get<long long>(), 2001);
  EXPECT_EQ(m.at("window").at("rows").get<long long>(), 201);
  // Errors are non-negative and max >= rms; the units are reported.
  EXPECT_GE(m.at("max_e_front_mm").get<double>(), m.at("e_rms_front_mm").get<double>());
  EXPECT_GE(m.at("max_e_rear_mm").get<double>(), m.at("e_rms_rear_mm").get<double>());
  EXPECT_EQ(m.at("front_unit").get<std::string>(), "1L_front");
  EXPECT_EQ(m.at("rear_unit").get<std::string>(), "1L_rear");
  EXPECT_EQ(m.at("units").size(), 20u);
  // The default columns were recorded in memory only when asked.
  EXPECT_TRUE(r.series.empty());
  EXPECT_EQ(r.columns.front(), "t");
}

INSTANTIATE_TEST_SUITE_P(Vehicle, VehicleRunPaper, ::testing::ValuesIn(kPaperScenarios),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

TEST(VehicleRun, RandomCasesAreDeterministic) {
  for (const std::string stem : {"straight_random_pidsat", "straight_random_robustpi",
                                 "vcurve_random_pidsat", "vcurve_random_robustpi"}) {
    // Shorter still (1.5 s): the random input reaches the coils from t = 1 s.
    const Scenario sc = loadScenario(scenarioPath(stem), {"sim.duration=1.5",
                                                          "sim.metrics_from=1.3"});
    RunOptions opt;
    opt.keep_series = true;
    const RunResult a = runScenario(sc, opt);
    const RunResult b = runScenario(sc, opt);
    ASSERT_EQ(a.status, RunStatus::ok) << stem;
    EXPECT_EQ(a.report.at("metrics"), b.report.at("metrics")) << stem;
    EXPECT_EQ(a.report.at("events"), b.report.at("events")) << stem;
    ASSERT_EQ(a.series.size(), b.series.size());
    for (std::size_t i = 0; i < a.series.size(); ++i)
      EXPECT_EQ(a.series[i], b.series[i]) << stem << " column " << a.columns[i];
  }
}

TEST(VehicleRun, ASeedChangesTheRandomCase) {
  const RunResult a = runScenario(shortScenario("straight_random_pidsat"), RunOptions{});
  const RunResult b =
      runScenario(shortScenario("straight_random_pidsat", {"track.irregularity.seed=2"}), RunOptions{});
  EXPECT_NE(a.report["metrics"]["max_e_front_mm"].get<double>(),
            b.report["metrics"]["max_e_front_mm"].get<double>());
}

TEST(VehicleRun, SagWithoutLevelingOverloadsTheEndUnits) {
  // The sag moved to s = 10 m so that the short run is inside it over the whole window
  // (2..4 s: the body centre at 25..75 m of the 10..80 m sag). SPEC 4: with exact rigid
  // geometry ('none') about 10 kN moves onto each end unit; the ideal leveling removes it.
  auto run = [](const std::string& leveling) {
    return runScenario(loadScenario(scenarioPath("vcurve_sine_pidsat"),
                                    {"sim.duration=4.0", "sim.metrics_from=2.0",
                                     "track.curve.start=10", "vehicle.leveling=" + leveling}),
                       RunOptions{});
  };
  const RunResult ideal = run("ideal"), none = run("none");
  ASSERT_EQ(ideal.status, RunStatus::ok);
  ASSERT_EQ(none.status, RunStatus::ok);
  const auto& mi = ideal.report["metrics"];
  const auto& mn = none.report["metrics"];
  EXPECT_EQ(mi["contacts"].get<long long>(), 0);
  EXPECT_FALSE(ideal.report["failure"].get<bool>());
  // The curve's own acceleration is subtracted from a_m,RMS (SPEC 7).
  EXPECT_LT(mi["a_m_rms"].get<double>(), mi["a_m_rms_raw"].get<double>());
  // The end units (front of bogie 1, rear of bogie 5) need ~20 A more without leveling, and
  // the run touches down inside the window.
  for (const char* u : {"1L_front", "1R_front", "5L_rear", "5R_rear"}) {
    const double pi = mi["units"][u]["peak_current"].get<double>();
    const double pn = mn["units"][u]["peak_current"].get<double>();
    EXPECT_GT(pn, pi + 15.0) << u;
  }
  EXPECT_GT(mn["contacts"].get<long long>(), 0);
  EXPECT_TRUE(none.report["failure"].get<bool>());
}

TEST(VehicleRun, ColumnGlobSelectsTheModulesGaps) {
  // 'gap_1L_*' matches the two unit gaps and the four coil gaps of module 1L; not the gap
  // rates ('gap_rate_1L_...' does not start with 'gap_1L_').
  const std::vector<std::string> expected = {"t",          "gap_1L_front", "gap_1L_rear",
                                             "gap_1L_c1",  "gap_1L_c2",    "gap_1L_c3",
                                             "gap_1L_c4"};
  const Scenario sc = loadScenario(scenarioPath("straight_sine_pidsat"),
                                   {"sim.duration=0.1", "sim.metrics_from=0.05",
                                    "output.every=1e-3", "output.columns=gap_1L_*"});
  ASSERT_EQ(sc.output.columns, std::vector<std::string>{"gap_1L_*"});
  EXPECT_EQ(resolveColumns(sc), expected);
  RunOptions opt;
  opt.keep_series = true;
  const RunResult r = runScenario(sc, opt);
  ASSERT_EQ(r.status, RunStatus::ok);
  EXPECT_EQ(r.columns, expected);
  ASSERT_EQ(r.series.size(), expected.size());
  for (const auto& s : r.series) EXPECT_EQ(s.size(), 101u);
  // At t = 0 the vehicle sits on its skids: every gap reads 20 mm.
  for (std::size_t i = 1; i < r.series.size(); ++i) EXPECT_NEAR(r.series[i][0], 0.020, 1e-12);
  // The unit gap is the mean of its two coils' gaps.
  for (std::size_t n = 0; n < r.series[0].size(); ++n) {
    EXPECT_NEAR(r.series[1][n], 0.5 * (r.series[3][n] + r.series[4][n]), 1e-15);
    EXPECT_NEAR(r.series[2][n], 0.5 * (r.series[5][n] + r.series[6][n]), 1e-15);
  }
}

// Every unit's window statistics (kept in per-unit arrays and updated in lanes) against the
// run's own time series with every step recorded: the largest and RMS gap error, the peak and
// RMS current, and the time at either current limit: started at 6 mm, under the 10 mm target,
// the units first switch their currents off, then hold them at I_max (lowered to 90 A).
TEST(VehicleRun, UnitMetricsEqualTheirTimeSeries) {
  const Scenario sc = loadScenario(
      scenarioPath("straight_random_robustpi"),
      {"sim.duration=0.4", "sim.metrics_from=0.0", "output.every=1e-4",
       "controller.current_max=90", "sim.initial_gap=0.006",
       "output.columns=gap_*_front,gap_*_rear,current_*"});
  RunOptions opt;
  opt.keep_series = true;
  const RunResult r = runScenario(sc, opt);
  ASSERT_EQ(r.status, RunStatus::ok);
  const auto& units = r.report["metrics"]["units"];
  ASSERT_EQ(units.size(), 20u);
  double limited = 0.0;
  long long off_steps = 0, max_steps = 0;
  for (const auto& [name, u] : units.items()) {
    auto col = [&](const std::string& c) -> const std::vector<double>& {
      const auto it = std::find(r.columns.begin(), r.columns.end(), c);
      if (it == r.columns.end()) throw std::runtime_error("no column " + c);
      return r.series[static_cast<std::size_t>(it - r.columns.begin())];
    };
    const auto& gap = col("gap_" + name);
    const auto& cur = col("current_" + name);
    ASSERT_EQ(gap.size(), 4001u);
    double e_max = 0.0, e_sq = 0.0, i_max = 0.0, i_sq = 0.0;
    long long at_limit = 0;
    for (std::size_t n = 0; n < gap.size(); ++n) {
      const double e = gap[n] - sc.sim.target_gap, i = cur[n];
      e_max = std::max(e_max, std::abs(e)), e_sq += e * e;
      i_max = std::max(i_max, std::abs(i)), i_sq += i * i;
      at_limit += (i >= sc.controller.current_max || i <= 0.0) ? 1 : 0;
      off_steps += i <= 0.0 ? 1 : 0;
      max_steps += i >= sc.controller.current_max ? 1 : 0;
    }
    const double rows = static_cast<double>(gap.size());
    EXPECT_NEAR(u["max_e_mm"].get<double>(), e_max * 1e3, 1e-12) << name;
    EXPECT_NEAR(u["e_rms_mm"].get<double>(), std::sqrt(e_sq / rows) * 1e3, 1e-12) << name;
    EXPECT_EQ(u["peak_current"].get<double>(), i_max) << name;
    EXPECT_NEAR(u["rms_current"].get<double>(), std::sqrt(i_sq / rows), 1e-9) << name;
    EXPECT_NEAR(u["time_at_limit"].get<double>(), static_cast<double>(at_limit) * sc.sim.dt,
                1e-12) << name;
    limited += u["time_at_limit"].get<double>();
  }
  EXPECT_GT(limited, 0.0);  // the statistics of the limits were exercised, both of them
  EXPECT_GT(off_steps, 0);
  EXPECT_GT(max_steps, 0);
}

TEST(VehicleRun, DefaultAndAllColumns) {
  Scenario sc = shortScenario("straight_sine_robustpi");
  const auto all = availableColumns(sc);
  const auto def = resolveColumns(sc);
  EXPECT_EQ(def.front(), "t");
  EXPECT_EQ(all.front(), "t");
  for (const auto& c : def) EXPECT_NE(std::find(all.begin(), all.end(), c), all.end()) << c;
  // RobustPI adds b_hat and adaptive gain of the metrics units to the defaults.
  EXPECT_NE(std::find(def.begin(), def.end(), "b_hat_1L_front"), def.end());
  sc.output.columns = {"all"};
  EXPECT_EQ(resolveColumns(sc), all);
}

TEST(VehicleRun, UnknownColumnThrowsWithASuggestion) {
  Scenario sc = shortScenario("straight_sine_pidsat");
  sc.output.columns = {"gap_1L_frnt"};
  try {
    runScenario(sc, RunOptions{});
    FAIL() << "no ColumnError";
  } catch (const ColumnError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("output.columns"), std::string::npos) << what;
    EXPECT_NE(what.find("gap_1L_frnt"), std::string::npos) << what;
    EXPECT_NE(what.find("did you mean 'gap_1L_front'"), std::string::npos) << what;
  }
  EXPECT_THROW(resolveColumns(sc), ColumnError);
  // A glob that matches nothing is an error too.
  sc.output.columns = {"gap_9L_*"};
  EXPECT_THROW(resolveColumns(sc), ColumnError);
}

}  // namespace
}  // namespace maglev::sim
