// Loads and faults (SPEC 11): time functions and CSV tables, the payload's mass matrix, a
// payload step's new equilibrium against the static calculation, the payload-aware
// feedforward, and the faults: their effects, their events, and bad [[fault]] entries.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "maglev/actuator/coil.h"
#include "maglev/io/config.h"
#include "maglev/load/loads.h"
#include "maglev/load/time_function.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/vehicle.h"
#include "maglev/sim/run.h"
#include "maglev/track/track.h"
#include "support/test_support.h"

namespace maglev {
namespace {

using sim::RunResult;

std::string source(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }

const std::vector<double>& column(const RunResult& r, const std::string& name) {
  const auto it = std::find(r.columns.begin(), r.columns.end(), name);
  if (it == r.columns.end()) throw std::runtime_error("no column " + name);
  return r.series[static_cast<std::size_t>(it - r.columns.begin())];
}

RunResult run(const Scenario& sc, control::ControlLaw law = {}) {
  sim::RunOptions opt;
  opt.keep_series = true;
  if (law) opt.custom_controller = [&](int) { return law; };
  return sim::runScenario(sc, opt);
}

/// The value of `col` at time t (rows at output.every).
double at(const RunResult& r, const std::string& col, double t) {
  const auto& ts = column(r, "t");
  const auto k = std::lower_bound(ts.begin(), ts.end(), t - 1e-9) - ts.begin();
  return column(r, col)[static_cast<std::size_t>(k)];
}

// ---- time functions ----

TEST(TimeFunction, ShapesAsSpecified) {
  auto make = [](const std::string& type) {
    TimeFunctionParams p;
    p.type = type, p.amplitude = 100.0, p.time = 1.0, p.duration = 2.0, p.period = 4.0;
    return load::TimeFunction(p, "load.force");
  };
  const auto step = make("step"), ramp = make("ramp"), sine = make("sine"), gust = make("gust");
  EXPECT_EQ(step.at(0.999), 0.0);
  EXPECT_EQ(step.at(1.0), 100.0);
  EXPECT_EQ(ramp.at(1.0), 0.0);
  EXPECT_DOUBLE_EQ(ramp.at(1.5), 25.0);
  EXPECT_EQ(ramp.at(3.5), 100.0);
  EXPECT_EQ(sine.at(0.5), 0.0);
  EXPECT_NEAR(sine.at(2.0), 100.0, 1e-12);  // a quarter period after t_0
  EXPECT_EQ(gust.at(0.9), 0.0);
  EXPECT_NEAR(gust.at(2.0), 100.0, 1e-12);  // mid-gust: the peak
  EXPECT_NEAR(gust.at(1.5), 50.0, 1e-12);
  EXPECT_EQ(gust.at(3.1), 0.0);
  EXPECT_FALSE(make("none").active());
}

TEST(TimeFunction, CsvTableIsInterpolatedLinearly) {
  const test::TempDir tmp;
  TimeFunctionParams p;
  p.type = "table";
  p.table = tmp.write("force.csv", "t,force\n0.5,0\n1.0,200\n2.0,-100\n");
  const load::TimeFunction f(p, "load.force");
  EXPECT_EQ(f.at(0.0), 0.0);     // before the first row: its value
  EXPECT_EQ(f.at(0.5), 0.0);
  EXPECT_DOUBLE_EQ(f.at(0.75), 100.0);
  EXPECT_EQ(f.at(1.0), 200.0);
  EXPECT_DOUBLE_EQ(f.at(1.25), 125.0);
  EXPECT_DOUBLE_EQ(f.at(1.9), -70.0);
  EXPECT_EQ(f.at(5.0), -100.0);  // after the last: its value
  // Bad tables name the key.
  for (const char* bad : {"t,v\n1,0\n0.5,1\n", "t,v,w\n0,1,2\n", "t,v\n"}) {
    p.table = tmp.write("bad.csv", bad);
    try {
      load::TimeFunction g(p, "load.force");
      FAIL() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("load.force.table"), std::string::npos) << e.what();
    }
  }
  p.table = (tmp.path() / "missing.csv").string();
  EXPECT_THROW(load::TimeFunction(p, "load.force"), std::invalid_argument);
}

TEST(TimeFunction, TableInAScenarioIsRelativeToItsFile) {
  const test::TempDir tmp;
  tmp.write("gust.csv", "t,N\n0,0\n1,1000\n");
  const std::string file = tmp.write(
      "sc.toml", "[load.force]\ntype = \"table\"\ntable = \"gust.csv\"\n");
  const Scenario sc = loadScenario(file);
  EXPECT_EQ(sc.load.force.table, (tmp.path() / "gust.csv").string());
}

// ---- payload ----

TEST(Payload, MassMatrixIsTheRigidPointMass) {
  // With no other force, the loaded body's accelerations solve (M_0 + m J J^T) a = m g J + Q.
  Scenario sc;
  sc.sim.plant = "vehicle";
  sc.load.payload_mass = 5000.0, sc.load.payload_x = 3.5, sc.load.payload_y = 0.4;
  sc.load.pitch_moment.type = "step", sc.load.pitch_moment.amplitude = 2e4;
  sc.load.roll_moment.type = "step", sc.load.roll_moment.amplitude = -7e3;
  sc.load.force.type = "step", sc.load.force.amplitude = 1e3;
  const magnet::LevitationForce force(sc.force);
  const track::Track trk(sc.track, -20.0, 20.0);
  const plant::Vehicle veh(sc, force, trk);
  const load::Loads<plant::Vehicle> loads(sc, veh);
  std::array<double, plant::Vehicle::kStates> dx{};
  loads.apply(1.0, dx.data());
  Eigen::Matrix3d m = Eigen::Vector3d(16770.0, 19700.0, 350000.0).asDiagonal();
  const Eigen::Vector3d j(1.0, 0.4, -3.5);
  m += 5000.0 * j * j.transpose();
  const Eigen::Vector3d q = 5000.0 * 9.81 * j + Eigen::Vector3d(1e3, -7e3, 2e4);
  const Eigen::Vector3d a = m.lu().solve(q);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(dx[plant::Vehicle::kDof + i], a[i], 1e-12 * a.norm()) << i;
}

TEST(Payload, StepMovesTheSinglePointToTheStaticEquilibrium) {
  // PIDSAT without integral on a flat track: after a 150-kg payload the magnet settles where
  // 2 F(delta_0 + e, I_ff + kP e) = (m + m_p) g.
  const Scenario sc = loadScenario(source("scenarios/single_point_pid_sine.toml"),
                                   {"track.irregularity.type=none", "eddy.coils=none",
                                    "controller.pidsat.ki=0", "sim.duration=3", "sim.metrics_from=2",
                                    "load.payload_mass=150", "load.payload_time=1", "load.payload_ramp=0.2",
                                    "output.columns=gap,current"});
  const RunResult r = run(sc);
  ASSERT_EQ(r.status, sim::RunStatus::ok);
  const magnet::LevitationForce f(sc.force);
  const double ff = f.equilibriumCurrent(0.010, 750.0 * 9.81 / 2.0, 1.0), kp = 6000.0;
  const double load = (750.0 + 150.0) * 9.81;
  double lo = 0.0, hi = 0.005;  // e > 0: the heavier magnet hangs lower
  for (int i = 0; i < 200; ++i) {
    const double e = 0.5 * (lo + hi);
    (2.0 * f.force(0.010 + e, ff + kp * e, 1.0) < load ? lo : hi) = e;
  }
  const double e = 0.5 * (lo + hi);
  EXPECT_GT(e, 1e-4);
  EXPECT_NEAR(column(r, "gap").back(), 0.010 + e, 1e-9);
  EXPECT_NEAR(column(r, "current").back(), ff + kp * e, 1e-5);
  // Before the payload: the nominal equilibrium.
  EXPECT_NEAR(at(r, "gap", 0.99), 0.010, 1e-8);
}

TEST(Payload, FeedforwardToldThePayloadLeavesNoStandingError) {
  // Front-heavy payload on the vehicle from t = 0, PIDSAT without integral: with the
  // feedforward told each unit's static share (rigid body on 20 springs) every unit settles at
  // the target gap; with the nominal feedforward they do not.
  std::vector<std::string> sets = {"track.irregularity.type=none", "eddy.coils=none",
                                   "controller.pidsat.ki=0", "sim.duration=3", "sim.metrics_from=2.5",
                                   "load.payload_mass=1500", "load.payload_x=3.5", "load.payload_y=0.4",
                                   "output.columns=gap_*"};
  const Scenario nominal = loadScenario(source("scenarios/paper/straight_sine_pidsat.toml"), sets);
  sets.push_back("load.feedforward_payload=true");
  const Scenario told = loadScenario(source("scenarios/paper/straight_sine_pidsat.toml"), sets);
  const RunResult a = run(nominal), b = run(told);
  double worst_nominal = 0.0, worst_told = 0.0;
  for (const auto& u : unitNamesOf(told)) {
    worst_nominal = std::max(worst_nominal, std::abs(column(a, "gap_" + u).back() - 0.010));
    worst_told = std::max(worst_told, std::abs(column(b, "gap_" + u).back() - 0.010));
  }
  // (What is left after 3 s is the body's lightly damped bounce on its springs.)
  EXPECT_GT(worst_nominal, 1e-4);
  EXPECT_LT(worst_told, 1e-6) << "nominal feedforward leaves " << worst_nominal;
}

TEST(ExternalForce, LoadForceStepMatchesTheSinglePointsStepKeys) {
  // load.force (composed by the chain) and single_point.external_force (inside the plant) are
  // the same force.
  const std::vector<std::string> base = {"sim.duration=4", "output.columns=gap,current"};
  auto with = [&](std::vector<std::string> extra) {
    auto s = base;
    s.insert(s.end(), extra.begin(), extra.end());
    return run(loadScenario(source("scenarios/single_point_pid_sine.toml"), s));
  };
  const RunResult a = with({"single_point.external_force=step", "single_point.step_time=3",
                            "single_point.step_force=500"});
  const RunResult b = with({"load.force.type=step", "load.force.time=3", "load.force.amplitude=500"});
  const auto& ga = column(a, "gap");
  const auto& gb = column(b, "gap");
  double worst = 0.0;
  for (std::size_t i = 0; i < ga.size(); ++i) worst = std::max(worst, std::abs(ga[i] - gb[i]));
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(std::abs(ga.back() - at(a, "gap", 2.99)), 1e-5);  // the step moved it
}

// ---- faults ----

const std::vector<std::string> kHeldMagnet = {
    "single_point.mass=1e6",     "sim.gravity=0",        "sim.initial_gap=0.01",
    "track.irregularity.type=none", "sim.duration=0.08", "sim.metrics_from=0",
    "output.every=1e-4",         "actuator.type=coil",   "output.columns=current,voltage"};

TEST(Faults, AmplifierOffTakesTheCurrentToZeroOnTheCircuitsTime) {
  // 30 A at a held 10-mm gap, then the chopper at -U_dc: L dI/dt = -U_dc - R I reaches 0 after
  // (L/R) ln(1 + R I_0 / U_dc) = 21.0 ms with L = L_u(10 mm) = 0.2419 H.
  auto sets = kHeldMagnet;
  sets.push_back("fault=[{kind=\"amplifier_off\", unit=\"unit\", time=0.04}]");
  const Scenario sc = loadScenario(source("scenarios/single_point_pid_sine.toml"), sets);
  const RunResult r = run(sc, [](const control::Measurement&) { return 30.0; });
  const auto& t = column(r, "t");
  const auto& cur = column(r, "current");
  ASSERT_NEAR(at(r, "current", 0.04), 30.0, 0.2);  // the PI integral's slow tail (coil_test.cc)
  std::size_t k = 0;
  while (t[k] < 0.04 - 1e-9) ++k;
  while (cur[k] > 0.0) ++k;
  const auto c = actuator::circuitOf(sc);
  const double l = 2.0 * c.coilInductance(0.010), i0 = at(r, "current", 0.04);
  const double expected = l / c.resistance * std::log(1.0 + c.resistance * i0 / c.dc_voltage);
  std::printf("  amplifier_off: 0 A after %.5f s, (L/R) ln(1 + R I0/U_dc) = %.5f s\n", t[k] - 0.04, expected);
  EXPECT_NEAR((t[k] - 0.04) / expected, 1.0, 0.01) << t[k] - 0.04 << " s vs " << expected;
  EXPECT_EQ(cur.back(), 0.0);
  EXPECT_EQ(column(r, "voltage").back(), -330.0);
  // The ideal actuator: 0 A from the fault's first sample.
  Scenario ideal = sc;
  ideal.actuator.type = "ideal";
  ideal.output.columns = {"current"};
  const RunResult q = run(ideal, [](const control::Measurement&) { return 30.0; });
  EXPECT_EQ(at(q, "current", 0.0399), 30.0);
  EXPECT_EQ(at(q, "current", 0.04), 0.0);
}

TEST(Faults, EachKindActsAndIsAnEventAtItsTimeAndPlace) {
  const std::string faults =
      "fault=[{kind=\"amplifier_off\", unit=\"3L_front\", time=0.6},"
      "{kind=\"current_stuck\", unit=\"3R_rear\", time=0.65},"
      "{kind=\"sensor_stuck\", unit=\"2L_front\", time=0.7},"
      "{kind=\"sensor_bias\", unit=\"2R_front\", time=0.75, value=0.001},"
      "{kind=\"sensor_dropout\", unit=\"4L_rear\", time=0.8, duration=0.05},"
      "{kind=\"sensor_noise\", unit=\"4R_front\", time=0.85, value=10},"
      "{kind=\"accelerometer_off\", unit=\"5L_front\", time=0.9}]";
  const Scenario sc = loadScenario(
      source("scenarios/paper/straight_sine_pidsat.toml"),
      {"sim.duration=1", "sim.metrics_from=0.5", "actuator.type=coil", "sensor.type=real",
       "sensor.rate=observer", faults, "output.columns=all"});
  const RunResult r = run(sc);
  const auto& ev = r.report["events"]["faults"];
  ASSERT_EQ(ev.size(), 7u);
  const char* kinds[] = {"amplifier_off", "current_stuck", "sensor_stuck", "sensor_bias",
                         "sensor_dropout", "sensor_noise", "accelerometer_off"};
  const char* places[] = {"3L_front", "3R_rear", "2L_front", "2R_front", "4L_rear", "4R_front", "5L_front"};
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(ev[i]["kind"], kinds[i]);
    EXPECT_EQ(ev[i]["place"], places[i]);
    EXPECT_NEAR(ev[i]["time"].get<double>(), 0.6 + 0.05 * i, 1e-12);
  }
  EXPECT_NEAR(ev[4]["duration"].get<double>(), 0.05, 1e-12);
  // Their effects.
  EXPECT_EQ(at(r, "voltage_3L_front", 0.61), -330.0);
  EXPECT_EQ(at(r, "current_3R_rear", 0.7), at(r, "current_3R_rear", 0.95));
  EXPECT_EQ(at(r, "gap_meas_2L_front", 0.75), at(r, "gap_meas_2L_front", 0.95));
  EXPECT_EQ(at(r, "gap_meas_4L_rear", 0.82), 0.0);
  EXPECT_NE(at(r, "gap_meas_4L_rear", 0.86), 0.0);
  EXPECT_EQ(at(r, "accel_meas_5L_front", 0.95), 0.0);
  EXPECT_NE(at(r, "accel_meas_5L_front", 0.85), 0.0);
  // The bias: the measured minus the true gap moves by 1 mm (to the sensor's noise and step).
  auto offset = [&](double t) { return at(r, "gap_meas_2R_front", t) - at(r, "gap_2R_front", t); };
  EXPECT_NEAR(offset(0.95) - offset(0.7), 0.001, 2e-4);
}

