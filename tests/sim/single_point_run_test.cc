// Closed-loop runs of the single-point unit (SPEC 3, 5): rest at the target, RK4 convergence
// order, lift-off and hold with both controllers, the standing error PIDSAT leaves under eddy
// loss and a load step (and RobustPI does not), and bit-identical repeat runs.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "maglev/io/config.h"
#include "maglev/io/scenario.h"
#include "maglev/magnet/force.h"
#include "maglev/sim/run.h"

namespace maglev::sim {
namespace {

std::string scenarioPath(const std::string& name) {
  return std::string(MAGLEV_SOURCE_DIR) + "/scenarios/" + name;
}

Scenario load(const std::string& name, const std::vector<std::string>& sets) {
  return loadScenario(scenarioPath(name), sets);
}

RunResult runKeep(const Scenario& sc) {
  RunOptions opt;
  opt.keep_series = true;
  return runScenario(sc, opt);
}

const std::vector<double>& column(const RunResult& r, const std::string& name) {
  const auto it = std::find(r.columns.begin(), r.columns.end(), name);
  if (it == r.columns.end()) throw std::runtime_error("no column " + name);
  return r.series[static_cast<std::size_t>(it - r.columns.begin())];
}

/// Mean of `col` over rows with t >= from.
double meanFrom(const RunResult& r, const std::string& col, double from) {
  const auto& t = column(r, "t");
  const auto& x = column(r, col);
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] >= from - 1e-9) sum += x[i], ++n;
  return n ? sum / n : NAN;
}

/// Largest |col - ref| over rows with t >= from.
double maxDevFrom(const RunResult& r, const std::string& col, double ref, double from) {
  const auto& t = column(r, "t");
  const auto& x = column(r, col);
  double worst = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] >= from - 1e-9) worst = std::max(worst, std::abs(x[i] - ref));
  return worst;
}

long long contactsInWindow(const RunResult& r) {
  return r.report["metrics"]["contacts"].get<long long>();
}

// Flat track, no eddy loss, PIDSAT with its static feedforward, starting at the target gap.
const std::vector<std::string> kAtRest = {
    "track.irregularity.type=none", "eddy.coils=none", "sim.initial_gap=0.010",
    "sim.duration=1.0",             "sim.metrics_from=0.5", "output.columns=gap,accel,current"};

TEST(SinglePointRun, StaysAtRestAtTheTargetGap) {
  const auto r = runKeep(load("single_point_pid_sine.toml", kAtRest));
  ASSERT_EQ(r.status, RunStatus::ok);
  EXPECT_LT(maxDevFrom(r, "gap", 0.010, 0.0), 1e-12);
  EXPECT_LT(maxDevFrom(r, "accel", 0.0, 0.0), 1e-8);
  const auto& cur = column(r, "current");
  EXPECT_NEAR(cur.front(), 28.4, 0.05);
  EXPECT_LT(maxDevFrom(r, "current", cur.front(), 0.0), 1e-9);
  EXPECT_EQ(r.report["metrics"]["contacts_total"].get<long long>(), 0);
}

/// State (z, velocity) at t = 0.5 s of the smooth case with step dt.
std::array<double, 2> smoothCaseState(double dt) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "sim.dt=%.17g", dt);
  const auto sc = load("single_point_pid_sine.toml",
                       {"track.irregularity.type=none", "force.model=saturation",
                        "sim.initial_gap=0.012", "sim.control_period=0.002", buf,
                        "sim.duration=0.5", "sim.metrics_from=0.25", "output.every=0.002",
                        "output.columns=z,velocity,gap"});
  const auto r = runKeep(sc);
  EXPECT_EQ(r.status, RunStatus::ok);
  EXPECT_NEAR(column(r, "t").back(), 0.5, 1e-12);
  // Smooth: never in contact, never past the force peak.
  EXPECT_EQ(r.report["metrics"]["contacts_total"].get<long long>(), 0);
  EXPECT_EQ(r.report["events"]["counts"]["deep_saturation"].get<long long>(), 0);
  return {column(r, "z").back(), column(r, "velocity").back()};
}

