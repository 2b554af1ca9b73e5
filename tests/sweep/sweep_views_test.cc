// Sweep views (issue 20, docs/sweeps.md): groups and pivots sorted as numbers, numeric JSON keys,
// did-you-mean for unknown columns, run folders and legends named by parameter values. Tables are
// built in memory (no runs) except for the run-folder check.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "maglev/sweep/sweep.h"
#include "support/test_support.h"

namespace {

using maglev::sweep::Table;
namespace sweep = maglev::sweep;

/// A results table with keys kd and speed and one metric.
Table table() {
  Table t;
  t.header = {"index", "id", "status", "error", "controller.pidsat.kd", "track.speed", "e_rms_front_mm"};
  int i = 0;
  for (const char* kd : {"100.0", "40.0", "60.0"})
    for (const char* v : {"20", "5"}) {
      const double e = std::stod(kd) / 100.0 + std::stod(v);
      t.rows.push_back({std::to_string(i), "id" + std::to_string(i), "ok", "", kd, v, std::to_string(e)});
      ++i;
    }
  t.rows.push_back({"6", "id6", "ok", "", "40.0", "5", "5.6"});  // a second run in one cell
  return t;
}

TEST(SweepViews, CellsSortAndReadAsNumbers) {
  EXPECT_TRUE(sweep::cellLess("40.0", "100.0"));  // not as text
  EXPECT_TRUE(sweep::cellLess("-1", "0.5"));
  EXPECT_TRUE(sweep::cellLess("7", "abc"));  // numbers first
  EXPECT_TRUE(sweep::cellLess("abc", "abd"));
  EXPECT_EQ(sweep::cellValue("4000"), 4000);
  EXPECT_TRUE(sweep::cellValue("4000").is_number_integer());
  EXPECT_TRUE(sweep::cellValue("40.0").is_number_float());
  EXPECT_EQ(sweep::cellValue("/a/b.toml"), "/a/b.toml");
  EXPECT_TRUE(sweep::cellValue("").is_null());
}

TEST(SweepViews, SummarizeGroupsInNumericOrderWithNumericKeys) {
  const auto s = sweep::summarize(table(), {"controller.pidsat.kd"});
  ASSERT_EQ(s["groups"].size(), 3u);
  EXPECT_EQ(s["groups"][0]["key"]["controller.pidsat.kd"], 40.0);
  EXPECT_TRUE(s["groups"][0]["key"]["controller.pidsat.kd"].is_number());
  EXPECT_EQ(s["groups"][1]["key"]["controller.pidsat.kd"], 60.0);
  EXPECT_EQ(s["groups"][2]["key"]["controller.pidsat.kd"], 100.0);
  EXPECT_NE(sweep::summaryText(s).find("controller.pidsat.kd=40.0"), std::string::npos) << sweep::summaryText(s);
}

TEST(SweepViews, PivotIsTheMeanPerCell) {
  const auto p = sweep::pivot(table(), "controller.pidsat.kd", "track.speed", "e_rms_front_mm");
  EXPECT_EQ(p.rows, (std::vector<std::string>{"40.0", "60.0", "100.0"}));
  EXPECT_EQ(p.cols, (std::vector<std::string>{"5", "20"}));
  ASSERT_TRUE(p.mean[0][0]);
  EXPECT_NEAR(*p.mean[0][0], (5.4 + 5.6) / 2.0, 1e-12);  // two runs in (40, 5)
  EXPECT_EQ(p.n[0][0], 2);
  EXPECT_NEAR(*p.mean[2][1], 21.0, 1e-12);
  const auto j = sweep::pivotJson(p);
  EXPECT_EQ(j["rows"][0], 40.0);
  EXPECT_EQ(j["cols"][1], 20);
  EXPECT_EQ(j["n"][0][0], 2);
  const std::string text = sweep::pivotText(p);
  EXPECT_NE(text.find("controller.pidsat.kd down, track.speed across"), std::string::npos) << text;
  EXPECT_LT(text.find(" 40.0 "), text.find(" 100.0 ")) << text;
  const auto one = sweep::pivot(table(), "track.speed", "", "e_rms_front_mm");
  EXPECT_EQ(one.cols.size(), 1u);
  EXPECT_EQ(one.n[0][0], 4);
}

TEST(SweepViews, UnknownColumnsSuggestTheRightOne) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const sweep::SweepError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] { sweep::summarize(table(), {"kd"}); })
                .find("summarize --by 'kd': no such column; did you mean 'controller.pidsat.kd'?"),
            std::string::npos);
  EXPECT_NE(message([] { sweep::pivot(table(), "track.sped", "kd", "e_rms_front_mm"); })
                .find("did you mean 'track.speed'?"),
            std::string::npos);
  EXPECT_NE(message([] { sweep::pivot(table(), "track.speed", "", "e_rms_fron_mm"); })
                .find("summarize --metric 'e_rms_fron_mm': no such column; did you mean 'e_rms_front_mm'?"),
            std::string::npos);
  EXPECT_EQ(message([] { sweep::summarize(table(), {"zzzzzzzz"}); }).find("did you mean"), std::string::npos);
}

TEST(SweepViews, RunFoldersAndLabelsCarryTheParameterValues) {
  sweep::RunSpec r{3, "1ced8224784e9da3", {{"controller.pidsat.kp", "4000"}, {"track.speed", "20.0"}}};
  EXPECT_EQ(sweep::runLabel(r), "kp=4000, speed=20.0");
  EXPECT_EQ(sweep::runFolder(r), "kp=4000_speed=20.0_1ced8224784e9da3");
  sweep::RunSpec s{0, "00ff", {{"scenario", "\"/x/straight_random_robustpi.toml\""}, {"name", "\"a b/c\""}}};
  EXPECT_EQ(sweep::runLabel(s), "straight_random_robustpi, name=a b/c");
  EXPECT_EQ(sweep::runFolder(s), "straight_random_robustpi_name=a_b-c_00ff");
  const auto j = sweep::runInfo(r);
  EXPECT_EQ(j["params"]["controller.pidsat.kp"], 4000);
  EXPECT_EQ(j["label"], "kp=4000, speed=20.0");

  // keep_runs writes runs/<label>_<id>/ with sweep_run.json beside the run's files.
  maglev::test::TempDir d;
  const std::string file = d.write("s.toml", std::string("base = \"") + MAGLEV_SOURCE_DIR +
                                                  "/scenarios/single_point_pid_sine.toml\"\nkeep_runs = true\n"
                                                  "set = [\"sim.duration=2.05\"]\n[vary]\n\"controller.pidsat.kp\" = [5000]\n");
  sweep::SweepOptions o;
  o.out_dir = (d.path() / "o").string();
  o.quiet = true;
  o.jobs = 1;
  const auto spec = sweep::loadSweep(file);
  sweep::runSweep(spec, o);
  const auto folder = d.path() / "o" / "runs" / sweep::runFolder(sweep::expandRuns(spec)[0]);
  EXPECT_TRUE(std::filesystem::exists(folder / "metrics.json")) << folder;
  EXPECT_NE(maglev::test::slurp(folder / "sweep_run.json").find("\"label\": \"kp=5000\""), std::string::npos);
}

}  // namespace
