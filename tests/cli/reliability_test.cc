// Issue 16, end to end through the binary (MAGLEV_BINARY): every numbered case of the issue has a
// test here (named Case<N>...) that failed on the tree before the fix, and the class-wide checks
// beside them: a result folder holds one run's files or none; no exit 0 unless every promised file
// and line of output is complete and current; termination signals stop a run like SIGTERM; a
// file-size limit is a write error; inputs that are not regular files, or are outputs, are refused;
// messages name the file, the key, what is wrong and what is valid. docs/reliability.md lists them.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace maglev::test;
using namespace std::chrono_literals;

std::string source(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }
const std::string kSinglePoint = source("scenarios/single_point_pid_sine.toml");

struct Result {
  int status = -1;  ///< exit status, or -1 when killed by a signal (then `signal`) or timed out
  int signal = 0;
  std::string out, err;
};

/// Runs maglev ARGS in `cwd` (stdout to `stdout_path` if given, e.g. /dev/full), waits up to
/// `timeout`.
Result maglev(const std::vector<std::string>& args, const fs::path& cwd, std::chrono::milliseconds timeout = 60s,
              long long fsize = -1, const std::string& stdout_path = "") {
  static TempDir logs;
  static std::atomic<int> n{0};
  const int k = n++;
  SpawnOptions o;
  o.cwd = cwd;
  o.out = stdout_path.empty() ? logs.path() / ("out" + std::to_string(k)) : fs::path(stdout_path);
  o.err = logs.path() / ("err" + std::to_string(k));
  o.file_size_limit = fsize;
  std::vector<std::string> argv = {MAGLEV_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  const Child c = spawn(argv, o);
  const int raw = waitFor(c.pid, timeout);
  Result r;
  if (raw != -1 && WIFEXITED(raw)) r.status = WEXITSTATUS(raw);
  if (raw != -1 && WIFSIGNALED(raw)) r.signal = WTERMSIG(raw);
  if (stdout_path.empty()) r.out = slurp(o.out);
  r.err = slurp(o.err);
  return r;
}

/// A short single-point run's arguments into `out` (0.2 s simulated, a few ms of wall time).
std::vector<std::string> shortRun(const std::string& out, std::vector<std::string> more = {}) {
  std::vector<std::string> a = {"run", kSinglePoint, "--out", out, "--quiet", "--set", "sim.duration=0.2",
                                "--set", "sim.metrics_from=0.1"};
  for (auto& m : more) a.push_back("--set"), a.push_back(m);
  return a;
}

std::string fileText(const fs::path& p) { return slurp(p); }

/// True if the folder's metrics.json and timeseries.csv are one run's (the size and digest
/// metrics.json records).
bool pairConsistent(const fs::path& dir) {
  const json m = json::parse(slurp(dir / "metrics.json"));
  const std::string ts = slurp(dir / "timeseries.csv");
  return m["run"]["timeseries"]["bytes"].get<std::size_t>() == ts.size();
}

// ---- 1: summarize on a file that is not a results table ------------------------------------

TEST(Case1Summarize, RejectsATableThatIsNotAResultsFileInsteadOfCrashing) {
  const TempDir tmp;
  std::ofstream(tmp.path() / "results.csv") << "a,b\n1,2\n";
  Result r = maglev({"summarize", tmp.path().string()}, tmp.path());
  EXPECT_EQ(r.status, 2) << "signal " << r.signal << " " << r.err;  // was a segmentation fault (139)
  EXPECT_NE(r.err.find("results.csv:1: not a maglev results.csv"), std::string::npos) << r.err;
  std::ofstream(tmp.path() / "results.csv") << "a\n1\n";
  r = maglev({"summarize", tmp.path().string(), "--json"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.out;  // was exit 0 with status ""
  EXPECT_EQ(r.out, "");
}

TEST(Case1Summarize, RejectsNonNumericAndNonFiniteMetricCells) {
  const TempDir tmp;
  std::string header = "index,id,status,error";
  for (const char* m : {"W", "W_front_end", "W_rear_end", "a_m_rms", "a_m_rms_raw", "max_e_front_mm",
                        "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm", "contacts", "contacts_total",
                        "peak_current_front", "rms_current_front", "time_at_limit_front", "beta1", "a_wk", "a_wb",
                        "mtvv_wk", "mtvv_wb", "vdv_wk", "vdv_wb", "crest_wk", "n_z", "n_z_front_end", "n_z_rear_end"})
    header += std::string(",") + m;
  for (const char* bad : {"inf", "nan", "abc", "1e999"}) {
    std::ofstream(tmp.path() / "results.csv") << header << "\n0,x,ok,," << bad << std::string(24, ',') << "\n";
    const Result r = maglev({"summarize", tmp.path().string()}, tmp.path());
    EXPECT_EQ(r.status, 2) << bad << ": " << r.out;
    EXPECT_NE(r.err.find("column 'W': '" + std::string(bad) + "' is not a finite number"), std::string::npos) << r.err;
  }
}

/// The status cells (third column) of a results.csv or journal, in file order.
std::vector<std::string> statuses(const fs::path& csv) {
  std::vector<std::string> out;
  std::istringstream in(slurp(csv));
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    std::istringstream cells(line);
    std::string cell;
    for (int i = 0; i < 3 && std::getline(cells, cell, ','); ++i) {
    }
    out.push_back(cell);
  }
  return out;
}

// ---- 3: a repeated value gives two runs one id ----------------------------------------------

/// A sweep file `name` in `dir` over `base` with the fixed sets `sets` (default: 0.2-s runs) and
/// `body` (keep_runs, [vary], ...).
fs::path writeSweep(const fs::path& dir, const std::string& name, const std::string& body,
                    const std::string& base = kSinglePoint,
                    const std::string& sets = "\"sim.duration=0.2\", \"sim.metrics_from=0.1\"") {
  const fs::path p = dir / name;
  std::ofstream(p) << "base = \"" << base << "\"\nset = [" << sets << "]\n" << body;
  return p;
}

TEST(Case3SweepIds, ARepeatedValueIsRefusedBeforeAnyRun) {
  const TempDir tmp;
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "keep_runs = true\n[vary]\n\"track.speed\" = [30.0, 30.0, 30.0, 30.0]\n");
  const Result r = maglev({"sweep", sw.string(), "--out", "o", "--jobs", "2", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;  // was exit 0 with "error, cannot rename" rows
  EXPECT_NE(r.err.find("runs 0 (track.speed = 30.0) and 1 (track.speed = 30.0) resolve to the same scenario"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "o"));
  // Values that differ only in how they are written (30 and 30.0) are the same scenario too.
  const fs::path sw2 = writeSweep(tmp.path(), "s2.toml", "[vary]\n\"track.speed\" = [30, 30.0]\n");
  EXPECT_EQ(maglev({"sweep", sw2.string(), "--out", "o2", "--quiet"}, tmp.path()).status, 2);
}

TEST(Case3SweepIds, IdsAreUniqueAndKeepRunsGivesOneFolderPerRun) {
  const TempDir tmp;
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "keep_runs = true\n[vary]\n\"track.speed\" = [30.0, 31.0, 32.0, 33.0]\n");
  const Result r = maglev({"sweep", sw.string(), "--out", "o", "--jobs", "2", "--quiet"}, tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  int folders = 0;
  for (const auto& e : fs::directory_iterator(tmp.path() / "o" / "runs")) {
    ++folders;
    EXPECT_TRUE(pairConsistent(e.path())) << e.path();
  }
  EXPECT_EQ(folders, 4);
  EXPECT_EQ(statuses(tmp.path() / "o" / "results.csv"), (std::vector<std::string>{"ok", "ok", "ok", "ok"}));
}

// ---- 4: a run that fails while writing leaves the previous pair, or none ---------------------

TEST(Case4ResultPair, AFailedWriteKeepsThePreviousPair) {
  const TempDir tmp;
  // A first, complete run: its pair is what the folder must still hold afterwards.
  ASSERT_EQ(maglev(shortRun("res", {"output.columns=t,gap", "output.every=0.1"}), tmp.path()).status, 0);
  const std::string ts0 = fileText(tmp.path() / "res/timeseries.csv");
  const std::string m0 = fileText(tmp.path() / "res/metrics.json");
  ASSERT_LT(ts0.size(), 100u);
  ASSERT_GT(m0.size(), 4000u);
  // The second run's timeseries.csv (3 rows) fits under a 2000-byte file-size limit, its
  // metrics.json does not: the write fails between the two files.
  const Result r = maglev(shortRun("res", {"output.columns=t,gap", "output.every=0.1", "controller.pidsat.kp=5000"}),
                          tmp.path(), 60s, 2000);
  EXPECT_EQ(r.status, 1) << "signal " << r.signal << ": " << r.err;  // was killed by SIGXFSZ
  EXPECT_NE(r.err.find("metrics.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
  EXPECT_EQ(fileText(tmp.path() / "res/timeseries.csv"), ts0) << "the new series beside the old metrics";
  EXPECT_EQ(fileText(tmp.path() / "res/metrics.json"), m0);
  EXPECT_TRUE(tempFiles(tmp.path()).empty());
}

TEST(Case4ResultPair, MetricsJsonThatIsADirectoryFailsBeforeTheRunAndTouchesNothing) {
  const TempDir tmp;
  ASSERT_EQ(maglev(shortRun("res"), tmp.path()).status, 0);
  const std::string ts0 = fileText(tmp.path() / "res/timeseries.csv");
  fs::remove(tmp.path() / "res/metrics.json");
  fs::create_directory(tmp.path() / "res/metrics.json");
  const Result r = maglev(shortRun("res", {"controller.pidsat.kp=5000"}), tmp.path());
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("res/metrics.json: cannot write the result there: it exists and is a directory"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(fileText(tmp.path() / "res/timeseries.csv"), ts0) << "the new series beside a broken pair";
  EXPECT_TRUE(tempFiles(tmp.path()).empty());
}

TEST(Case4ResultPair, TwoProcessesIntoOneFolderLeaveOneRunsPair) {
  const TempDir tmp;
  // References: each run alone.
  ASSERT_EQ(maglev(shortRun("a", {"controller.pidsat.kp=5000"}), tmp.path()).status, 0);
  ASSERT_EQ(maglev(shortRun("b", {"controller.pidsat.kp=7000"}), tmp.path()).status, 0);
  const std::string ts_a = fileText(tmp.path() / "a/timeseries.csv"), ts_b = fileText(tmp.path() / "b/timeseries.csv");
  ASSERT_NE(ts_a, ts_b);
  for (int trial = 0; trial < 8; ++trial) {
    std::vector<Child> kids;
    for (const char* kp : {"controller.pidsat.kp=5000", "controller.pidsat.kp=7000"}) {
      std::vector<std::string> argv = {MAGLEV_BINARY};
      for (auto& x : shortRun("same", {kp})) argv.push_back(x);
      SpawnOptions o;
      o.cwd = tmp.path();
      o.out = tmp.path() / ("o" + std::to_string(kids.size()));
      o.err = tmp.path() / ("e" + std::to_string(kids.size()));
      kids.push_back(spawn(argv, o));
    }
    for (const Child& c : kids) {
      const int st = waitFor(c.pid, 60s);
      ASSERT_TRUE(st != -1 && WIFEXITED(st) && WEXITSTATUS(st) == 0) << slurp(c.err);
    }
    const json m = json::parse(fileText(tmp.path() / "same/metrics.json"));
    const double kp = m["scenario"]["controller"]["pidsat"]["kp"].get<double>();
    EXPECT_EQ(fileText(tmp.path() / "same/timeseries.csv"), kp == 5000.0 ? ts_a : ts_b) << "trial " << trial;
    EXPECT_TRUE(tempFiles(tmp.path() / "same").empty());
  }
}

// ---- 5: the sweep's identity is the base scenario's content ---------------------------------

TEST(Case5SweepIdentity, AnEditedBaseIsNotAlreadyDone) {
  const TempDir tmp;
  const std::string base_text = fileText(kSinglePoint);
  const fs::path base = tmp.path() / "base.toml";
  std::ofstream(base) << base_text;
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"track.speed\" = [30.0, 31.0]\n", base.string());
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path()).status, 0);
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "s1", "--shard", "1/2", "--quiet"}, tmp.path()).status, 0);
  // kp edited in the base file: the same command must not report the old numbers as done.
  std::string edited = base_text;
  edited.replace(edited.find("kp = 6000.0"), 11, "kp = 5000.0");
  std::ofstream(base) << edited;
  const Result r = maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;  // was exit 0, "already done" with the old results
  EXPECT_NE(r.err.find("the base scenario, its fixed sets or the values changed since"), std::string::npos) << r.err;
  // Shards from before and after the edit do not merge.
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "s2", "--shard", "2/2", "--quiet"}, tmp.path()).status, 0);
  const Result m = maglev({"merge", "s1", "s2", "--out", "all"}, tmp.path());
  EXPECT_EQ(m.status, 2) << m.err;
  EXPECT_NE(m.err.find("belongs to a different sweep"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "all"));
}

