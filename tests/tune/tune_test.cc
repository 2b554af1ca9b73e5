// The tuner (tune/tune.h): a problem with a known optimum through the scenario-free objective
// hook, resume after an interruption gives the same result, bad tune files are clear errors
// (exit 2 from the CLI), and one short real tune of the single point against a fine scan.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/sim/run.h"
#include "maglev/tune/tune.h"
#include "support/test_support.h"

namespace maglev::tune {
namespace {

using maglev::test::TempDir;

const std::string kScenario = std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_pid_sine.toml";

std::string tuneText(const std::string& extra_candidate = "", const std::string& extra = "") {
  return "name = \"t\"\nseed = 3\n" + extra +
         "[objective]\nscenarios = [\"" + kScenario + "\"]\n"
         "[[objective.term]]\nmetric = \"e_rms_front_mm\"\nweight = 1.0\n"
         "[global]\nalgorithm = \"GN_CRS2_LM\"\nevaluations = 60\n"
         "[local]\nalgorithm = \"LN_COBYLA\"\nevaluations = 80\nxtol = 1e-7\n"
         "[constraints]\nmin_phase_margin_deg = 30.0\n"
         "[[candidate]]\nname = \"pid\"\n"
         "[[candidate.variable]]\nkey = \"controller.pidsat.kp\"\nlower = 2000.0\nupper = 20000.0\nscale = \"log\"\n"
         "[[candidate.variable]]\nkey = \"controller.pidsat.kd\"\nlower = 10.0\nupper = 200.0\n" +
         extra_candidate;
}

/// A quadratic in the two keys with its minimum at kp = 7000, kd = 80 and a constraint that cuts
/// the box (kd >= 30, written as a normalised phase-margin-like constraint).
Evaluation quadratic(const Candidate&, const std::vector<double>& x) {
  Evaluation e;
  const double a = (x[0] - 7000.0) / 1000.0, b = (x[1] - 80.0) / 10.0;
  e.objective = a * a + b * b + 1.0;
  e.constraints = {(30.0 - x[1]) / 30.0};
  e.details = nlohmann::json::object();
  return e;
}

TEST(Tune, FindsTheKnownOptimumOfAQuadratic) {
  const TempDir tmp;
  const TuneSpec spec = loadTune(tmp.write("q.toml", tuneText()));
  TuneOptions opt;
  opt.out_dir = (tmp.path() / "out").string();
  opt.quiet = true;
  opt.evaluator = quadratic;
  const TuneResult r = runTune(spec, opt);
  ASSERT_EQ(r.candidates.size(), 1u);
  const auto& c = r.candidates[0];
  EXPECT_TRUE(c.best_feasible);
  EXPECT_NEAR(c.best[0], 7000.0, 5.0);
  EXPECT_NEAR(c.best[1], 80.0, 0.05);
  EXPECT_NEAR(c.best_objective, 1.0, 1e-4);
  EXPECT_EQ(c.start[0], 6000.0);  // the scenario's own values, exactly
  EXPECT_EQ(c.start[1], 60.0);
  EXPECT_TRUE(std::filesystem::exists(tmp.path() / "out" / "tune.json"));
  EXPECT_TRUE(std::filesystem::exists(tmp.path() / "out" / "trace.csv"));
  EXPECT_TRUE(std::filesystem::exists(tmp.path() / "out" / "comparison.md"));
}

// An optimum on a log-scaled variable's upper bound, which is also the key's largest valid
// value: the values handed to the runs never pass the bound (exp(log(upper)) rounds above it).
TEST(Tune, ValuesStayInsideTheirBounds) {
  const TempDir tmp;
  const std::string text =
      "[objective]\nscenarios = [\"" + kScenario + "\"]\n[[objective.term]]\nmetric = \"e_rms_front_mm\"\n"
      "[global]\nalgorithm = \"GN_DIRECT_L\"\nevaluations = 30\n[local]\nalgorithm = \"LN_COBYLA\"\nevaluations = 30\n"
      "[[candidate]]\n[[candidate.variable]]\nkey = \"controller.pidsat.ki\"\nlower = 0.1\nupper = 1000000.0\nscale = \"log\"\n";
  const TuneSpec spec = loadTune(tmp.write("b.toml", text));
  double largest = 0.0;
  TuneOptions opt;
  opt.out_dir = (tmp.path() / "out").string();
  opt.quiet = true;
  opt.evaluator = [&](const Candidate& c, const std::vector<double>& x) {
    largest = std::max(largest, x[0]);
    (void)candidateScenario(spec, c, x, spec.scenarios[0], -1);  // throws past the key's range
    Evaluation e;
    e.objective = -std::log(x[0]);
    e.details = nlohmann::json::object();
    return e;
  };
  const TuneResult r = runTune(spec, opt);
  EXPECT_LE(largest, 1e6);
  EXPECT_EQ(r.candidates[0].best[0], 1e6);
}

TEST(Tune, ResumeAfterAnInterruptionGivesTheSameResult) {
  const TempDir tmp;
  const TuneSpec spec = loadTune(tmp.write("q.toml", tuneText()));
  TuneOptions opt;
  opt.quiet = true;
  opt.evaluator = quadratic;
  opt.out_dir = (tmp.path() / "whole").string();
  const TuneResult whole = runTune(spec, opt);
  // Interrupted twice (after 17 and then 40 more new evaluations), then finished.
  opt.out_dir = (tmp.path() / "parts").string();
  opt.max_evaluations = 17;
  const TuneResult part1 = runTune(spec, opt);
  EXPECT_TRUE(part1.interrupted);
  EXPECT_EQ(part1.new_evaluations, 17);
  EXPECT_FALSE(std::filesystem::exists(tmp.path() / "parts" / "tune.json"));
  // A line cut by the interruption (no newline) is dropped on resume, not appended to.
  {
    std::ofstream j(tmp.path() / "parts" / "journal.jsonl", std::ios::app | std::ios::binary);
    j << "{\"key\": \"3fd";
  }
  opt.max_evaluations = 40;
  const TuneResult part2 = runTune(spec, opt);
  EXPECT_TRUE(part2.interrupted);
  opt.max_evaluations = -1;
  const TuneResult rest = runTune(spec, opt);
  ASSERT_FALSE(rest.interrupted);
  EXPECT_GT(rest.cached_evaluations, 0);
  EXPECT_EQ(part1.new_evaluations + part2.new_evaluations + rest.new_evaluations, whole.new_evaluations);
  ASSERT_EQ(rest.candidates.size(), 1u);
  EXPECT_EQ(rest.candidates[0].best, whole.candidates[0].best);  // bit for bit
  EXPECT_EQ(rest.candidates[0].best_objective, whole.candidates[0].best_objective);
  EXPECT_EQ(maglev::test::slurp(tmp.path() / "parts" / "trace.csv"), maglev::test::slurp(tmp.path() / "whole" / "trace.csv"));
  // The same seed gives the same run; another seed (stochastic global stage) another trace.
  const TuneSpec other = loadTune(tmp.write("q2.toml", tuneText("", "") + ""));
  TuneSpec reseeded = other;
  reseeded.seed = 4;
  opt.out_dir = (tmp.path() / "seed4").string();
  runTune(reseeded, opt);
  EXPECT_NE(maglev::test::slurp(tmp.path() / "seed4" / "trace.csv"), maglev::test::slurp(tmp.path() / "whole" / "trace.csv"));
  // A journal of another tune is refused.
  opt.out_dir = (tmp.path() / "whole").string();
  EXPECT_THROW(runTune(reseeded, opt), TuneError);
}

// A journal line damaged before its last line (not JSON, or an entry without its exact bits) is
// refused with the file and line, and nothing is replaced.
TEST(Tune, DamagedJournalIsRefusedWithItsLine) {
  const TempDir tmp;
  const TuneSpec spec = loadTune(tmp.write("q.toml", tuneText()));
  TuneOptions opt;
  opt.quiet = true;
  opt.evaluator = quadratic;
  opt.out_dir = (tmp.path() / "j").string();
  opt.max_evaluations = 5;
  runTune(spec, opt);
  const auto path = tmp.path() / "j" / "journal.jsonl";
  const std::string good = maglev::test::slurp(path);
  auto refusal = [&](const std::string& text) -> std::string {
    { std::ofstream(path, std::ios::binary) << text; }
    try {
      runTune(spec, opt);
    } catch (const TuneError& e) {
      EXPECT_EQ(maglev::test::slurp(path), text);  // left as it was
      return e.what();
    }
    return "(no error)";
  };
  std::string lines = good;
  const auto third = lines.find('\n', lines.find('\n') + 1) + 1;  // line 3 starts here
  std::string not_json = lines;
  not_json.insert(third, "garbage\n");
  EXPECT_NE(refusal(not_json).find("journal.jsonl:3: damaged journal line"), std::string::npos) << refusal(not_json);
  std::string no_bits = lines;
  const auto ob = no_bits.find("\"objective_bits\"", third);
  no_bits.replace(ob, 16, "\"objective_bitz\"");
  EXPECT_NE(refusal(no_bits).find("journal.jsonl:3: damaged journal entry"), std::string::npos) << refusal(no_bits);
  EXPECT_NE(refusal("{\"tune\": 1}\n").find("journal.jsonl:1: not a tune journal"), std::string::npos);
}

TEST(Tune, BadFilesAreClearErrors) {
  const TempDir tmp;
  auto message = [&](const std::string& text) -> std::string {
    try {
      loadTune(tmp.write("bad.toml", text));
    } catch (const TuneError& e) {
      return e.what();
    }
    return "(no error)";
  };
  const std::string ok = tuneText();
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = ok;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  EXPECT_NE(message(replaced("controller.pidsat.kd", "controller.pidsat.kdd")).find("unknown key 'controller.pidsat.kdd'"),
            std::string::npos);
  EXPECT_NE(message(replaced("controller.pidsat.kd", "controller.pidsat.kdd")).find("did you mean"), std::string::npos);
  EXPECT_NE(message(replaced("controller.pidsat.kd\"", "controller.type\"")).find("not a numeric key"), std::string::npos);
  EXPECT_NE(message(replaced("lower = 10.0", "lower = 300.0")).find("empty bounds"), std::string::npos);
  EXPECT_NE(message(replaced("lower = 10.0", "lower = 200.0")).find("empty bounds"), std::string::npos);
  EXPECT_NE(message(replaced("upper = 200.0", "upper = 20000.0")).find("out of range"), std::string::npos);
  EXPECT_NE(message(replaced("e_rms_front_mm", "e_rms_frnt_mm")).find("unknown metric 'e_rms_frnt_mm'"), std::string::npos);
  EXPECT_NE(message(replaced("LN_COBYLA", "LN_FOO")).find("unknown algorithm 'LN_FOO'"), std::string::npos);
  EXPECT_NE(message(replaced("min_phase_margin_deg", "min_phase_margin")).find("unknown key"), std::string::npos);
  EXPECT_NE(message(replaced("seed = 3", "sed = 3")).find("bad.toml:2: key 'sed': unknown key"), std::string::npos);
  EXPECT_NE(message(replaced("scale = \"log\"", "scale = \"log\"\nlower2 = 1")).find("unknown key"), std::string::npos);
  EXPECT_NE(message(replaced("lower = 2000.0", "lower = 0.0")).find("log scale needs lower > 0"), std::string::npos);
  EXPECT_NE(message(replaced(kScenario, "/nonexistent.toml")).find("cannot open"), std::string::npos);
  EXPECT_NE(message("[objective]\n").find("scenario"), std::string::npos);
  // The CLI: exit 2, one message naming the file and key, nothing written.
  const std::string bad = tmp.write("bad_cli.toml", replaced("e_rms_front_mm", "nope"));
  const auto r = maglev::test::runCommand(maglev::test::maglevCommand("tune " + maglev::test::quote(bad) + " --out out"),
                                          tmp.path(), tmp.path() / "o.txt", tmp.path() / "e.txt");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bad_cli.toml:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("unknown metric 'nope'"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp.path() / "out"));
}

// A real (short) tune of the single point: kD against the RMS gap error of a 10-Hz, 1-mm sine
// (more damping glues the magnet to the rail: the error falls with kD) under a bound on the
// magnet's RMS acceleration (which rises with kD): the best kD is where the bound binds. The
// tuner (simulations, the constraint, both stages) lands within 2 % of a fine scan's answer.
TEST(Tune, SinglePointKdMatchesAFineScan) {
  const TempDir tmp;
  const std::string text =
      "name = \"kd\"\n[objective]\nscenarios = [\"" + kScenario + "\"]\n"
      "set = [\"sim.duration=1.5\", \"sim.metrics_from=0.5\", \"sim.initial_gap=0.010\", \"track.start_time=0.1\",\n"
      "       \"eddy.coils=none\", \"track.irregularity.wavelength=4\", \"track.irregularity.amplitude=0.001\"]\n"
      "[[objective.term]]\nmetric = \"e_rms_front_mm\"\n"
      "[constraints]\n[[constraints.metric]]\nmetric = \"a_m_rms\"\nmax = 2.6\n"
      "[global]\nalgorithm = \"GN_DIRECT_L\"\nevaluations = 12\n"
      "[local]\nalgorithm = \"LN_COBYLA\"\nevaluations = 30\nxtol = 1e-5\n"
      "[[candidate]]\nname = \"pid\"\n"
      "[[candidate.variable]]\nkey = \"controller.pidsat.kd\"\nlower = 20.0\nupper = 320.0\nscale = \"log\"\n";
  const TuneSpec spec = loadTune(tmp.write("kd.toml", text));
  TuneOptions opt;
  opt.out_dir = (tmp.path() / "out").string();
  opt.quiet = true;
  const TuneResult r = runTune(spec, opt);
  ASSERT_EQ(r.candidates.size(), 1u);
  ASSERT_TRUE(r.candidates[0].best_feasible);
  const double best = r.candidates[0].best[0];
  // The scan: 5 % steps, then 0.25 % steps within +-10 % of its best; the feasible point of
  // least error.
  double scan_best = 0.0, scan_f = INFINITY;
  auto scan = [&](double from, double to, double factor) {
    for (double kd = from; kd <= to; kd *= factor) {
      const Scenario sc = candidateScenario(spec, spec.candidates[0], {kd}, spec.scenarios[0], -1);
      const sim::RunResult res = sim::runScenario(sc, {});
      const auto& m = res.report["metrics"];
      const double f = m["e_rms_front_mm"].get<double>();
      if (m["a_m_rms"].get<double>() <= 2.6 && f < scan_f) scan_f = f, scan_best = kd;
    }
  };
  scan(20.0, 320.0, 1.05);
  scan(scan_best / 1.1, scan_best * 1.1, 1.0025);
  EXPECT_GT(scan_best, 25.0);  // the bound binds inside the range
  EXPECT_LT(scan_best, 300.0);
  EXPECT_NEAR(best / scan_best, 1.0, 0.02) << best << " vs scan " << scan_best;
  EXPECT_LE(r.candidates[0].best_objective, scan_f * 1.01);
  std::printf("  tuned kD %.3f A s/m (e_RMS %.6f mm, %lld evaluations); fine scan %.3f (%.6f mm)\n", best,
              r.candidates[0].best_objective, r.candidates[0].evaluations, scan_best, scan_f);
}

}  // namespace
}  // namespace maglev::tune