TEST(Faults, BadEntriesExitTwoNamingTheKeyAndWriteNothing) {
  const test::TempDir tmp;
  const std::string base = test::slurp(source("scenarios/single_point_pid_sine.toml"));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"[[fault]]\nkind = \"amplifier_of\"\nunit = \"unit\"\ntime = 1.0\n", "fault[1].kind"},
      {"[[fault]]\nkind = \"amplifier_off\"\nunit = \"1L_front\"\ntime = 1.0\n", "fault[1].unit"},
      {"[[fault]]\nkind = \"amplifier_off\"\nunit = \"unit\"\ntime = -1.0\n", "fault[1].time"},
      {"[[fault]]\nkind = \"amplifier_off\"\nunit = \"unit\"\n", "fault[1].time"},
      {"[[fault]]\nkind = \"sensor_noise\"\nunit = \"unit\"\ntime = 1.0\n", "fault[1].value"},
      {"[[fault]]\nkind = \"sensor_dropout\"\nunit = \"unit\"\ntime = 1.0\n", "fault[1].duration"},
      {"[[fault]]\nkind = \"sensor_stuck\"\nunit = \"unit\"\ntime = 1.0\n[[fault]]\nkind = "
       "\"sensor_stuck\"\nunit = \"unit\"\ntime = 1.0\nwhen = 2\n",
       "fault[2].when"},
      {"fault = 3\n", "fault"},
  };
  int i = 0;
  for (const auto& [text, key] : cases) {
    // [[fault]] tables after the file's tables; a plain key before its first [table].
    const bool tables = text.rfind("[[", 0) == 0;
    const std::string file = tmp.write("bad" + std::to_string(i) + ".toml",
                                       tables ? base + "\n" + text : text + "\n" + base);
    const auto out = tmp.path() / ("out" + std::to_string(i++));
    const auto res = test::runCommand(test::maglevCommand("run " + test::quote(file) + " --quiet --out " +
                                                          test::quote(out.string())),
                                      tmp.path(), tmp.path() / "o.txt", tmp.path() / "e.txt");
    EXPECT_EQ(res.status, 2) << text;
    const std::string err = test::slurp(tmp.path() / "e.txt");
    EXPECT_NE(err.find("'" + key + "'"), std::string::npos) << err;
    EXPECT_FALSE(std::filesystem::exists(out)) << text;
  }
  // The same through --set.
  const auto res = test::runCommand(
      test::maglevCommand("run " + test::quote(source("scenarios/single_point_pid_sine.toml")) +
                          " --quiet --out " + test::quote((tmp.path() / "setout").string()) +
                          " --set 'fault=[{kind=\"sensor_bias\", unit=\"unit\", time=1}]'"),
      tmp.path(), tmp.path() / "o.txt", tmp.path() / "e.txt");
  EXPECT_EQ(res.status, 2);
  EXPECT_NE(test::slurp(tmp.path() / "e.txt").find("'fault[1].value'"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(tmp.path() / "setout"));
}

TEST(Faults, ListRoundTripsThroughTomlAndJson) {
  Scenario sc;
  applyOverride(sc, "fault=[{kind=\"sensor_bias\", unit=\"unit\", time=1.5, value=2e-4}]");
  ASSERT_EQ(sc.faults.size(), 1u);
  const Scenario back = parseScenario(scenarioToToml(sc), "roundtrip");
  EXPECT_EQ(back.faults, sc.faults);
  EXPECT_EQ(scenarioToJson(sc)["fault"][0]["value"], 2e-4);
  EXPECT_EQ(getValue(sc, "fault")[0]["kind"], "sensor_bias");
  applyOverride(sc, "fault=[]");
  EXPECT_TRUE(sc.faults.empty());
  // The io layer's unit names are the plants'.
  Scenario v;
  v.sim.plant = "vehicle";
  const magnet::LevitationForce f(v.force);
  const track::Track trk(v.track, -20, 20);
  EXPECT_EQ(unitNamesOf(v), plant::Vehicle(v, f, trk).unitNames());
}

}  // namespace
}  // namespace maglev
