// The coil actuator (SPEC 9) and the chain loop that composes it (sim/chain.h): with every Part
// II model ideal the chain gives the ideal loop's bits; the circuit's steady state U = R_u I;
// the PI current loop's designed first-order response; the chopper's limit on dI/dt; the diodes
// (no negative current); the energy balance with the classic force law; voltage-mode user laws.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "maglev/actuator/coil.h"
#include "maglev/io/config.h"
#include "maglev/sim/run.h"
#include "support/test_support.h"

namespace maglev {
namespace {

using sim::RunOptions;
using sim::RunResult;
using sim::runScenario;

Scenario load(const std::string& rel, const std::vector<std::string>& sets) {
  return loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/" + rel, sets);
}

const std::vector<double>& column(const RunResult& r, const std::string& name) {
  const auto it = std::find(r.columns.begin(), r.columns.end(), name);
  if (it == r.columns.end()) throw std::runtime_error("no column " + name);
  return r.series[static_cast<std::size_t>(it - r.columns.begin())];
}

RunResult run(const Scenario& sc, control::ControlLaw law = {}, bool force_chain = false) {
  RunOptions opt;
  opt.keep_series = true;
  opt.force_chain = force_chain;
  if (law) opt.custom_controller = [&](int) { return law; };
  return runScenario(sc, opt);
}

// A magnet held at the target gap: 10^6 kg without gravity moves < 0.1 % of the gap in 50 ms,
// so the circuit sees a fixed gap (L_u(10 mm) = 0.2419 H) and no motion EMF to speak of.
const std::vector<std::string> kHeldMagnet = {
    "single_point.mass=1e6",     "sim.gravity=0",         "sim.initial_gap=0.01",
    "track.irregularity.type=none", "sim.duration=0.05",  "sim.metrics_from=0",
    "output.every=1e-4",         "actuator.type=coil",    "output.columns=all"};

TEST(Chain, IdealComponentsGiveTheIdealLoopsBits) {
  // The chain loop with the ideal actuator and sensors runs the plant's arithmetic in the same
  // order as sim/simulation.h: every recorded value is the same double.
  for (const char* file : {"scenarios/single_point_pid_sine.toml",
                           "scenarios/paper/straight_random_robustpi.toml"}) {
    const Scenario sc = load(file, {"sim.duration=2.5", "output.columns=all"});
    const RunResult a = run(sc), b = run(sc, {}, true);
    ASSERT_EQ(b.report["run"]["loop"], "chain") << file;
    ASSERT_FALSE(a.report["run"].contains("loop")) << file;
    for (std::size_t c = 0; c < a.columns.size(); ++c) {
      const auto& x = a.series[c];
      const auto& y = column(b, a.columns[c]);
      ASSERT_EQ(x.size(), y.size());
      ASSERT_EQ(0, std::memcmp(x.data(), y.data(), x.size() * sizeof(double)))
          << file << ": column " << a.columns[c];
    }
    EXPECT_EQ(a.report["metrics"]["max_e_front_mm"], b.report["metrics"]["max_e_front_mm"]);
    EXPECT_EQ(a.report["events"]["counts"], b.report["events"]["counts"]);
  }
}

TEST(Chain, ExceptionFromAUserLawReachesTheCaller) {
  // The chain loop is compiled in several clones (MAGLEV_TARGET_CLONES): an exception thrown by
  // a user law inside it must reach the caller intact, and no metrics.json is written.
  const test::TempDir tmp;
  for (const char* actuator : {"ideal", "coil"}) {
    Scenario sc = load("scenarios/single_point_pid_sine.toml", {"sim.duration=2.5"});
    sc.actuator.type = actuator;
    RunOptions opt;
    opt.out_dir = (tmp.path() / actuator).string();
    opt.custom_controller = [](int) -> control::ControlLaw {
      return [](const control::Measurement& m) -> double {
        if (m.t > 0.1) throw std::runtime_error("boom at " + std::to_string(m.t));
        return 30.0;
      };
    };
    try {
      runScenario(sc, opt);
      FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("boom at 0.1", 0), 0u) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(tmp.path() / actuator / "metrics.json"));
  }
}

TEST(Coil, DesignIsPoleZeroCancellation) {
  Scenario sc;
  sc.actuator.type = "coil";
  const auto c = actuator::circuitOf(sc);
  const auto d = actuator::designLoop(sc, 2);
  const double two_pi = 2.0 * 3.14159265358979323846;
  // L(10 mm) = 2k / delta = 0.1099 H per coil (SPEC 9), plus L_s = 0.011 H, two coils.
  EXPECT_NEAR(c.coilInductance(0.010), 0.1099 + 0.011, 1e-4);
  EXPECT_NEAR(c.coilInductance(0.020), 0.0550 + 0.011, 1e-4);
  EXPECT_DOUBLE_EQ(d.inductance, 2.0 * c.coilInductance(0.010));
  EXPECT_DOUBLE_EQ(d.kp, two_pi * 300.0 * d.inductance);
  EXPECT_DOUBLE_EQ(d.ki, two_pi * 300.0 * 1.0);
  // The non-cancelled discrete pole is 1 - omega_c T_s to 0.1 %.
  EXPECT_NEAR(d.pole, 1.0 - two_pi * 300.0 * 1e-4, 1e-3);
  EXPECT_NEAR(d.time_constant, -1e-4 / std::log(d.pole), 1e-15);
  // P only: the gain given, K_i = 0, the static gain K_p / (K_p + R).
  sc.actuator.current_loop = "p";
  sc.actuator.loop_kp = 100.0;
  const auto p = actuator::designLoop(sc, 2);
  EXPECT_EQ(p.ki, 0.0);
  EXPECT_DOUBLE_EQ(p.static_gain, 100.0 / 101.0);
}

TEST(Coil, CurrentStepFollowsTheDesignedFirstOrderResponse) {
  // 10 A, then a step of 0.5 A at t = 20 ms: small enough that the chopper stays off its limit
  // (K_p 0.5 A = 228 V < 330 V - R I), so the loop is linear.
  const Scenario sc = load("scenarios/single_point_pid_sine.toml", kHeldMagnet);
  const auto design = actuator::designLoop(sc, 2);
  const double t_step = 0.02, i0 = 10.0, di = 0.5;
  const RunResult r = run(sc, [&](const control::Measurement& m) { return m.t < t_step - 1e-9 ? i0 : i0 + di; });
  ASSERT_EQ(r.status, sim::RunStatus::ok);
  const auto& t = column(r, "t");
  const auto& cur = column(r, "current");
  std::size_t k0 = 0;
  while (t[k0] < t_step - 1e-9) ++k0;
  // Before the step: the lift from 0 A at the chopper's limit froze the integral, so 10 A is
  // approached on the PI zero's slow time constant L_u / R_u = 0.24 s (20 mA short at 20 ms,
  // changing by 0.2 mA over the 2 ms measured below: 0.04 % of the step).
  ASSERT_NEAR(cur[k0], i0, 0.03);
  // Where the response crosses 1 - 1/e of the step (linear interpolation between samples).
  const double level = cur[k0] + di * (1.0 - std::exp(-1.0));
  double crossing = -1.0;
  for (std::size_t k = k0; k + 1 < t.size(); ++k)
    if (cur[k] < level && cur[k + 1] >= level) {
      crossing = t[k] + (level - cur[k]) / (cur[k + 1] - cur[k]) * (t[k + 1] - t[k]) - t_step;
      break;
    }
  ASSERT_GT(crossing, 0.0);
  EXPECT_NEAR(crossing / design.time_constant, 1.0, 0.05)
      << "tau " << crossing << " s, designed " << design.time_constant << " s";
  // It settles on the command (the integral removes the static error, slowly: see above).
  EXPECT_NEAR(cur.back(), i0 + di, 0.03);
  const auto& v = column(r, "voltage");
  EXPECT_LT(*std::max_element(v.begin() + static_cast<long>(k0), v.end()), 330.0);
}

TEST(Coil, VoltageLimitCapsTheCurrentRate) {
  // A 20-A step from 10 A: the loop asks for 9 kV, the chopper gives U_dc = 330 V, and
  // dI/dt = (U_dc - R_u I + EMF) / L_u(delta).
  const Scenario sc = load("scenarios/single_point_pid_sine.toml", kHeldMagnet);
  const auto c = actuator::circuitOf(sc);
  const double t_step = 0.02;
  const RunResult r = run(sc, [&](const control::Measurement& m) { return m.t < t_step - 1e-9 ? 10.0 : 30.0; });
  const auto& t = column(r, "t");
  const auto& cur = column(r, "current");
  const auto& gap = column(r, "gap");
  const auto& v = column(r, "voltage");
  std::size_t k = 0;
  while (t[k] < t_step - 1e-9) ++k;
  for (std::size_t j = k; j < k + 5; ++j) {
    ASSERT_EQ(v[j], 330.0);
    const double mid = 0.5 * (cur[j] + cur[j + 1]);
    const double expected = (330.0 - c.resistance * mid) / (2.0 * c.coilInductance(gap[j]));
    const double measured = (cur[j + 1] - cur[j]) / (t[j + 1] - t[j]);
    EXPECT_NEAR(measured / expected, 1.0, 1e-3) << "at t = " << t[j];
  }
  EXPECT_GT(r.report["metrics"]["units"]["unit"]["time_at_voltage_limit"].get<double>(), 0.0);
}

TEST(Coil, DiodesKeepTheCurrentAtOrAboveZero) {
  // Voltage mode: +100 V, then -330 V (the chopper's lower limit) from 20 ms: the current falls
  // to 0 and stays there; it never reverses. Then +100 V again from 45 ms: it rises at once from
  // 0 (a current state that had gone negative would first have to climb back).
  Scenario sc = load("scenarios/single_point_pid_sine.toml", kHeldMagnet);
  sc.actuator.type = "voltage";
  const auto c = actuator::circuitOf(sc);
  const RunResult r = run(sc, [](const control::Measurement& m) {
    return m.t < 0.02 - 1e-9 ? 100.0 : (m.t < 0.045 - 1e-9 ? -1000.0 : 100.0);
  });
  ASSERT_EQ(r.status, sim::RunStatus::ok);
  const auto& t = column(r, "t");
  const auto& cur = column(r, "current");
  const auto& v = column(r, "voltage");
  EXPECT_GT(*std::max_element(cur.begin(), cur.end()), 5.0);
  EXPECT_EQ(*std::min_element(cur.begin(), cur.end()), 0.0);
  std::size_t k = 0;
  while (t[k] < 0.045 - 1e-9) ++k;
  EXPECT_EQ(cur[k], 0.0);
  EXPECT_EQ(v[k - 1], -330.0);  // clamped by the chopper
  EXPECT_NEAR(cur[k + 1] / (100.0 * 1e-4 / (2.0 * c.coilInductance(0.01))), 1.0, 0.01);
  // Voltage-mode units are listed as custom units; their current is a state.
  EXPECT_EQ(r.report["metrics"]["controller"]["custom_units"][0], "unit");
}

TEST(Coil, VoltageModeLawSetsTheCircuitsRate) {
  // A constant 50 V from 0 A: dI/dt(0) = 50 / L_u(10 mm); the current tends to U / R_u.
  Scenario sc = load("scenarios/single_point_pid_sine.toml", kHeldMagnet);
  sc.actuator.type = "voltage";
  const auto c = actuator::circuitOf(sc);
  std::vector<control::Measurement> seen;
  const RunResult r = run(sc, [&](const control::Measurement& m) {
    seen.push_back(m);
    return 50.0;
  });
  const auto& cur = column(r, "current");
  EXPECT_NEAR(cur[1] / 1e-4, 50.0 / (2.0 * c.coilInductance(0.01)), 0.05);
  // The law sees the measured current (ideal sensors: the state) and the acceleration.
  ASSERT_GT(seen.size(), 10u);
  EXPECT_EQ(seen[0].current, 0.0);
  EXPECT_NEAR(seen[10].current, cur[10], 1e-12);
  EXPECT_EQ(seen[0].accel, 0.0);  // no force at 0 A, no gravity
  EXPECT_GT(seen[10].accel, -1e-2);
  EXPECT_LT(seen[10].accel, 0.0);  // pulled up (z down)
}

TEST(Coil, SteadyStateVoltageIsResistanceTimesCurrent) {
  // Levitated on a flat track with PIDSAT behind the PI loop: U = R_u I (+ the EMF of a magnet
  // at rest, 0).
  const Scenario sc = load("scenarios/single_point_pid_sine.toml",
                           {"actuator.type=coil", "track.irregularity.type=none", "eddy.coils=none",
                            "sim.duration=2",
                            "sim.metrics_from=1.5", "output.columns=all"});
  const RunResult r = run(sc);
  const auto& cur = column(r, "current");
  const auto& v = column(r, "voltage");
  const auto& rate = column(r, "gap_rate");
  ASSERT_LT(std::abs(rate.back()), 1e-7);
  EXPECT_NEAR(cur.back(), 28.38, 0.05);
  EXPECT_NEAR(v.back() / (sc.actuator.resistance * cur.back()), 1.0, 1e-4);
  EXPECT_NEAR(r.report["metrics"]["units"]["unit"]["power_mean"].get<double>(),
              sc.actuator.resistance * cur.back() * cur.back(), 0.5);
}

TEST(Coil, EnergyBalanceClosesWithTheClassicForceLaw) {
  // int U I dt = int R I^2 dt + change of sum L I^2 / 2 + work of the magnetic forces: exact for
  // the classic law (the force is the co-energy's gradient), here to RK4's accuracy on a sine
  // track faded in smoothly (a track whose rate jumps leaves an O(dt) residual from that step).
  const Scenario sc = load("scenarios/single_point_pid_sine.toml",
                           {"actuator.type=coil", "force.model=classic", "sim.duration=3",
                            "track.irregularity.onset_length=10"});
  const RunResult r = run(sc);
  const auto& e = r.report["metrics"]["energy"];
  EXPECT_GT(e["electrical_J"].get<double>(), 1000.0);
  EXPECT_GT(e["mechanical_J"].get<double>(), 10.0);
  EXPECT_LT(std::abs(e["balance_residual_relative"].get<double>()), 1e-6) << e.dump();
  // With the saturation fit the force is not the co-energy's gradient: the balance does not
  // close (docs/model.md states the approximation).
  Scenario sat = sc;
  sat.force.model = "saturation";
  const RunResult s = run(sat);
  EXPECT_GT(std::abs(s.report["metrics"]["energy"]["balance_residual_relative"].get<double>()), 1e-4);
}

TEST(Coil, BadSetupsAreErrorsBeforeAnyRun) {
  // voltage mode needs a user law; the P loop needs its gain.
  Scenario sc = load("scenarios/single_point_pid_sine.toml", {"actuator.type=voltage"});
  EXPECT_THROW(run(sc), std::invalid_argument);
  try {
    load("scenarios/single_point_pid_sine.toml", {"actuator.type=coil", "actuator.current_loop=p"});
    FAIL() << "no error for the P loop without a gain";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key, "actuator.current_loop");
    EXPECT_NE(std::string(e.what()).find("actuator.loop_kp"), std::string::npos) << e.what();
  }
}

TEST(Coil, PLoopLeavesItsStaticError) {
  // P only ("voltage control"), K_p = 100 V/A: I = K_p / (K_p + R_u) I_cmd at a fixed gap
  // (5 A: the magnet, pulled by 280 N, moves 1.4 um in the 50 ms and its EMF is 1.5 mV).
  const Scenario sc = load("scenarios/single_point_pid_sine.toml", [] {
    auto s = kHeldMagnet;
    s.push_back("actuator.current_loop=p");
    s.push_back("actuator.loop_kp=100");
    return s;
  }());
  const RunResult r = run(sc, [](const control::Measurement&) { return 5.0; });
  EXPECT_NEAR(column(r, "current").back(), 5.0 * 100.0 / 101.0, 1e-4);
  EXPECT_NEAR(column(r, "current").back(), 5.0 * 100.0 / 101.0, 1e-4);
}

}  // namespace
}  // namespace maglev