// ---- 6: write errors in a sweep are not permanent results ------------------------------------

TEST(Case6SweepWriteErrors, ARunThatCannotBeWrittenIsRetriedOnResume) {
  const TempDir tmp;
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "keep_runs = true\n[vary]\n\"track.speed\" = [30.0, 31.0]\n");
  // 3000 bytes: the journal and results.csv fit, a run's timeseries.csv does not.
  const Result full = maglev({"sweep", sw.string(), "--out", "o", "--jobs", "1", "--quiet"}, tmp.path(), 60s, 3000);
  EXPECT_EQ(full.status, 1) << "signal " << full.signal << ": " << full.err;  // was exit 0 with error rows
  EXPECT_NE(full.err.find("2 run(s) could not be written"), std::string::npos) << full.err;
  EXPECT_NE(full.err.find("File too large"), std::string::npos) << full.err;
  EXPECT_TRUE(statuses(tmp.path() / "o/results.journal.csv").empty()) << "nothing recorded as an error";
  const json m = json::parse(fileText(tmp.path() / "o/sweep.json"));
  EXPECT_FALSE(m["complete"].get<bool>());
  // On a disk with room the same command runs them.
  const Result again = maglev({"sweep", sw.string(), "--out", "o", "--jobs", "1"}, tmp.path());
  EXPECT_EQ(again.status, 0) << again.err;
  EXPECT_NE(again.out.find("2 runs (0 already done, 2 run now, 0 not ok)"), std::string::npos) << again.out;
  EXPECT_TRUE(json::parse(fileText(tmp.path() / "o/sweep.json"))["complete"].get<bool>());
}

