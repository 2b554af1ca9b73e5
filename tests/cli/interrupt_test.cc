// An interrupted `maglev run` / `maglev reproduce` (SIGINT, SIGTERM) exits with status 4 and
// leaves complete files or none, never a temporary file (docs/cli.md "Signals",
// docs/reliability.md). The binary under test is MAGLEV_BINARY, started with fork/exec so that the
// signal goes to it alone and its exit status is its own.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/csv_reader.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

using namespace maglev::test;

std::string source(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }

/// Checks one output folder of an interrupted run: complete files or none, never a temporary
/// file; if complete, the CSV parses with rows every output.every up to the stop time and
/// metrics.json is valid with status "interrupted". Returns the stop time (-1 for no files).
double checkInterruptedFolder(const fs::path& dir) {
  EXPECT_TRUE(tempFiles(dir).empty()) << "temporary file left in " << dir;
  const bool csv = fs::exists(dir / "timeseries.csv"), js = fs::exists(dir / "metrics.json");
  EXPECT_EQ(csv, js) << "only one of the two files in " << dir;
  if (!csv || !js) return -1.0;

  const std::string text = slurp(dir / "metrics.json");
  json m;
  EXPECT_NO_THROW(m = json::parse(text)) << dir;
  EXPECT_EQ(m.value("status", ""), "interrupted") << dir;
  EXPECT_EQ(m.value("failure", false), true) << dir;
  const double t_end = m["run"]["t_end"].get<double>();
  const double every = m["scenario"]["output"]["every"].get<double>();
  const double duration = m["scenario"]["sim"]["duration"].get<double>();
  EXPECT_GE(t_end, 0.0);
  EXPECT_LT(t_end, duration) << "the run was not stopped early";

  const auto table = maglev::io::readCsv((dir / "timeseries.csv").string());  // throws if not valid
  const auto t = maglev::io::column(table, "t");
  EXPECT_GE(t.size(), 1u);
  if (t.empty()) return t_end;
  EXPECT_EQ(t.front(), 0.0);
  // Rows every output.every from 0 up to the stop time, the last one at or before it.
  const auto rows = static_cast<std::size_t>(std::floor(t_end / every + 1e-9)) + 1;
  EXPECT_EQ(t.size(), rows) << "t_end " << t_end << " every " << every;
  EXPECT_LE(t.back(), t_end + 1e-12);
  EXPECT_GT(t.back(), t_end - every - 1e-12);
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (!(t[i] > t[i - 1])) {
      ADD_FAILURE() << "t not increasing at row " << i;
      break;
    }
  }
  for (const char* bad : {"nan", "inf"}) {
    EXPECT_EQ(slurp(dir / "timeseries.csv").find(bad), std::string::npos) << bad;
    EXPECT_EQ(text.find(bad), std::string::npos) << bad;
  }
  return t_end;
}

struct SignalCase {
  int sig;
  const char* name;
};

class InterruptRun : public ::testing::TestWithParam<SignalCase> {};

TEST_P(InterruptRun, ExitFourCompleteFilesNoTemporary) {
  const TempDir tmp;
  const fs::path work = tmp.path() / "work";
  fs::create_directories(work);
  // 240 s simulated: several seconds of wall time even at the fastest, so the signal lands
  // mid-run.
  const Child c = startMaglev({"run", source("scenarios/paper/vcurve_random_robustpi.toml"), "--out", "res",
                         "--set", "sim.duration=240"},
                        work, tmp.path());
  ASSERT_GT(c.pid, 0);
  // The temporary CSV appears once the run has its handlers and has started; then ~0.5 s more.
  const bool started = waitForFile(work / "res", "timeseries.csv.tmp.", std::chrono::seconds(120));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(::kill(c.pid, GetParam().sig), 0);
  const auto t_sig = Clock::now();
  const int status = waitFor(c.pid, std::chrono::seconds(120));
  const double stop_latency = std::chrono::duration<double>(Clock::now() - t_sig).count();
  EXPECT_TRUE(started) << "the run never created its temporary file";
  ASSERT_NE(status, -1) << "the run did not stop within 120 s of the signal";
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 4) << slurp(c.err);
  const std::string err = slurp(c.err);
  EXPECT_NE(err.find("maglev run: interrupted at t = "), std::string::npos) << err;
  EXPECT_NE(err.find("complete files written up to then"), std::string::npos) << err;
  const double t_end = checkInterruptedFolder(work / "res");
  EXPECT_GT(t_end, 0.0) << "files were written, the stop time should be past the start";
  // Only the two result files in the folder.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(work / "res")) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"metrics.json", "timeseries.csv"}));
  RecordProperty("stop_time_s", std::to_string(t_end));
  RecordProperty("stop_latency_s", std::to_string(stop_latency));
  std::printf("[ interrupt ] %s: exit 4, stopped at t = %g s simulated, %.3f s after the signal\n",
              GetParam().name, t_end, stop_latency);
}

