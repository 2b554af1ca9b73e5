// End-to-end tests of the `maglev` command line: every shipped scenario runs (shortened), writes
// the documented columns and a complete metrics.json; bad inputs exit with status 2, one message
// naming the file/line/key, and no output; `maglev sperling` agrees with metrics.json; --help
// and --version.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using namespace maglev::test;

/// Runs `maglev ARGS` with the working directory `cwd`; stdout and stderr are captured in files
/// outside `cwd` so that `cwd` shows only what maglev itself creates.
CmdResult maglev(const std::string& args, const fs::path& cwd) {
  static TempDir capture;
  static std::atomic<int> n{0};
  const int k = n++;
  return runCommand(maglevCommand(args), cwd, capture.path() / ("out" + std::to_string(k)),
                    capture.path() / ("err" + std::to_string(k)));
}

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  return cells;
}

std::string sourcePath(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }

/// Every shipped scenario: scenarios/*.toml and scenarios/paper/*.toml (paths relative to the
/// source root).
std::vector<std::string> shippedScenarios() {
  std::vector<std::string> out;
  for (const char* dir : {"scenarios", "scenarios/paper"}) {
    for (const auto& e : fs::directory_iterator(sourcePath(dir)))
      if (e.path().extension() == ".toml") out.push_back(std::string(dir) + "/" + e.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

class CliRunScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(CliRunScenario, ShortRunWritesColumnsRowsAndMetrics) {
  const TempDir tmp;
  const std::string scenario = sourcePath(GetParam());
  const CmdResult r = maglev("run " + quote(scenario) +
                                 " --out res --quiet --set sim.duration=2.5 --set sim.metrics_from=2",
                             tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");

  const auto lines = splitLines(slurp(tmp.path() / "res" / "timeseries.csv"));
  ASSERT_FALSE(lines.empty());
  const auto header = splitCsv(lines[0]);
  auto has = [&](const std::string& c) {
    return std::find(header.begin(), header.end(), c) != header.end();
  };
  const json m = json::parse(slurp(tmp.path() / "res" / "metrics.json"));
  ASSERT_TRUE(m.contains("metrics"));
  ASSERT_TRUE(m.contains("events"));
  ASSERT_TRUE(m.contains("scenario"));
  const std::string plant = m["scenario"]["sim"]["plant"].get<std::string>();
  const bool robust = m["scenario"]["controller"]["type"].get<std::string>() == "robustpi";
  EXPECT_EQ(header[0], "t");
  if (plant == "single_point") {
    const std::vector<std::string> first = {"t", "gap", "gap_rate", "current", "z_r", "accel"};
    ASSERT_GE(header.size(), first.size());
    EXPECT_TRUE(std::equal(first.begin(), first.end(), header.begin())) << lines[0];
    EXPECT_EQ(has("b_hat"), robust) << lines[0];
  } else {
    EXPECT_EQ(plant, "vehicle");
    for (const char* c : {"gap_1L_front", "current_1L_front", "body_accel_center"})
      EXPECT_TRUE(has(c)) << c << " missing in " << lines[0];
    EXPECT_EQ(has("b_hat_1L_front"), robust) << lines[0];
  }
  // duration / every + 1 rows (t = 0 and t = 2.5 s included), each complete.
  EXPECT_EQ(lines.size() - 1, 2501u);
  EXPECT_EQ(splitCsv(lines.back()).size(), header.size());
  EXPECT_NEAR(std::stod(splitCsv(lines.back())[0]), 2.5, 1e-12);
  EXPECT_DOUBLE_EQ(m["scenario"]["sim"]["duration"].get<double>(), 2.5);
  EXPECT_EQ(m["status"], "ok");
  EXPECT_EQ(m["metrics"]["contacts"].get<long long>(), 0);
  EXPECT_TRUE(m["metrics"]["W"].is_number());
  EXPECT_GT(m["metrics"]["e_rms_front_mm"].get<double>(), 0.0);
  EXPECT_TRUE(m["events"].contains("counts"));

  // `maglev sperling` on the written series reproduces the report's W (raw: the CSV holds the
  // raw acceleration; without a curve W_raw == W).
  std::string column = m["metrics"]["W_signal"].get<std::string>();
  if (plant == "vehicle") column = "body_accel_center";
  ASSERT_TRUE(has(column)) << column;
  const CmdResult sp = maglev("sperling res/timeseries.csv --column " + column + " --from 2 --json",
                              tmp.path());
  ASSERT_EQ(sp.status, 0) << sp.err;
  const double w_cli = json::parse(sp.out)["W"].get<double>();
  const double w_raw = m["metrics"]["W_raw"].get<double>();
  EXPECT_NEAR(w_cli, w_raw, 1e-9 * std::abs(w_raw));
}

std::string paramName(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

INSTANTIATE_TEST_SUITE_P(CliShipped, CliRunScenario, ::testing::ValuesIn(shippedScenarios()),
                         paramName);

TEST(CliRun, ShipsTheExpectedScenarios) {
  const auto all = shippedScenarios();
  EXPECT_GE(all.size(), 10u);
  for (const char* s : {"scenarios/single_point_pid_sine.toml",
                        "scenarios/single_point_robustpi_sine.toml",
                        "scenarios/paper/straight_sine_pidsat.toml",
                        "scenarios/paper/vcurve_random_robustpi.toml"})
    EXPECT_NE(std::find(all.begin(), all.end(), s), all.end()) << s;
}

TEST(CliSperling, MatchesMetricsJsonForTheSinglePoint) {
  const TempDir tmp;
  const CmdResult r = maglev("run " + quote(sourcePath("scenarios/single_point_pid_sine.toml")) +
                                 " --out res --quiet --set sim.duration=2.5 --set sim.metrics_from=2",
                             tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const json m = json::parse(slurp(tmp.path() / "res" / "metrics.json"));
  const CmdResult sp =
      maglev("sperling res/timeseries.csv --column accel --from 2 --json", tmp.path());
  ASSERT_EQ(sp.status, 0) << sp.err;
  const json s = json::parse(sp.out);
  const double w = m["metrics"]["W"].get<double>();
  EXPECT_NEAR(s["W"].get<double>(), w, 1e-9 * w);
  EXPECT_EQ(s["rows"].get<long long>(), 501);  // t = 2.000 .. 2.500 s at 1 kHz
  EXPECT_DOUBLE_EQ(s["sample_rate"].get<double>(), 1000.0);
  // The text form prints the same number.
  const CmdResult txt = maglev("sperling res/timeseries.csv --column accel --from 2", tmp.path());
  ASSERT_EQ(txt.status, 0) << txt.err;
  char buf[32];
  std::snprintf(buf, sizeof buf, "W = %.4f", w);
  EXPECT_NE(txt.out.find(buf), std::string::npos) << txt.out;
  // A column that does not exist is a bad input.
  const CmdResult bad = maglev("sperling res/timeseries.csv --column nope --from 2", tmp.path());
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("nope"), std::string::npos) << bad.err;
}

/// One bad input: the arguments after `maglev run`, files to create, and what the message names.
struct BadCase {
  const char* name;
  std::string file_name, file_text;  // written into the working directory when not empty
  std::string args;                  // after "maglev run"
  std::vector<std::string> expect;   // substrings of the one message
};

TEST(CliBadInput, ExitTwoOneMessageNoOutput) {
  const std::string sp = quote(sourcePath("scenarios/single_point_pid_sine.toml"));
  const std::vector<BadCase> cases = {
      {"unknown key via --set", "", "", sp + " --set sim.durationn=3",
       {"--set", "sim.durationn", "did you mean 'sim.duration'"}},
      {"out of range via --set", "", "", sp + " --set sim.dt=1",
       {"--set", "sim.dt", "out of range"}},
      {"wrong type via --set", "", "", sp + " --set sim.duration=abc",
       {"--set", "sim.duration", "expected a number"}},
      {"wrong type in a file", "wrong_type.toml", "name = \"x\"\n[sim]\nduration = \"long\"\n",
       "wrong_type.toml", {"wrong_type.toml:3", "sim.duration", "expected a number"}},
      {"out of range in a file", "range.toml", "name = \"x\"\n[controller]\ncurrent_max = 5000.0\n",
       "range.toml", {"range.toml:3", "controller.current_max", "out of range"}},
      {"unknown key in a file", "unknown.toml", "[sim]\n\nduratoin = 3.0\n", "unknown.toml",
       {"unknown.toml:3", "sim.duratoin"}},
      {"missing file", "", "", "no_such_scenario.toml", {"no_such_scenario.toml"}},
      {"malformed TOML", "malformed.toml", "name = \"x\"\n[sim]\nduration = = 3\n",
       "malformed.toml", {"malformed.toml:3"}},
      {"unknown output column", "", "", sp + " --set output.columns=gapp",
       {"--set: key 'output.columns'", "gapp", "did you mean 'gap'"}},
      {"RobustPI column under PIDSAT", "", "", sp + " --set output.columns=b_hat*",
       {"--set: key 'output.columns'", "b_hat*", "only with controller.type = \"robustpi\""}},
      {"unknown output column in a file", "columns.toml",
       "name = \"x\"\n[sim]\nplant = \"single_point\"\n\n[output]\ncolumns = [\"gap\", \"curent\"]\n",
       "columns.toml", {"columns.toml:6: key 'output.columns'", "curent", "did you mean 'current'"}},
      {"control period not a multiple of dt", "", "", sp + " --set sim.control_period=0.00015",
       {"--set", "sim.control_period"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const TempDir tmp;
    if (!c.file_name.empty()) tmp.write(c.file_name, c.file_text);
    const auto before = tmp.entries();
    // Once with an explicit --out, once with the default output folder (out/<name>).
    for (const std::string out : {" --out res", ""}) {
      const CmdResult r = maglev("run " + c.args + out, tmp.path());
      EXPECT_EQ(r.status, 2) << r.err;
      EXPECT_EQ(r.out, "");
      const auto lines = splitLines(r.err);
      EXPECT_EQ(lines.size(), 1u) << r.err;
      for (const auto& s : c.expect) EXPECT_NE(r.err.find(s), std::string::npos) << s << " in: " << r.err;
      EXPECT_EQ(tmp.entries(), before) << "a bad input must create no files or folders";
    }
  }
}

TEST(CliBadInput, MissingArgumentsExitTwo) {
  const TempDir tmp;
  EXPECT_EQ(maglev("run", tmp.path()).status, 2);
  EXPECT_EQ(maglev("", tmp.path()).status, 2);
  EXPECT_EQ(maglev("no-such-command", tmp.path()).status, 2);
  EXPECT_EQ(maglev("sperling x.csv", tmp.path()).status, 2);  // --column is required
  EXPECT_TRUE(tmp.entries().empty());
}

TEST(CliHelp, EverySubcommandAndVersion) {
  const TempDir tmp;
  for (const char* sub : {"", "run ", "sperling ", "keys ", "design ", "reproduce ", "linearize ", "tune "}) {
    const CmdResult r = maglev(std::string(sub) + "--help", tmp.path());
    EXPECT_EQ(r.status, 0) << sub << r.err;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub << r.out;
  }
  const CmdResult v = maglev("--version", tmp.path());
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("maglev"), std::string::npos) << v.out;
  EXPECT_TRUE(tmp.entries().empty());
}

}  // namespace