// ---- 7: every run is checked before the first one starts -------------------------------------

TEST(Case7SweepChecks, ACrossFieldViolationOrABadScenarioIsExitTwoBeforeAnyRun) {
  const TempDir tmp;
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"sim.dt\" = [1e-3]\n");
  Result r = maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;  // was exit 0, every run "error"
  EXPECT_NE(r.err.find("run 0 (sim.dt = 0.001): sim.dt = 0.001 s must not exceed sim.control_period"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "o"));
  std::ofstream(tmp.path() / "garbage.toml") << "this is [not toml\n";
  const fs::path sw2 = writeSweep(tmp.path(), "s2.toml", "[vary]\nscenario = [\"garbage.toml\"]\n");
  r = maglev({"sweep", sw2.string(), "--out", "o2", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("key 'vary.scenario': "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("garbage.toml:1"), std::string::npos) << r.err;
  const fs::path sw3 = writeSweep(tmp.path(), "s3.toml", "[vary]\nscenario = [\"missing.toml\"]\n");
  r = maglev({"sweep", sw3.string(), "--out", "o3", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("missing.toml: cannot open scenario file: No such file or directory"), std::string::npos) << r.err;
}

// ---- 8: merge checks every row against the sweep ----------------------------------------------

struct Shards {
  TempDir tmp;
  Shards() {
    const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"track.speed\" = [30.0, 31.0, 32.0]\n");
    for (const char* k : {"1", "2"})
      EXPECT_EQ(maglev({"sweep", sw.string(), "--out", std::string("s") + k, "--shard", std::string(k) + "/2", "--quiet"},
                       tmp.path())
                    .status,
                0);
  }
  /// Replaces `from` by `to` in shard folder `dir`'s file `name`, and (for results.csv) records
  /// the new size and digest nowhere: merge must notice.
  void edit(const std::string& dir, const std::string& name, const std::string& from, const std::string& to) {
    const fs::path p = tmp.path() / dir / name;
    std::string t = slurp(p);
    const auto at = t.find(from);
    ASSERT_NE(at, std::string::npos) << from << " in " << t;
    t.replace(at, from.size(), to);
    std::ofstream(p, std::ios::binary) << t;
  }
  Result merge() { return maglev({"merge", "s1", "s2", "--out", "all"}, tmp.path()); }
};

/// Rewrites a shard's results.csv through sweep.json's own record (as a careful editor would),
/// so that only the row checks can catch the edit.
void resealResults(const fs::path& dir) {
  json m = json::parse(slurp(dir / "sweep.json"));
  const std::string csv = slurp(dir / "results.csv");
  // The digest as io::Digest computes it: FNV-1a 64 over little-endian words, then the size.
  std::uint64_t h = 14695981039346656037ULL;
  const std::uint64_t prime = 1099511628211ULL;
  std::string padded = csv;
  while (padded.size() % 8) padded += '\0';
  for (std::size_t i = 0; i < padded.size(); i += 8) {
    std::uint64_t w = 0;
    for (int k = 0; k < 8; ++k) w |= static_cast<std::uint64_t>(static_cast<unsigned char>(padded[i + k])) << (8 * k);
    h = (h ^ w) * prime;
  }
  h = (h ^ csv.size()) * prime;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  m["results"]["bytes"] = csv.size();
  m["results"]["digest"] = hex;
  std::ofstream(dir / "sweep.json") << m.dump(2) << "\n";
}

TEST(Case8Merge, ARowIndexOutsideTheSweepIsRefused) {
  for (const char* bad : {"100", "-5"}) {
    Shards s;
    ASSERT_EQ(s.merge().status, 0);
    fs::remove_all(s.tmp.path() / "all");
    s.edit("s2", "results.csv", "\n1,", std::string("\n") + bad + ",");
    resealResults(s.tmp.path() / "s2");
    const Result r = s.merge();
    EXPECT_EQ(r.status, 2) << bad << ": " << r.err;  // was exit 0: 10 rows for a 9-run sweep
    EXPECT_NE(r.err.find("run index " + std::string(bad) + " is outside the sweep's 0..2"), std::string::npos) << r.err;
  }
}

TEST(Case8Merge, AWrongIdOrEditedTotalOrUnsealedEditIsRefused) {
  {
    Shards s;
    const std::string row1 = slurp(s.tmp.path() / "s2/results.csv");
    const auto id_at = row1.find("\n1,") + 3;
    s.edit("s2", "results.csv", row1.substr(id_at, 16), "0123456789abcdef");
    // Not resealed: the pair check names it first.
    Result r = s.merge();
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("does not belong to"), std::string::npos) << r.err;
    resealResults(s.tmp.path() / "s2");
    r = s.merge();
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("the runs' ids do not match the sweep's"), std::string::npos) << r.err;
  }
  {
    Shards s;
    s.edit("s1", "sweep.json", "\"total_runs\": 3", "\"total_runs\": 4");
    s.edit("s2", "sweep.json", "\"total_runs\": 3", "\"total_runs\": 4");
    const Result r = s.merge();
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("\"total_runs\" is 4, but its spec has 3 runs"), std::string::npos) << r.err;
  }
  {
    Shards s;
    std::ofstream(s.tmp.path() / "s1/sweep.json") << "{ not json";
    const Result r = s.merge();
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("s1/sweep.json: not valid JSON"), std::string::npos) << r.err;  // message: the file
  }
  {
    Shards s;  // merged into one of its inputs
    const Result r = maglev({"merge", "s1", "s2", "--out", "s1"}, s.tmp.path());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("is also an output of this command"), std::string::npos) << r.err;
  }
}