INSTANTIATE_TEST_SUITE_P(Signals, InterruptRun,
                         ::testing::Values(SignalCase{SIGINT, "SIGINT"}, SignalCase{SIGTERM, "SIGTERM"}),
                         [](const ::testing::TestParamInfo<SignalCase>& param_info) {
                           return std::string(param_info.param.name);
                         });

// `reproduce` interrupted: status 4, no table, every case folder complete or empty.
TEST(InterruptReproduce, ExitFourNoTableCompleteCaseFolders) {
  const TempDir tmp;
  const fs::path work = tmp.path() / "work";
  fs::create_directories(work);
  const Child c = startMaglev({"reproduce", "--out", "rep", "--jobs", "2", "--quiet", "--no-figures", "--set", "sim.duration=60"},
                        work, tmp.path());
  ASSERT_GT(c.pid, 0);
  const bool started = waitForFile(work / "rep", "timeseries.csv.tmp.", std::chrono::seconds(120));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(::kill(c.pid, SIGINT), 0);
  const int status = waitFor(c.pid, std::chrono::seconds(300));
  EXPECT_TRUE(started);
  ASSERT_NE(status, -1) << "reproduce did not stop within 300 s of the signal";
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 4) << slurp(c.err);
  EXPECT_NE(slurp(c.err).find("interrupted; the case folders hold complete files"), std::string::npos)
      << slurp(c.err);
  EXPECT_FALSE(fs::exists(work / "rep" / "table4.json"));
  EXPECT_FALSE(fs::exists(work / "rep" / "table4.md"));
  EXPECT_TRUE(tempFiles(work / "rep").empty());
  int with_files = 0;
  for (const auto& e : fs::directory_iterator(work / "rep")) {
    if (!e.is_directory()) continue;
    SCOPED_TRACE(e.path().string());
    if (checkInterruptedFolder(e.path()) >= 0.0) ++with_files;
  }
  EXPECT_GE(with_files, 1);
}

// The documented limit of SIGKILL: it cannot be caught, and it leaves a temporary file but never
// a partial result file under the final name.
TEST(InterruptRun, SigkillLeavesNoPartialResultFile) {
  const TempDir tmp;
  const fs::path work = tmp.path() / "work";
  fs::create_directories(work);
  // 240 s simulated: several seconds of wall time even at the fastest, so the signal lands
  // mid-run.
  const Child c = startMaglev({"run", source("scenarios/paper/vcurve_random_robustpi.toml"), "--out", "res",
                         "--set", "sim.duration=240"},
                        work, tmp.path());
  ASSERT_GT(c.pid, 0);
  ASSERT_TRUE(waitForFile(work / "res", "timeseries.csv.tmp.", std::chrono::seconds(120)));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ::kill(c.pid, SIGKILL);
  const int status = waitFor(c.pid, std::chrono::seconds(60));
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_FALSE(fs::exists(work / "res" / "timeseries.csv"));
  EXPECT_FALSE(fs::exists(work / "res" / "metrics.json"));
}

}  // namespace
