// Sweeps (issue 8): shards equal the unsharded sweep row for row, a killed and resumed sweep
// equals an uninterrupted one, --jobs does not change the results, a failing run is recorded.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "maglev/sweep/sweep.h"

namespace fs = std::filesystem;
using namespace maglev;

namespace {

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct SweepDir {
  fs::path dir;
  std::string file;
  explicit SweepDir(const std::string& tag, const std::string& extra_vary = "") {
    dir = fs::temp_directory_path() / ("maglev_sweep_" + tag + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    file = (dir / "s.toml").string();
    std::ofstream(file) << "name = \"t\"\n"
                        << "base = \"" << MAGLEV_SOURCE_DIR << "/scenarios/single_point_pid_sine.toml\"\n"
                        << "set = [\"sim.duration=2.2\", \"sim.metrics_from=2.0\"]\n"
                        << "[vary]\n"
                        << "\"controller.pidsat.kp\" = [5000, 6000]\n"
                        << "\"track.irregularity.amplitude\" = {from = 0.001, to = 0.003, steps = 3}\n"
                        << extra_vary;
  }
  ~SweepDir() { fs::remove_all(dir); }
  std::string out(const std::string& n) const { return (dir / n).string(); }
};

sweep::SweepResult run(const SweepDir& d, const std::string& out, int jobs, int k = 1, int n = 1) {
  sweep::SweepOptions o;
  o.out_dir = d.out(out);
  o.jobs = jobs;
  o.shard_k = k, o.shard_n = n;
  o.quiet = true;
  return sweep::runSweep(sweep::loadSweep(d.file), o);
}

TEST(Sweep, ExpandsGridWithStableIds) {
  SweepDir d("expand");
  const auto spec = sweep::loadSweep(d.file);
  const auto runs = sweep::expandRuns(spec);
  ASSERT_EQ(runs.size(), 6u);
  EXPECT_EQ(runs[0].params[0].second, "5000");
  EXPECT_EQ(runs[1].params[1].second, "0.002");  // the last axis varies fastest
  std::set<std::string> ids;
  for (const auto& r : runs) ids.insert(r.id);
  EXPECT_EQ(ids.size(), 6u);
  EXPECT_EQ(sweep::expandRuns(sweep::loadSweep(d.file))[4].id, runs[4].id);  // stable
}

// Issue 16: a run's id is its resolved scenario's content: the same base content under another
// path (and another sweep file) gives the same ids; an edit of the base gives other ids.
TEST(Sweep, IdsComeFromTheResolvedContentNotThePath) {
  SweepDir d("ids");
  const auto ids = [](const sweep::SweepSpec& sp) {
    std::vector<std::string> v;
    for (const auto& r : sp.runs) v.push_back(r.id);
    return v;
  };
  const auto want = ids(sweep::loadSweep(d.file));
  const std::string base_text = slurp(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_pid_sine.toml");
  fs::create_directories(d.dir / "copy");
  std::ofstream(d.dir / "copy" / "base.toml") << base_text;
  std::string sweep_text = slurp(d.file);
  const std::string from = std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_pid_sine.toml";
  sweep_text.replace(sweep_text.find(from), from.size(), (d.dir / "copy" / "base.toml").string());
  std::ofstream(d.dir / "copy" / "s.toml") << sweep_text;
  EXPECT_EQ(ids(sweep::loadSweep((d.dir / "copy" / "s.toml").string())), want);
  std::string edited = base_text;
  edited.replace(edited.find("kd = 60.0"), 9, "kd = 61.0");
  std::ofstream(d.dir / "copy" / "base.toml") << edited;
  const auto other = ids(sweep::loadSweep((d.dir / "copy" / "s.toml").string()));
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NE(other[i], want[i]) << i;
  // The runs start from the content read at load time: an edit during the sweep changes nothing.
  const auto spec = sweep::loadSweep((d.dir / "copy" / "s.toml").string());
  std::ofstream(d.dir / "copy" / "base.toml") << base_text;
  EXPECT_EQ(sweep::scenarioOf(spec, spec.runs[0]).controller.pidsat.kd, 61.0);
}

TEST(Sweep, ShardsUnionEqualsUnshardedAndJobsDoNotMatter) {
  SweepDir d("shards");
  const auto all = run(d, "all", 2);
  EXPECT_EQ(all.total, 6);
  EXPECT_EQ(all.failed, 0);
  run(d, "j1", 1);
  EXPECT_EQ(slurp(d.out("all") + "/results.csv"), slurp(d.out("j1") + "/results.csv"));
  run(d, "s1", 1, 1, 3);
  run(d, "s2", 2, 2, 3);
  run(d, "s3", 1, 3, 3);
  EXPECT_THROW(sweep::mergeShards({d.out("s1"), d.out("s2")}, d.out("m_bad")), sweep::SweepError);
  EXPECT_THROW(sweep::mergeShards({d.out("s1"), d.out("s1"), d.out("s2"), d.out("s3")}, d.out("m_dup")),
               sweep::SweepError);
  sweep::mergeShards({d.out("s3"), d.out("s1"), d.out("s2")}, d.out("merged"));
  EXPECT_EQ(slurp(d.out("all") + "/results.csv"), slurp(d.out("merged") + "/results.csv"));
}

TEST(Sweep, ResumeAfterAKillMidLineGivesTheSameRows) {
  SweepDir d("resume");
  run(d, "full", 2);
  const std::string want = slurp(d.out("full") + "/results.csv");
  // Emulate a kill: the journal keeps the header, two complete rows and half of a third.
  const std::string journal = slurp(d.out("full") + "/results.journal.csv");
  std::size_t cut = 0;
  for (int lines = 0; lines < 3; ++lines) cut = journal.find('\n', cut) + 1;
  fs::create_directories(d.out("killed"));
  std::ofstream(d.out("killed") + "/results.journal.csv", std::ios::binary)
      << journal.substr(0, cut) << journal.substr(cut, 20);
  const auto r = run(d, "killed", 2);
  EXPECT_EQ(r.skipped, 2);
  EXPECT_EQ(r.ran, 4);
  EXPECT_EQ(slurp(d.out("killed") + "/results.csv"), want);
  // A second resume runs nothing.
  EXPECT_EQ(run(d, "killed", 2).ran, 0);
  EXPECT_EQ(slurp(d.out("killed") + "/results.csv"), want);
}

TEST(Sweep, RealSigkillAndResumeThroughTheCli) {
  SweepDir d("sigkill");
  run(d, "ref", 2);
  const std::string out = d.out("cli");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(MAGLEV_BINARY, MAGLEV_BINARY, "sweep", d.file.c_str(), "--out", out.c_str(), "--jobs", "2",
            "--quiet", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  const std::string cmd = std::string(MAGLEV_BINARY) + " sweep " + d.file + " --out " + out + " --quiet";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(slurp(out + "/results.csv"), slurp(d.out("ref") + "/results.csv"));
}

TEST(Sweep, FailingRunIsRecordedNotFatal) {
  SweepDir d("fail", "\"single_point.mass\" = [750.0, 100000.0]\n");
  const auto r = run(d, "o", 2);
  EXPECT_EQ(r.total, 12);
  EXPECT_EQ(r.failed, 6);  // 100 t cannot be levitated: status error, message kept
  const auto t = sweep::readResults(d.out("o") + "/results.csv");
  int errors = 0;
  for (const auto& row : t.rows)
    if (row[2] == "error") {
      ++errors;
      EXPECT_NE(row[3].find("cannot be levitated"), std::string::npos);
    }
  EXPECT_EQ(errors, 6);
}

TEST(Sweep, SummarizeGroupsAndPercentiles) {
  SweepDir d("summ");
  run(d, "o", 2);
  const auto t = sweep::readResults(d.out("o") + "/results.csv");
  const auto s = sweep::summarize(t, {"controller.pidsat.kp"});
  ASSERT_EQ(s["groups"].size(), 2u);
  const auto& m = s["groups"][0]["metrics"]["max_e_front_mm"];
  EXPECT_EQ(m["n"].get<int>(), 3);
  EXPECT_LE(m["p5"].get<double>(), m["p50"].get<double>());
  EXPECT_LE(m["p50"].get<double>(), m["p95"].get<double>());
  EXPECT_THROW(sweep::summarize(t, {"nope"}), sweep::SweepError);
}

TEST(Sweep, BadSweepFilesAreRejectedWithTheKey) {
  SweepDir d("bad");
  auto expectBad = [&](const std::string& text, const std::string& fragment) {
    std::ofstream(d.file) << text;
    try {
      sweep::loadSweep(d.file);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  const std::string base = std::string("base = \"") + MAGLEV_SOURCE_DIR + "/scenarios/single_point_pid_sine.toml\"\n";
  expectBad("[vary]\nx = [1]\n", "needs a base scenario");
  expectBad(base + "[vary]\n\"controller.pidsat.kpp\" = [1]\n", "vary.controller.pidsat.kpp");
  expectBad(base + "[vary]\n\"controller.pidsat.kp\" = [-5]\n", "out of range");
  expectBad(base + "mode = \"cube\"\n", "grid");
  expectBad(base + "colour = 1\n", "unknown key");
  expectBad(base + "[vary]\n\"track.speed\" = {from = 1.0, to = 2.0}\n", "steps");
  EXPECT_THROW(sweep::parseShard("3/2"), sweep::SweepError);
  EXPECT_THROW(sweep::parseShard("a/b"), sweep::SweepError);
  EXPECT_EQ(sweep::parseShard("2/5"), std::make_pair(2, 5));
}

}  // namespace