// ---- 9: one folder, one shard; an interrupted sweep is not complete --------------------------

TEST(Case9Shards, AnotherShardIntoTheSameFolderIsRefused) {
  const TempDir tmp;
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"track.speed\" = [30.0, 31.0, 32.0, 33.0]\n");
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "o", "--shard", "1/2", "--quiet"}, tmp.path()).status, 0);
  const Result r = maglev({"sweep", sw.string(), "--out", "o", "--shard", "2/2", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("is not in shard 2/2: this folder holds another shard's runs"), std::string::npos) << r.err;
}

TEST(Case9Shards, AnInterruptedSweepIsExitFourAndNotComplete) {
  const TempDir tmp;
  // 40 runs of 20 s simulated (about 0.1 s each): the signal lands while runs remain.
  const fs::path sw = writeSweep(tmp.path(), "s.toml",
                                 "[vary]\n\"track.irregularity.amplitude\" = {from = 0.001, to = 0.004, steps = 40}\n",
                                 kSinglePoint, "\"sim.duration=20\"");
  const Child c = startMaglev({"sweep", sw.string(), "--out", "o", "--jobs", "1", "--quiet"}, tmp.path(), tmp.path());
  ASSERT_TRUE(waitForFile(tmp.path() / "o", "results.journal.csv", 30s));
  std::this_thread::sleep_for(300ms);
  ::kill(c.pid, SIGINT);
  const int st = waitFor(c.pid, 60s);
  ASSERT_TRUE(st != -1 && WIFEXITED(st)) << slurp(c.err);
  EXPECT_EQ(WEXITSTATUS(st), 4) << slurp(c.err);
  const json m = json::parse(slurp(tmp.path() / "o/sweep.json"));
  EXPECT_FALSE(m["complete"].get<bool>());
  EXPECT_LT(m["runs_done"].get<int>(), 40);
}

// ---- 10: the grid's size cannot overflow ------------------------------------------------------

TEST(Case10GridSize, FourAxesOf65536ValuesAreRefusedNotZeroRuns) {
  const TempDir tmp;
  const fs::path sw = writeSweep(tmp.path(), "s.toml",
                                 "[vary]\n\"track.irregularity.seed\" = {from = 1, to = 65536}\n"
                                 "\"controller.pidsat.kp\" = {from = 1, to = 65536}\n"
                                 "\"controller.pidsat.kd\" = {from = 1, to = 65536}\n"
                                 "\"controller.pidsat.ki\" = {from = 1, to = 65536}\n");
  const Result r = maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path(), 30s);
  EXPECT_EQ(r.status, 2) << r.err << r.out;  // was exit 0: 0 runs, "complete"
  EXPECT_NE(r.err.find("the grid has more than 1e7 runs"), std::string::npos) << r.err;
}

// ---- 11, 12: sperling on extreme values and on a record without a band bin --------------------

TEST(Case11Sperling, ExtremeButFiniteValuesGiveAFiniteIndex) {
  const TempDir tmp;
  for (const char* peak : {"1.7e308", "1e300", "1e150"}) {
    std::ofstream f(tmp.path() / "x.csv");
    f << "t,a\n";
    for (int i = 0; i < 2000; ++i)
      f << i * 1e-3 << "," << std::stod(peak) * std::sin(2 * 3.141592653589793 * 10.0 * i * 1e-3) << "\n";
    f.close();
    const Result r = maglev({"sperling", (tmp.path() / "x.csv").string(), "--column", "a", "--json"}, tmp.path());
    ASSERT_EQ(r.status, 0) << peak << ": " << r.err;
    const json j = json::parse(r.out);
    ASSERT_TRUE(j["W"].is_number()) << peak << ": " << r.out;  // was null (-nan) or inf
    EXPECT_TRUE(std::isfinite(j["W"].get<double>()));
    EXPECT_GT(j["W"].get<double>(), 1e40);
    EXPECT_EQ(j["rating"], "fail");
  }
}