TEST(SinglePointRun, Rk4ConvergesWithOrderFour) {
  // Start 2 mm below the target (no contact, no clamp, below the force peak). Fixed control
  // period 2 ms (zero-order hold), so every dt = 2 ms / 2^k samples the controller at the same
  // instants and the right-hand side is smooth within each step.
  const auto ref = smoothCaseState(2e-3 / 256.0);
  std::vector<double> err;
  for (int k = 0; k < 4; ++k) {
    const auto s = smoothCaseState(2e-3 / std::ldexp(1.0, k));
    // Position error plus velocity error scaled by the loop's time scale (~ 20 ms).
    err.push_back(std::hypot(s[0] - ref[0], 0.02 * (s[1] - ref[1])));
  }
  for (std::size_t k = 0; k + 1 < err.size(); ++k) {
    ASSERT_GT(err[k + 1], 0.0);
    const double ratio = err[k] / err[k + 1];
    EXPECT_GT(ratio, 12.0) << "dt = 2e-3/2^" << k << ": errors " << err[k] << ", " << err[k + 1];
    EXPECT_LT(ratio, 20.0) << "dt = 2e-3/2^" << k << ": errors " << err[k] << ", " << err[k + 1];
  }
  // The finest error is far above round-off (eps * 2 mm ~ 4e-19 m), so the ratios measure
  // truncation.
  EXPECT_GT(err.back(), 1e-15) << err[0] << " " << err[1] << " " << err[2] << " " << err[3];
}

TEST(SinglePointRun, PidSatLiftsOffAndHoldsTheTargetGap) {
  // No eddy loss: PIDSAT's feedforward then carries the load exactly (SPEC 5).
  const auto r = runKeep(load("single_point_pid_sine.toml",
                              {"track.irregularity.type=none", "eddy.coils=none",
                               "sim.duration=3.0", "sim.metrics_from=2.0"}));
  ASSERT_EQ(r.status, RunStatus::ok);
  const auto& gap = column(r, "gap");
  EXPECT_DOUBLE_EQ(gap.front(), 0.020);
  EXPECT_LT(std::abs(gap.back() - 0.010), 0.05e-3);
  EXPECT_LT(maxDevFrom(r, "gap", 0.010, 2.0), 0.05e-3);
  EXPECT_EQ(contactsInWindow(r), 0);
  EXPECT_FALSE(r.report["failure"].get<bool>());
  // It did leave the skids: the current rose well above the static 28.4 A to lift off.
  EXPECT_GT(*std::max_element(column(r, "current").begin(), column(r, "current").end()), 50.0);
}

TEST(SinglePointRun, RobustPiLiftsOffAndHoldsTheTargetGap) {
  // With the shipped eddy loss at 40 m/s: the integral removes it.
  const auto r = runKeep(load("single_point_robustpi_sine.toml",
                              {"track.irregularity.type=none", "sim.duration=3.0",
                               "sim.metrics_from=2.0"}));
  ASSERT_EQ(r.status, RunStatus::ok);
  const auto& gap = column(r, "gap");
  EXPECT_DOUBLE_EQ(gap.front(), 0.020);
  EXPECT_LT(std::abs(gap.back() - 0.010), 0.05e-3);
  EXPECT_EQ(contactsInWindow(r), 0);
  EXPECT_FALSE(r.report["failure"].get<bool>());
  ASSERT_NE(std::find(r.columns.begin(), r.columns.end(), "b_hat"), r.columns.end());
  EXPECT_GT(column(r, "b_hat").back(), 0.0);  // the adaptation is active
}

TEST(SinglePointRun, RobustPiRemovesTheStandingErrorPidSatLeaves) {
  // Eddy loss on the leading coil at 40 m/s (phi ~ 0.80), no irregularity.
  const std::vector<std::string> sets = {"track.irregularity.type=none", "sim.duration=5.0",
                                         "sim.metrics_from=4.0"};
  const auto pid = runKeep(load("single_point_pid_sine.toml", sets));
  const auto rpi = runKeep(load("single_point_robustpi_sine.toml", sets));
  ASSERT_EQ(pid.status, RunStatus::ok);
  ASSERT_EQ(rpi.status, RunStatus::ok);
  const double e_pid = meanFrom(pid, "gap", 4.0) - 0.010;
  const double e_rpi = meanFrom(rpi, "gap", 4.0) - 0.010;
  EXPECT_GT(e_pid, 0.1e-3) << "PIDSAT sags under the lost lift (gap larger)";
  EXPECT_LT(std::abs(e_rpi), 0.01e-3);
  // The standing error is the lost force over the loop's stiffness (step / force slope).
  const auto sc = load("single_point_pid_sine.toml", sets);
  const magnet::LevitationForce f(sc.force);
  const double phi = magnet::eddyFactorLead(40.0, 3.5e-3, 0.7);
  const double i0 = f.equilibriumCurrent(0.010, 750.0 * 9.81 / 2.0);
  const double h = 1e-6;
  const double dfdi = (1.0 + phi) * (f.force(0.010, i0 + 1e-3, 1.0) - f.force(0.010, i0 - 1e-3, 1.0)) / 2e-3;
  const double dfdd = (1.0 + phi) * (f.force(0.010 + h, i0, 1.0) - f.force(0.010 - h, i0, 1.0)) / (2 * h);
  const double lost = (1.0 - phi) * f.force(0.010, i0, 1.0);
  const double expected = lost / (6000.0 * dfdi + dfdd);
  EXPECT_NEAR(e_pid, expected, 0.2 * expected);
}

