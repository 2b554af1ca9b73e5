// Numerical failure is an event, never a silent wrong number (issue 5, docs/reliability.md):
// a diverging run stops, says so, exits with 3 and keeps valid files with status "diverged"; no
// NaN or Inf reaches a CSV or JSON file, also for the shipped scenarios; current-limit and other
// episodes carry their time and place, with the longest one per kind summarised.

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/config.h"
#include "maglev/io/csv_reader.h"
#include "maglev/sim/run.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using namespace maglev::test;

/// Runs `maglev ARGS` in `cwd`; stdout and stderr are captured in `cwd`/stdout.txt and stderr.txt.
CmdResult maglev(const std::string& args, const fs::path& cwd) {
  return runCommand(maglevCommand(args), cwd, cwd / "stdout.txt", cwd / "stderr.txt");
}

std::string source(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }

/// Every number in `j` is finite (a JSON value in memory may hold NaN or Inf; the file must not).
void expectAllFinite(const json& j, const std::string& path = "") {
  if (j.is_number_float()) {
    EXPECT_TRUE(std::isfinite(j.get<double>())) << path;
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) expectAllFinite(*it, path + "." + it.key());
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) expectAllFinite(j[i], path + "[" + std::to_string(i) + "]");
  }
}

/// The paths of the nulls in `j`.
void nullsOf(const json& j, const std::string& path, std::vector<std::string>& out) {
  if (j.is_null()) out.push_back(path);
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) nullsOf(*it, path + "." + it.key(), out);
  if (j.is_array())
    for (std::size_t i = 0; i < j.size(); ++i) nullsOf(j[i], path + "[" + std::to_string(i) + "]", out);
}

/// No text a C++ or JSON writer uses for NaN or Inf.
void expectNoNanText(const std::string& text, const std::string& what) {
  for (const char* bad : {"nan", "NaN", "inf", "Inf", "Infinity"})
    EXPECT_EQ(text.find(bad), std::string::npos) << bad << " in " << what;
}

// The numerically diverging case of docs/cli.md: an explicit RK4 step of 1 ms is far too long
// for a contact stiffness of 1e11 N/m (every value is inside its documented range). With the
// metrics window from 0 the blow-up happens inside the window, the hardest case for the metrics.
const std::vector<std::string> kDiverging = {"contact.stiffness=1e11", "sim.dt=1e-3",
                                             "sim.control_period=1e-3", "sim.metrics_from=0"};

TEST(Divergence, LibraryStopsWithStatusDivergedAndFiniteMetrics) {
  const auto sc = maglev::loadScenario(source("scenarios/single_point_robustpi_sine.toml"), kDiverging);
  maglev::sim::RunOptions opt;
  opt.keep_series = true;
  const auto r = maglev::sim::runScenario(sc, opt);
  ASSERT_EQ(r.status, maglev::sim::RunStatus::diverged);
  const json& rep = r.report;
  EXPECT_EQ(rep["status"], "diverged");
  EXPECT_EQ(rep["failure"], true);
  const double t_end = rep["run"]["t_end"].get<double>();
  EXPECT_GT(t_end, 0.0);
  EXPECT_LT(t_end, sc.sim.duration);
  // The divergence is one episode of kind non_finite at the stop time.
  EXPECT_EQ(rep["events"]["counts"]["non_finite"], 1);
  bool found = false;
  for (const auto& e : rep["events"]["episodes"])
    if (e["kind"] == "non_finite") {
      found = true;
      EXPECT_DOUBLE_EQ(e["start"].get<double>(), t_end);
      EXPECT_EQ(e["place"], "plant");
    }
  EXPECT_TRUE(found);
  // Every number of the report is finite, and no metric had to be nulled.
  expectAllFinite(rep);
  EXPECT_EQ(rep["metrics"]["not_finite"], json::array());
  // The recorded series stops before the non-finite step and is finite.
  ASSERT_FALSE(r.series.empty());
  EXPECT_LT(r.series[0].back(), t_end);
  for (std::size_t j = 0; j < r.series.size(); ++j)
    for (double v : r.series[j]) ASSERT_TRUE(std::isfinite(v)) << r.columns[j];
  // A Sperling index is given only when it is a number; a rating only with an index.
  EXPECT_EQ(rep["metrics"]["W"].is_null(), rep["metrics"]["W_rating"].is_null());
  // The controller's final values are those of the last good step.
  EXPECT_TRUE(rep["metrics"]["controller"]["b_hat_front_final"].is_number());
}