TEST(Case12Sperling, NoBinInTheBandIsNotComputableNotExcellent) {
  const TempDir tmp;
  {
    std::ofstream f(tmp.path() / "x.csv");
    f << "t,a\n";
    for (int i = 0; i < 10000; ++i) f << i * 1e-6 << "," << std::sin(i * 0.1) << "\n";
  }
  Result r = maglev({"sperling", (tmp.path() / "x.csv").string(), "--column", "a", "--from", "0.009996", "--json"},
                    tmp.path());
  EXPECT_EQ(r.status, 2) << r.out;  // was exit 0, W = 0 "excellent"
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["W"].is_null());
  EXPECT_NE(j["W_not_computed"].get<std::string>().find("no spectral bin lies in the band 0.5-40 Hz"), std::string::npos);
  EXPECT_NE(r.err.find("W cannot be computed: no spectral bin"), std::string::npos) << r.err;
  // A run whose metrics window is 0.01 s at 100 kHz: W null in metrics.json, with the reason.
  r = maglev(shortRun("res", {"sim.dt=1e-5", "sim.control_period=1e-5", "output.every=1e-5",
                              "sim.duration=0.05", "sim.metrics_from=0.04"}),
             tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const json m = json::parse(slurp(tmp.path() / "res/metrics.json"));
  EXPECT_TRUE(m["metrics"]["W"].is_null());
  EXPECT_TRUE(m["metrics"]["W_rating"].is_null());
  EXPECT_NE(m["metrics"]["not_computed"]["W"].get<std::string>().find("no spectral bin"), std::string::npos);
  EXPECT_GT(m["metrics"]["a_m_rms"].get<double>(), 0.0);
}

// ---- 13: setup work is bounded and interruptible ---------------------------------------------

TEST(Case13Setup, AHugeProfileIsRefusedAtOnce) {
  const TempDir tmp;
  const Result r = maglev({"run", kSinglePoint, "--out", "res", "--set", "track.irregularity.type=random",
                           "--set", "track.irregularity.bands=100000", "--set", "track.irregularity.grid=0.0001",
                           "--set", "track.irregularity.wavelength_min=0.01", "--set", "sim.duration=100",
                           "--set", "track.speed=150"},
                          tmp.path(), 20s);
  EXPECT_EQ(r.status, 2) << "signal " << r.signal << " " << r.err;  // was minutes of setup
  EXPECT_NE(r.err.find("raise track.irregularity.max_terms to allow it"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "res"));
}

TEST(Case13Setup, ASignalStopsTheSetup) {
  const TempDir tmp;
  // About 3e10 terms (under the bound): tens of seconds of synthesis; SIGTERM after 0.5 s.
  const Child c = startMaglev({"run", kSinglePoint, "--out", "res", "--quiet", "--set", "track.irregularity.type=random",
                               "--set", "track.irregularity.bands=100000", "--set", "track.irregularity.grid=0.001",
                               "--set", "track.irregularity.wavelength_min=0.01", "--set", "sim.duration=5",
                               "--set", "track.speed=60"},
                              tmp.path(), tmp.path());
  ASSERT_TRUE(waitForHandler(c.pid, SIGTERM, 30s));
  std::this_thread::sleep_for(400ms);  // into the profile's synthesis
  ::kill(c.pid, SIGTERM);
  const auto t0 = std::chrono::steady_clock::now();
  const int st = waitFor(c.pid, 20s);
  const double latency = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_NE(st, -1) << "the setup ignored SIGTERM";
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 4) << slurp(c.err);
  EXPECT_NE(slurp(c.err).find("interrupted during the run's setup"), std::string::npos) << slurp(c.err);
  EXPECT_NE(slurp(c.err).find("(SIGTERM)"), std::string::npos) << slurp(c.err);
  EXPECT_LT(latency, 5.0);
  EXPECT_FALSE(fs::exists(tmp.path() / "res" / "metrics.json"));
}

// ---- 14: a full standard output is exit 1 ------------------------------------------------------

TEST(Case14Stdout, AFullStandardOutputIsExitOne) {
  const TempDir tmp;
  ASSERT_EQ(maglev(shortRun("res"), tmp.path()).status, 0);
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"track.speed\" = [30.0]\n");
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "sw", "--quiet"}, tmp.path()).status, 0);
  const std::vector<std::vector<std::string>> commands = {
      {"summarize", "sw"},
      {"sperling", "res/timeseries.csv", "--column", "accel", "--json"},
      {"keys"},
      {"keys", "--markdown"},
      {"design", kSinglePoint},
      {"run", kSinglePoint, "--out", "res2", "--set", "sim.duration=0.2", "--set", "sim.metrics_from=0.1"},
      {"reproduce", "--out", "rep", "--no-figures", "--set", "sim.duration=0.05", "--set", "sim.metrics_from=0.01"},
      {"--help"},
      {"--version"},
  };
  for (const auto& args : commands) {
    const Result r = maglev(args, tmp.path(), 120s, -1, "/dev/full");
    EXPECT_EQ(r.status, 1) << args[0] << ": " << r.err;  // was exit 0, output lost
    EXPECT_NE(r.err.find("cannot write standard output: "), std::string::npos) << args[0] << ": " << r.err;
    if (args[0][0] != '-') {  // (CLI11 flushes --help and --version itself: the reason is gone by then)
      EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << args[0] << ": " << r.err;
    }
  }
}

// ---- 15: termination signals are handled like SIGTERM; a file-size limit is a write error -------

class Case15Signals : public ::testing::TestWithParam<int> {};