TEST(SinglePointRun, LoadStepShiftsPidSatErrorButNotRobustPi) {
  const double step = 500.0;  // N, downward, at t = 3 s
  const std::vector<std::string> sets = {
      "track.irregularity.type=none", "eddy.coils=none", "sim.duration=6.0",
      "sim.metrics_from=5.0", "single_point.external_force=step", "single_point.step_time=3.0",
      "single_point.step_force=500.0"};
  const auto pid = runKeep(load("single_point_pid_sine.toml", sets));
  const auto rpi = runKeep(load("single_point_robustpi_sine.toml", sets));
  ASSERT_EQ(pid.status, RunStatus::ok);
  ASSERT_EQ(rpi.status, RunStatus::ok);
  EXPECT_EQ(contactsInWindow(pid), 0);
  EXPECT_EQ(contactsInWindow(rpi), 0);
  // Before the step (no eddy loss): both at the target.
  const auto before = [](const RunResult& r) {
    const auto& t = column(r, "t");
    const auto& g = column(r, "gap");
    double s = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < t.size(); ++i)
      if (t[i] >= 2.5 && t[i] < 3.0) s += g[i], ++n;
    return s / n - 0.010;
  };
  EXPECT_LT(std::abs(before(pid)), 0.01e-3);
  EXPECT_LT(std::abs(before(rpi)), 0.01e-3);
  // After: PIDSAT's standing error = step / (kP dF/dI + dF/ddelta) (loop stiffness).
  const auto sc = load("single_point_pid_sine.toml", sets);
  const magnet::LevitationForce f(sc.force);
  const double i0 = f.equilibriumCurrent(0.010, 750.0 * 9.81 / 2.0);
  const double h = 1e-6;
  const double dfdi = 2.0 * (f.force(0.010, i0 + 1e-3, 1.0) - f.force(0.010, i0 - 1e-3, 1.0)) / 2e-3;
  const double dfdd = 2.0 * (f.force(0.010 + h, i0, 1.0) - f.force(0.010 - h, i0, 1.0)) / (2 * h);
  const double expected = step / (6000.0 * dfdi + dfdd);
  const double e_pid = meanFrom(pid, "gap", 5.0) - 0.010;
  EXPECT_GT(e_pid, 0.0) << "a downward load opens the gap";
  EXPECT_NEAR(e_pid, expected, 0.2 * expected);
  EXPECT_LT(std::abs(meanFrom(rpi, "gap", 5.0) - 0.010), 0.01e-3)
      << "RobustPI's integral returns the gap to the target";
}

TEST(SinglePointRun, SameScenarioGivesBitIdenticalResults) {
  const auto sc = load("single_point_robustpi_sine.toml",
                       {"sim.duration=2.5", "sim.metrics_from=2", "output.columns=all"});
  auto a = runKeep(sc);
  auto b = runKeep(sc);
  a.report["run"].erase("wall_time_s");
  b.report["run"].erase("wall_time_s");
  EXPECT_EQ(a.report.dump(), b.report.dump());
  ASSERT_EQ(a.columns, b.columns);
  ASSERT_EQ(a.series.size(), b.series.size());
  for (std::size_t c = 0; c < a.series.size(); ++c) {
    ASSERT_EQ(a.series[c].size(), b.series[c].size());
    EXPECT_EQ(std::memcmp(a.series[c].data(), b.series[c].data(),
                          a.series[c].size() * sizeof(double)),
              0)
        << a.columns[c];
  }
  EXPECT_EQ(a.series[0].size(), 2501u);
}

}  // namespace
}  // namespace maglev::sim