TEST(Divergence, CliExitsThreeSaysSoAndWritesValidFiles) {
  const TempDir tmp;
  std::string args = "run " + quote(source("scenarios/single_point_robustpi_sine.toml")) + " --out res";
  for (const auto& s : kDiverging) args += " --set " + s;
  const CmdResult r = maglev(args, tmp.path());
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("maglev run: the run diverged at t = "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("results up to then written"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("status diverged (FAILED: see events)"), std::string::npos) << r.out;
  expectNoNanText(r.out, "the summary");

  const std::string js = slurp(tmp.path() / "res" / "metrics.json");
  const std::string csv = slurp(tmp.path() / "res" / "timeseries.csv");
  expectNoNanText(js, "metrics.json");
  expectNoNanText(csv, "timeseries.csv");
  const json m = json::parse(js);
  EXPECT_EQ(m["status"], "diverged");
  EXPECT_EQ(m["failure"], true);
  EXPECT_EQ(m["metrics"]["not_finite"], json::array());
  // Nulls only where documented (no Sperling index or comfort figures on too short or
  // meaningless data, and the ratings that go with them: docs/formats.md 3.2, 3.6).
  std::vector<std::string> nulls;
  nullsOf(m, "", nulls);
  for (const auto& n : nulls)
    EXPECT_TRUE(n == ".metrics.W" || n == ".metrics.W_rating" || n == ".metrics.W_raw" ||
                n.rfind(".metrics.comfort.", 0) == 0)
        << n;
  // The CSV is valid (the strict reader refuses nan and inf) and ends before the stop time.
  const auto table = maglev::io::readCsv((tmp.path() / "res" / "timeseries.csv").string());
  const auto t = maglev::io::column(table, "t");
  ASSERT_GE(t.size(), 2u);
  EXPECT_LT(t.back(), m["run"]["t_end"].get<double>());
  EXPECT_NEAR(t.back(), m["run"]["t_end"].get<double>() - 1e-3, 1e-12);
  EXPECT_EQ(t.size(), static_cast<std::size_t>(std::llround(t.back() / 1e-3)) + 1);
  // No temporary files.
  for (const auto& e : fs::directory_iterator(tmp.path() / "res"))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

// The vehicle: air springs of 1e9 N/m (the top of their range) are too stiff for a 1 ms step.
TEST(Divergence, VehicleDivergesToo) {
  const TempDir tmp;
  const CmdResult r = maglev("run " + quote(source("scenarios/paper/straight_sine_pidsat.toml")) +
                                 " --out res --quiet --set vehicle.spring_stiffness=1e9 --set sim.dt=1e-3"
                                 " --set sim.control_period=1e-3 --set sim.metrics_from=0",
                             tmp.path());
  EXPECT_EQ(r.status, 3) << r.err;
  const std::string js = slurp(tmp.path() / "res" / "metrics.json");
  expectNoNanText(js, "metrics.json");
  expectNoNanText(slurp(tmp.path() / "res" / "timeseries.csv"), "timeseries.csv");
  const json m = json::parse(js);
  EXPECT_EQ(m["status"], "diverged");
  EXPECT_EQ(m["metrics"]["not_finite"], json::array());
  EXPECT_NO_THROW(maglev::io::readCsv((tmp.path() / "res" / "timeseries.csv").string()));
}

// Every shipped scenario, every column, its full duration: no NaN or Inf in the time series or the
// report, and every episode has a kind, a place, a start inside the run and a positive duration.
class ShippedOutputs : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedOutputs, AreFiniteWithTimedAndPlacedEpisodes) {
  const auto sc = maglev::loadScenario(source(GetParam()), {"output.columns=all"});
  maglev::sim::RunOptions opt;
  opt.keep_series = true;
  const auto r = maglev::sim::runScenario(sc, opt);
  EXPECT_EQ(r.status, maglev::sim::RunStatus::ok);
  for (std::size_t j = 0; j < r.series.size(); ++j)
    for (double v : r.series[j]) ASSERT_TRUE(std::isfinite(v)) << r.columns[j];
  expectAllFinite(r.report);
  EXPECT_EQ(r.report["metrics"]["not_finite"], json::array());
  expectNoNanText(r.report.dump(), "metrics.json");

  const json& ev = r.report["events"];
  const double t_end = r.report["run"]["t_end"].get<double>();
  for (const auto& e : ev["episodes"]) {
    EXPECT_TRUE(e["kind"].is_string());
    EXPECT_TRUE(e["place"].is_string() && !e["place"].get<std::string>().empty()) << e;
    EXPECT_GE(e["start"].get<double>(), 0.0) << e;
    EXPECT_LE(e["start"].get<double>(), t_end) << e;
    EXPECT_GT(e["duration"].get<double>(), 0.0) << e;
  }
  // The per-kind summary: for every kind with an episode, the longest, where and when; it is one
  // of the listed episodes (when none was cut off) and no listed one is longer.
  for (auto it = ev["counts"].begin(); it != ev["counts"].end(); ++it) {
    const std::string kind = it.key();
    ASSERT_EQ(ev["longest"].contains(kind), it->get<long long>() > 0) << kind;
    if (it->get<long long>() == 0) continue;
    const json& l = ev["longest"][kind];
    double max_listed = 0.0;
    bool listed = false;
    for (const auto& e : ev["episodes"]) {
      if (e["kind"] != kind) continue;
      max_listed = std::max(max_listed, e["duration"].get<double>());
      listed = listed || (e["place"] == l["place"] && e["start"] == l["start"] &&
                          e["duration"] == l["duration"]);
    }
    EXPECT_GE(l["duration"].get<double>(), max_listed) << kind;
    if (!ev["episodes_truncated"].get<bool>()) {
      EXPECT_TRUE(listed) << kind << ": " << l;
    }
  }
}

std::vector<std::string> shipped() {
  std::vector<std::string> out;
  for (const char* dir : {"scenarios", "scenarios/paper"})
    for (const auto& e : fs::directory_iterator(source(dir)))
      if (e.path().extension() == ".toml") out.push_back(std::string(dir) + "/" + e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

INSTANTIATE_TEST_SUITE_P(Shipped, ShippedOutputs, ::testing::ValuesIn(shipped()),
                         [](const ::testing::TestParamInfo<std::string>& param_info) {
                           std::string s = param_info.param;
                           for (char& c : s)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return s;
                         });

// Current-limit episodes carry time and place (the unit), and the longest one is summarised.
TEST(Episodes, CurrentLimitEpisodesHaveTimeAndPlace) {
  // The vehicle lifts off its skids with the units at their upper current limit.
  const auto sc = maglev::loadScenario(source("scenarios/paper/straight_sine_pidsat.toml"),
                                       {"sim.duration=2.5"});
  const auto r = maglev::sim::runScenario(sc, {});
  const json& ev = r.report["events"];
  ASSERT_GT(ev["counts"]["current_upper_limit"].get<long long>(), 0);
  const json& l = ev["longest"]["current_upper_limit"];
  EXPECT_TRUE(l["place"].is_string());
  EXPECT_NE(l["place"].get<std::string>().find("_"), std::string::npos) << l;  // e.g. 1L_front
  EXPECT_GT(l["duration"].get<double>(), 0.0);
  for (const auto& e : ev["episodes"])
    if (e["kind"] == "current_upper_limit") {
      EXPECT_TRUE(e["place"].get<std::string>().find("_front") != std::string::npos ||
                  e["place"].get<std::string>().find("_rear") != std::string::npos)
          << e;
      EXPECT_GE(e["start"].get<double>(), 0.0);
    }
}

// A text key given bytes that are not UTF-8 through --set (the shell passes any bytes) used to
// make the JSON writer throw after the run: timeseries.csv written, metrics.json lost, status 1.
TEST(Robustness, NonUtf8NameStillGivesCompleteFiles) {
  const TempDir tmp;
  const CmdResult r = maglev("run " + quote(source("scenarios/single_point_pid_sine.toml")) +
                                 " --out res --quiet --set sim.duration=2.5 --set " +
                                 quote("name=bad \xff\xfe name"),
                             tmp.path());
  EXPECT_EQ(r.status, 0) << r.err;
  const json m = json::parse(slurp(tmp.path() / "res" / "metrics.json"));  // valid JSON, valid UTF-8
  EXPECT_EQ(m["scenario"]["name"], "bad \xef\xbf\xbd\xef\xbf\xbd name");   // U+FFFD twice
  EXPECT_TRUE(fs::exists(tmp.path() / "res" / "timeseries.csv"));
}

// Resource limits (docs/reliability.md): a one-hour run at the default step and output rate is
// within the default sim.max_steps and output.max_rows; a longer one is refused, saying how to
// raise the bound.
TEST(Limits, OneHourAtTheDefaultRatesIsWithinTheDefaultBounds) {
  for (const char* plant : {"single_point", "vehicle"}) {
    const auto sc = maglev::parseScenario(std::string("[sim]\nplant = \"") + plant +
                                              "\"\nduration = 3600\n",
                                          "hour.toml");
    EXPECT_EQ(sc.sim.dt, 1e-4);
    EXPECT_EQ(sc.output.every, 1e-3);
    EXPECT_LE(3600.0 / sc.sim.dt, sc.sim.max_steps);      // 3.6e7 steps <= 1e8
    EXPECT_LE(3600.0 / sc.output.every + 1, sc.output.max_rows);  // 3.6e6 rows <= 5e6
  }
  try {
    maglev::parseScenario("[sim]\nduration = 7200\n", "two_hours.toml");
    FAIL() << "accepted";
  } catch (const maglev::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("raise output.max_rows to allow it"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(maglev::parseScenario("[sim]\nduration = 7200\n", "two_hours.toml",
                                        {"output.max_rows=1e7"}));
}

// Column globs (output.columns) are matched in polynomial time: a pattern of 40 stars used to
// hang the run before it started. The matcher agrees with the plain recursive definition.
bool referenceGlob(std::string_view pat, std::string_view s) {
  if (pat.empty()) return s.empty();
  if (pat[0] == '*') {
    for (std::size_t i = 0; i <= s.size(); ++i)
      if (referenceGlob(pat.substr(1), s.substr(i))) return true;
    return false;
  }
  return !s.empty() && (pat[0] == '?' || pat[0] == s[0]) && referenceGlob(pat.substr(1), s.substr(1));
}

TEST(ColumnGlobs, ManyStarsAreFastAndMatchingIsExact) {
  auto sc = maglev::loadScenario(source("scenarios/paper/straight_sine_robustpi.toml"));
  const auto all = maglev::sim::availableColumns(sc);
  const auto t0 = std::chrono::steady_clock::now();
  sc.output.columns = {std::string(40, '*') + "x"};
  EXPECT_THROW(maglev::sim::resolveColumns(sc), maglev::sim::ColumnError);
  sc.output.columns = {std::string(40, '*') + "_" + std::string(40, '*')};
  const auto with_underscore = static_cast<std::size_t>(std::count_if(
      all.begin(), all.end(), [](const std::string& c) { return c.find('_') != std::string::npos; }));
  EXPECT_EQ(maglev::sim::resolveColumns(sc).size(), with_underscore + 1);  // and t
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  for (const std::string pat : {"gap_*", "*_front", "gap_?L_*", "*accel*", "b_hat_1?_*", "t", "*",
                                "?", "g*p*_*r*r", "**gap**", "current_1L_fron?", "*z*z*"}) {
    std::vector<std::string> want = {"t"};
    for (const auto& c : all)
      if (c != "t" && referenceGlob(pat, c)) want.push_back(c);
    sc.output.columns = {pat};
    if (want.size() == 1 && !referenceGlob(pat, "t")) {
      EXPECT_THROW(maglev::sim::resolveColumns(sc), maglev::sim::ColumnError) << pat;
      continue;
    }
    // resolveColumns keeps the order of availableColumns, t first.
    EXPECT_EQ(maglev::sim::resolveColumns(sc), want) << pat;
  }
}

}  // namespace