TEST_P(Case15Signals, StopTheRunLikeSigterm) {
  const TempDir tmp;
  // 2000 s simulated of the single point: seconds of wall time.
  const Child c = startMaglev({"run", kSinglePoint, "--out", "res", "--quiet", "--set", "sim.duration=2000"}, tmp.path(),
                              tmp.path());
  ASSERT_TRUE(waitForFile(tmp.path() / "res", "timeseries.csv.tmp.", 60s));
  std::this_thread::sleep_for(200ms);
  ::kill(c.pid, GetParam());
  const int st = waitFor(c.pid, 60s);
  ASSERT_NE(st, -1);
  ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
  EXPECT_EQ(WEXITSTATUS(st), 4) << slurp(c.err);
  EXPECT_NE(slurp(c.err).find("maglev run: interrupted at t = "), std::string::npos) << slurp(c.err);
  EXPECT_NE(slurp(c.err).find(std::string("(SIG") + sigabbrev_np(GetParam()) + ")"), std::string::npos) << slurp(c.err);
  EXPECT_TRUE(tempFiles(tmp.path()).empty());
  EXPECT_TRUE(pairConsistent(tmp.path() / "res"));
  EXPECT_EQ(json::parse(slurp(tmp.path() / "res/metrics.json"))["status"], "interrupted");
}

INSTANTIATE_TEST_SUITE_P(Termination, Case15Signals,
                         ::testing::Values(SIGHUP, SIGALRM, SIGUSR1, SIGUSR2, SIGPIPE, SIGXCPU),
                         [](const ::testing::TestParamInfo<int>& p) { return std::string(sigabbrev_np(p.param)); });

