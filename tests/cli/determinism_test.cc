// Determinism (issue 5, docs/reliability.md): the same scenario and seed give bit-identical
// outputs across runs, across `maglev reproduce --jobs` values, and between the CLI and the
// library call (runScenario), apart from the wall-time fields.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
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

/// `maglev ARGS` in `cwd`; returns the exit status (stdout and stderr discarded into `cwd`/..).
int maglev(const std::string& args, const fs::path& cwd) {
  return runCommand(maglevCommand(args), cwd, "/dev/null", cwd / ".." / "stderr.txt").status;
}

std::string source(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

/// The two texts are byte for byte equal except on lines that contain `volatile_marker` in both
/// (the wall-time fields), which must then be at the same line numbers.
void expectIdenticalBut(const std::string& a, const std::string& b, const std::string& volatile_marker,
                        const std::string& what) {
  const auto la = lines(a), lb = lines(b);
  ASSERT_EQ(la.size(), lb.size()) << what;
  int differing = 0;
  for (std::size_t i = 0; i < la.size(); ++i) {
    if (la[i] == lb[i]) continue;
    const bool volatile_line = la[i].find(volatile_marker) != std::string::npos &&
                               lb[i].find(volatile_marker) != std::string::npos;
    EXPECT_TRUE(volatile_line) << what << " line " << i + 1 << ":\n  " << la[i] << "\n  " << lb[i];
    if (!volatile_line && ++differing > 5) return;
  }
  EXPECT_EQ(a.back(), b.back()) << what;  // the same final newline
}

const std::vector<std::string> kCases = {
    "straight_sine_pidsat",  "straight_sine_robustpi",  "straight_random_pidsat",
    "straight_random_robustpi", "vcurve_sine_pidsat",  "vcurve_sine_robustpi",
    "vcurve_random_pidsat",  "vcurve_random_robustpi"};

TEST(Determinism, ReproduceJobsOneAndTwoGiveIdenticalFiles) {
  const TempDir tmp;
  const fs::path work = tmp.path() / "work";
  fs::create_directories(work);
  // --no-figures: the figures and report.html are drawn from these same files (and need Python).
  const std::string common = " --quiet --no-figures --set sim.duration=2.5";
  ASSERT_EQ(maglev("reproduce --out j1 --jobs 1" + common, work), 0) << slurp(tmp.path() / "stderr.txt");
  ASSERT_EQ(maglev("reproduce --out j2 --jobs 2" + common, work), 0) << slurp(tmp.path() / "stderr.txt");
  for (const auto& c : kCases) {
    SCOPED_TRACE(c);
    const std::string csv1 = slurp(work / "j1" / c / "timeseries.csv");
    const std::string csv2 = slurp(work / "j2" / c / "timeseries.csv");
    ASSERT_FALSE(csv1.empty());
    EXPECT_EQ(lines(csv1).size(), 2502u);  // header + t = 0 .. 2.5 s at 1 kHz
    EXPECT_TRUE(csv1 == csv2) << "timeseries.csv differs between --jobs 1 and --jobs 2";
    const std::string m1 = slurp(work / "j1" / c / "metrics.json");
    const std::string m2 = slurp(work / "j2" / c / "metrics.json");
    expectIdenticalBut(m1, m2, "\"wall_time_s\":", c + "/metrics.json");
    EXPECT_EQ(json::parse(m1)["status"], "ok");
  }
  EXPECT_TRUE(slurp(work / "j1" / "table4.json") == slurp(work / "j2" / "table4.json"));
  // table4.md differs only in its wall-time line (which also names the number of jobs).
  expectIdenticalBut(slurp(work / "j1" / "table4.md"), slurp(work / "j2" / "table4.md"), " s wall ",
                     "table4.md");
}

TEST(Determinism, TwoRunsOfARandomCaseAreBitIdentical) {
  const TempDir tmp;
  const fs::path work = tmp.path() / "work";
  fs::create_directories(work);
  const std::string scenario = quote(source("scenarios/paper/straight_random_robustpi.toml"));
  const std::string common = " --quiet --set sim.duration=2.5";
  ASSERT_EQ(maglev("run " + scenario + " --out a" + common, work), 0);
  ASSERT_EQ(maglev("run " + scenario + " --out b" + common, work), 0);
  ASSERT_EQ(maglev("run " + scenario + " --out c" + common + " --set track.irregularity.seed=2", work), 0);
  const std::string a = slurp(work / "a" / "timeseries.csv");
  EXPECT_TRUE(a == slurp(work / "b" / "timeseries.csv")) << "same seed, different time series";
  expectIdenticalBut(slurp(work / "a" / "metrics.json"), slurp(work / "b" / "metrics.json"),
                     "\"wall_time_s\":", "metrics.json");
  // Not vacuous: another seed gives another series.
  EXPECT_FALSE(a == slurp(work / "c" / "timeseries.csv")) << "the seed has no effect";
}

TEST(Determinism, CliAndLibraryGiveTheSameNumbers) {
  const TempDir tmp;
  const fs::path work = tmp.path() / "work";
  fs::create_directories(work);
  const std::string file = source("scenarios/paper/vcurve_random_pidsat.toml");
  const std::vector<std::string> sets = {"sim.duration=2.5", "output.columns=all"};
  std::string args = "run " + quote(file) + " --out cli --quiet";
  for (const auto& s : sets) args += " --set " + s;
  ASSERT_EQ(maglev(args, work), 0);

  const maglev::Scenario sc = maglev::loadScenario(file, sets);
  maglev::sim::RunOptions opt;
  opt.keep_series = true;
  const auto r = maglev::sim::runScenario(sc, opt);
  const auto table = maglev::io::readCsv((work / "cli" / "timeseries.csv").string());
  ASSERT_EQ(table.header, r.columns);
  for (std::size_t j = 0; j < r.columns.size(); ++j) {
    // The CSV holds the shortest text that reads back exactly: equal doubles, bit for bit.
    ASSERT_TRUE(table.columns[j] == r.series[j]) << "column " << r.columns[j];
  }
  json cli = json::parse(slurp(work / "cli" / "metrics.json"));
  json lib = r.report;
  cli["run"].erase("wall_time_s");
  lib["run"].erase("wall_time_s");
  cli["run"].erase("timeseries");  // the record of the file written, which the library run has not
  ASSERT_FALSE(lib["run"].contains("timeseries"));
  EXPECT_EQ(cli.dump(), lib.dump());
}

}  // namespace