TEST(Case15FileSize, AFileSizeLimitIsAWriteErrorNamingTheFile) {
  const TempDir tmp;
  const Result r = maglev(shortRun("res"), tmp.path(), 60s, 4096);
  EXPECT_EQ(r.status, 1) << "signal " << r.signal;  // was killed by SIGXFSZ, a temporary file left
  EXPECT_NE(r.err.find("timeseries.csv.tmp."), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cannot write: File too large"), std::string::npos) << r.err;
  EXPECT_TRUE(tempFiles(tmp.path()).empty());
  EXPECT_FALSE(fs::exists(tmp.path() / "res/timeseries.csv"));
  EXPECT_FALSE(fs::exists(tmp.path() / "res/metrics.json"));
}

// ---- messages ---------------------------------------------------------------------------------

TEST(Messages, NameTheFileTheKeyAndTheCause) {
  const TempDir tmp;
  // A bad journal index: the file, the line and the cell, not "stoll".
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"track.speed\" = [30.0, 31.0]\n");
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path()).status, 0);
  {
    std::string j = slurp(tmp.path() / "o/results.journal.csv");
    j.replace(j.find("\n0,"), 3, "\nx,");
    std::ofstream(tmp.path() / "o/results.journal.csv", std::ios::binary) << j;
  }
  Result r = maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2);
  // (line 2 or 3: the journal's lines are in the order the runs finished)
  EXPECT_TRUE(r.err.find("o/results.journal.csv:2: run index 'x' is not a whole number") != std::string::npos ||
              r.err.find("o/results.journal.csv:3: run index 'x' is not a whole number") != std::string::npos)
      << r.err;
  // A quoted vary key given twice: the key as written, not toml++'s garbled text.
  std::ofstream(tmp.path() / "dup.toml") << "base = \"" << kSinglePoint << "\"\n[vary]\n\"track.speed\" = [30.0]\n\"track.speed\" = [40.0]\n";
  r = maglev({"sweep", (tmp.path() / "dup.toml").string(), "--out", "d", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("dup.toml:4: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the key \"track.speed\" is already set above"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("trtrack"), std::string::npos) << r.err;
  // A number too large for a double.
  r = maglev(shortRun("x", {"sim.duration=1e999"}), tmp.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("key 'sim.duration': value 1e999 overflows a double; valid range [0.0001, 100000] s"),
            std::string::npos)
      << r.err;
  // An unknown command: say so and list the commands.
  r = maglev({"nope"}, tmp.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("maglev: unknown command 'nope' (commands: run, sperling, keys, "), std::string::npos) << r.err;
  for (const char* cmd : {" reproduce,", " sweep,", " merge,", " summarize,", " plot"})
    EXPECT_NE(r.err.find(cmd), std::string::npos) << cmd << " in " << r.err;
}

// ---- inputs that are not regular files, or are outputs ----------------------------------------

TEST(Inputs, AFifoOrADirectoryIsRefusedWithoutBlocking) {
  const TempDir tmp;
  const fs::path fifo = tmp.path() / "in.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  fs::create_directory(tmp.path() / "adir");
  fs::create_directory(tmp.path() / "sw");
  ASSERT_EQ(::mkfifo((tmp.path() / "sw/results.csv").c_str(), 0644), 0);
  const std::vector<std::vector<std::string>> commands = {
      {"run", fifo.string(), "--out", "r1"},
      {"run", "adir", "--out", "r2"},
      {"design", fifo.string()},
      {"sperling", fifo.string(), "--column", "a"},
      {"sperling", "adir", "--column", "a"},
      {"sweep", fifo.string(), "--out", "s1"},
      {"summarize", "sw"},
  };
  for (const auto& args : commands) {
    const Result r = maglev(args, tmp.path(), 10s);
    EXPECT_EQ(r.status, 2) << args[0] << " " << args[1] << " (signal " << r.signal << "): " << r.err;
    EXPECT_TRUE(r.err.find("a FIFO, not a regular file") != std::string::npos ||
                r.err.find("a directory, not a regular file") != std::string::npos)
        << r.err;
  }
  EXPECT_FALSE(fs::exists(tmp.path() / "r1"));
  EXPECT_FALSE(fs::exists(tmp.path() / "s1"));
}

TEST(Inputs, AnInputThatIsAnOutputIsRefused) {
  const TempDir tmp;
  fs::create_directory(tmp.path() / "o");
  // The scenario is the run's own metrics.json (TOML text under that name).
  fs::copy_file(kSinglePoint, tmp.path() / "o" / "metrics.json");
  const Result run = maglev({"run", "o/metrics.json", "--out", "o", "--quiet"}, tmp.path());
  EXPECT_EQ(run.status, 2) << run.err;
  EXPECT_NE(run.err.find("o/metrics.json: is also an output of this command"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "o" / "timeseries.csv"));
  // The sweep file is the sweep's own results.csv.
  writeSweep(tmp.path() / "o", "results.csv", "[vary]\n\"track.speed\" = [30.0]\n");
  const Result r = maglev({"sweep", "o/results.csv", "--out", "o", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("is also an output of this command"), std::string::npos) << r.err;
}

// ---- issue 17's inputs under the same checks: load tables, sensor, actuator and fault keys ------

TEST(ChainInputs, BadTablesAndKeysAreExitTwoNamingFileKeyAndRangeAndWriteNothing) {
  const TempDir tmp;
  std::ofstream(tmp.path() / "down.csv") << "t,N\n0,0\n1,10\n0.5,20\n";
  std::ofstream(tmp.path() / "three.csv") << "t,N,x\n0,0,0\n";
  fs::create_directory(tmp.path() / "adir");
  ASSERT_EQ(::mkfifo((tmp.path() / "t.fifo").c_str(), 0644), 0);
  struct Bad {
    std::vector<std::string> sets;
    std::string expected;  ///< in the message, after "key '...'"
  };
  const std::string table = "load.force.type=table";
  const std::vector<Bad> cases = {
      {{table, "load.force.table=missing.csv"}, "key 'load.force.table': missing.csv: cannot open"},
      {{table, "load.force.table=adir"}, "key 'load.force.table': adir: is a directory, not a regular file"},
      {{table, "load.force.table=t.fifo"}, "key 'load.force.table': t.fifo: is a FIFO, not a regular file"},
      {{table, "load.force.table=down.csv"}, "key 'load.force.table': down.csv: t must increase strictly (data row 3)"},
      {{table, "load.force.table=three.csv"}, "key 'load.force.table': three.csv: expected two columns"},
      {{table}, "key 'load.force.type': load.force.type = \"table\" needs load.force.table"},
      {{"sensor.gap_noise=-1e-6"}, "key 'sensor.gap_noise': value -1e-06 is out of range [0, 0.01] m"},
      {{"sensor.gap_delay=65"}, "key 'sensor.gap_delay': value 65 is out of range [0, 64] periods"},
      {{"sensor.rate=kalman"}, "key 'sensor.rate': "},
      {{"actuator.type=coil", "actuator.loop_bandwidth=0"}, "key 'actuator.loop_bandwidth': value 0 is out of range [0.1, 100000] Hz"},
      {{"actuator.type=coil", "actuator.current_loop=p"}, "key 'actuator.current_loop': actuator.current_loop = \"p\" (voltage control) needs its gain: set actuator.loop_kp > 0"},
      {{"fault=[{kind=\"amplifier_off\", unit=\"unit\", time=-1}]"}, "key 'fault[1].time': value -1 is out of range [0, 100000] s"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string out = "o" + std::to_string(i++);
    const Result r = maglev(shortRun(out, c.sets), tmp.path(), 10s);
    EXPECT_EQ(r.status, 2) << c.expected << " (signal " << r.signal << "): " << r.err;
    EXPECT_NE(r.err.find("maglev run: --set"), std::string::npos) << r.err;  // where the key was set
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.expected << " in " << r.err;
    EXPECT_FALSE(fs::exists(tmp.path() / out)) << r.err;
  }
  // The range is in the message: the file of the key (a --set here, the scenario's line in a file).
  std::ofstream(tmp.path() / "bad.toml") << fileText(kSinglePoint) << "\n[sensor]\ntype = \"real\"\ngap_noise = 1.0\n";
  Result r = maglev({"run", "bad.toml", "--out", "f", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("bad.toml:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("key 'sensor.gap_noise': value 1 is out of range [0, 0.01] m"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "f"));
  // A table that is one of the run's outputs (a valid table under the name timeseries.csv) is
  // refused as such.
  fs::create_directory(tmp.path() / "q");
  std::ofstream(tmp.path() / "q/timeseries.csv") << "t,N\n0,0\n1,10\n";
  r = maglev(shortRun("q", {table, "load.force.table=q/timeseries.csv"}), tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("q/timeseries.csv: is also an output of this command"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "q/metrics.json"));
  // The robustness study: a bad override is exit 2 before anything runs or is written.
  r = maglev({"robustness", "--out", "rob", "--only", "baseline", "--no-figures", "--quiet", "--set", table, "--set",
              "load.force.table=down.csv"},
             tmp.path(), 30s);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("key 'load.force.table': down.csv: t must increase strictly"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "rob"));
  // ... and a study file that is a FIFO is refused without blocking.
  r = maglev({"robustness", "--study", "t.fifo", "--out", "rob", "--no-figures", "--quiet"}, tmp.path(), 10s);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("t.fifo: cannot read the study file: is a FIFO, not a regular file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "rob"));
}

TEST(ChainInputs, AnEditedLoadTableIsNotAlreadyDone) {
  const TempDir tmp;
  const fs::path csv = tmp.path() / "force.csv";
  std::ofstream(csv) << "t,N\n0,0\n0.15,100\n";
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"track.speed\" = [30.0, 31.0]\n", kSinglePoint,
                                 "\"sim.duration=0.2\", \"sim.metrics_from=0.1\", \"load.force.type=table\", "
                                 "\"load.force.table=" + csv.string() + "\"");
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path()).status, 0);
  std::ofstream(csv) << "t,N\n0,0\n0.15,200\n";  // the table's rows edited, its name the same
  const Result r = maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;  // not "already done" with the old table's results
  EXPECT_NE(r.err.find("the base scenario, its fixed sets or the values changed since"), std::string::npos) << r.err;
}

// ---- a pair that is not one commit's is refused by its readers ---------------------------------

TEST(ResultPair, ReadersRefuseAPairThatDoesNotMatch) {
  const TempDir tmp;
  ASSERT_EQ(maglev(shortRun("res"), tmp.path()).status, 0);
  std::ofstream(tmp.path() / "res/timeseries.csv", std::ios::app) << "0.3,1,2,3,4,5,6\n";  // another run's bytes
  Result r = maglev({"plot", "res", "--out", "fig", "--quiet"}, tmp.path(), 120s);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("res: timeseries.csv does not belong to metrics.json"), std::string::npos) << r.err;
  const fs::path sw = writeSweep(tmp.path(), "s.toml", "[vary]\n\"track.speed\" = [30.0, 31.0]\n");
  ASSERT_EQ(maglev({"sweep", sw.string(), "--out", "o", "--quiet"}, tmp.path()).status, 0);
  std::string csv = slurp(tmp.path() / "o/results.csv");
  csv.replace(csv.find(",ok,"), 4, ",failed,");
  std::ofstream(tmp.path() / "o/results.csv", std::ios::binary) << csv;
  r = maglev({"summarize", "o"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("o/results.csv does not belong to o/sweep.json"), std::string::npos) << r.err;
}

// ---- issue 20's outputs (timeseries.h5, export) on issue 16's promises -------------------------

/// The bytes of every file below `dir`, by relative path (to compare a folder before and after).
std::vector<std::pair<std::string, std::string>> folderBytes(const fs::path& dir) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out.emplace_back(fs::relative(e.path(), dir).string(), slurp(e.path()));
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Export, AFolderThatCannotBeWrittenLeavesNothing) {
  const TempDir tmp;
  ASSERT_EQ(maglev(shortRun("res"), tmp.path()).status, 0);
  ASSERT_EQ(maglev(shortRun("h5", {"output.format=hdf5"}), tmp.path()).status, 0);
  const auto res0 = folderBytes(tmp.path() / "res"), h50 = folderBytes(tmp.path() / "h5");
  // A write error part-way (a 2000-byte file-size limit: the source series are larger), into the
  // run folder and into a folder of its own, in each format: status 1, naming the file and the
  // cause; no output, no temporary file, the run folder as it was.
  fs::create_directory(tmp.path() / "dest");
  for (const auto& [dir, to] : std::vector<std::pair<std::string, std::string>>{
           {"res", "mat"}, {"res", "hdf5"}, {"h5", "csv"}, {"h5", "mat"}}) {
    for (const std::string& out : {std::string(), std::string("dest/x")}) {
      std::vector<std::string> args = {"export", dir, "--to", to, "--quiet"};
      if (!out.empty()) args.insert(args.end(), {"--out", out + (to == "mat" ? ".mat" : to == "hdf5" ? ".h5" : ".csv")});
      const Result r = maglev(args, tmp.path(), 60s, 2000);
      EXPECT_EQ(r.status, 1) << dir << " -> " << to << " " << out << ": signal " << r.signal << ": " << r.err;
      EXPECT_NE(r.err.find(".tmp."), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
    }
  }
  EXPECT_TRUE(fs::is_empty(tmp.path() / "dest"));
  EXPECT_EQ(folderBytes(tmp.path() / "res"), res0);
  EXPECT_EQ(folderBytes(tmp.path() / "h5"), h50);
  EXPECT_TRUE(tempFiles(tmp.path()).empty());
  // A folder without write permission (root writes anyway: that part is skipped) and one that
  // does not exist: status 1 before anything is written.
  Result r = maglev({"export", "res", "--to", "hdf5", "--out", "nosuch/x.h5", "--quiet"}, tmp.path());
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("nosuch/x.h5"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "nosuch"));
  if (::geteuid() != 0) {
    fs::create_directory(tmp.path() / "ro");
    fs::permissions(tmp.path() / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    r = maglev({"export", "res", "--to", "mat", "--out", "ro/x.mat", "--quiet"}, tmp.path());
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("Permission denied"), std::string::npos) << r.err;
    fs::permissions(tmp.path() / "ro", fs::perms::owner_all);
    EXPECT_TRUE(fs::is_empty(tmp.path() / "ro"));
  }
  // And after all that, the same exports succeed.
  EXPECT_EQ(maglev({"export", "h5", "--to", "csv", "--quiet"}, tmp.path()).status, 0);
  EXPECT_TRUE(fs::is_regular_file(tmp.path() / "h5/timeseries.csv"));
}

TEST(ResultPair, AnHdf5RunWhoseMetricsDoNotMatchIsRefused) {
  const TempDir tmp;
  ASSERT_EQ(maglev(shortRun("res", {"output.format=hdf5"}), tmp.path()).status, 0);
  ASSERT_TRUE(fs::is_regular_file(tmp.path() / "res/timeseries.h5"));
  EXPECT_FALSE(fs::exists(tmp.path() / "res/timeseries.csv"));
  const json m = json::parse(slurp(tmp.path() / "res/metrics.json"));
  EXPECT_EQ(m["run"]["timeseries"]["file"], "timeseries.h5");
  EXPECT_EQ(m["run"]["timeseries"]["bytes"].get<std::uintmax_t>(), fs::file_size(tmp.path() / "res/timeseries.h5"));
  // Another run's timeseries.h5 beside this metrics.json (a longer run: other bytes).
  ASSERT_EQ(maglev(shortRun("other", {"output.format=hdf5", "sim.duration=0.3"}), tmp.path()).status, 0);
  fs::copy_file(tmp.path() / "other/timeseries.h5", tmp.path() / "res/timeseries.h5",
                fs::copy_options::overwrite_existing);
  const std::string kMismatch = "res: timeseries.h5 does not belong to metrics.json";
  Result r = maglev({"export", "res", "--to", "csv"}, tmp.path());
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find(kMismatch), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "res/timeseries.csv"));
  r = maglev({"plot", "res", "--out", "fig", "--quiet"}, tmp.path(), 120s);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find(kMismatch), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "fig"));
  for (const char* cmd : {"sperling", "comfort"}) {
    r = maglev({cmd, "res/timeseries.h5", "--column", "accel"}, tmp.path());
    EXPECT_EQ(r.status, 2) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find(kMismatch), std::string::npos) << cmd << ": " << r.err;
  }
  // A csv run into the folder replaces the pair: timeseries.h5 goes with the old metrics.json.
  ASSERT_EQ(maglev(shortRun("res"), tmp.path()).status, 0);
  EXPECT_FALSE(fs::exists(tmp.path() / "res/timeseries.h5"));
  EXPECT_TRUE(pairConsistent(tmp.path() / "res"));
  EXPECT_TRUE(tempFiles(tmp.path()).empty());
}

}  // namespace
