// Tests of the 23-DOF vehicle (SPEC 4, paper eqs. 21-27): static equilibrium, symmetry, the
// spring kinematics of eq. (22), the generalised forces of eqs. (21), (24)-(27), the vertical
// curve's levelling, and a finite-difference sanity check of the derivative.

#include "maglev/plant/vehicle.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "maglev/io/config.h"
#include "maglev/magnet/force.h"
#include "maglev/sim/run.h"
#include "maglev/track/track.h"

namespace maglev::plant {
namespace {

using State = Vehicle::State;
using Currents = Vehicle::Currents;

// Table 2-3 geometry, written out by hand (not read from the code under test).
constexpr double kBogieX[5] = {5.8, 2.9, 0.0, -2.9, -5.8};
constexpr double kSpringX[2] = {1.3, -1.3};
constexpr double kCoilX[4] = {1.05, 0.35, -0.35, -1.05};
constexpr double kBy = 0.93;
constexpr double kKz = 6.0e5, kCz = 3.0e3;
constexpr double kMc = 16770.0, kIcx = 19700.0, kIcy = 350000.0, kMm = 1000.0, kImy = 400.0;
constexpr double kG = 9.81;

/// A vehicle scenario on level track, no irregularity, no eddy loss.
Scenario quietScenario() {
  Scenario sc;
  sc.name = "vehicle_test";
  sc.sim.plant = "vehicle";
  sc.sim.duration = 3.0;
  sc.force.model = "saturation+eddy";
  sc.eddy.coils = "none";
  sc.track.irregularity.type = "none";
  sc.track.curve.type = "none";
  sc.vehicle.leveling = "none";
  sc.controller.type = "pidsat";
  return sc;
}

/// Force law, track and vehicle built together (the vehicle refers to the other two).
struct Rig {
  magnet::LevitationForce force;
  track::Track track;
  Vehicle vehicle;
  explicit Rig(const Scenario& sc)
      : force(sc.force),
        track(sc.track, sc.track.speed * (0.0 - sc.track.start_time) - Vehicle::reach(sc),
              sc.track.speed * (sc.sim.duration - sc.track.start_time) + Vehicle::reach(sc)),
        vehicle(sc, force, track) {}
};

Currents uniformCurrents(double i) {
  Currents c;
  c.fill(i);
  return c;
}

/// Column index of `name` in a run result (fails the test when missing).
std::size_t col(const sim::RunResult& r, const std::string& name) {
  const auto it = std::find(r.columns.begin(), r.columns.end(), name);
  EXPECT_NE(it, r.columns.end()) << "no column " << name;
  return static_cast<std::size_t>(it - r.columns.begin());
}

// ---------------------------------------------------------------------------------------------
// Static equilibrium

TEST(VehicleStatic, GeometryIndicesMatchTables) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  for (int j = 0; j < 5; ++j) EXPECT_DOUBLE_EQ(v.bogieX(j), kBogieX[j]) << j;
  for (int i = 0; i < 2; ++i) EXPECT_DOUBLE_EQ(v.springX(i), kSpringX[i]) << i;
  for (int k = 0; k < 4; ++k) EXPECT_DOUBLE_EQ(v.coilX(k), kCoilX[k]) << k;
  EXPECT_DOUBLE_EQ(v.lateral(0), kBy);
  EXPECT_DOUBLE_EQ(v.lateral(1), -kBy);
  EXPECT_EQ(Vehicle::kDof, 23);
  EXPECT_EQ(Vehicle::kStates, 46);
}

TEST(VehicleStatic, StaticLoadAndFeedforwardCurrent) {
  const Rig rig(quietScenario());
  EXPECT_NEAR(rig.vehicle.staticLoadPerCoil(), (16770.0 + 10.0 * 1000.0) * 9.81 / 40.0, 1e-9);
  EXPECT_NEAR(rig.vehicle.staticLoadPerCoil(), 6565.3, 0.05);
  const double ff = rig.vehicle.feedforwardCurrent();
  EXPECT_NEAR(ff, 43.0, 0.1);
  // The feedforward current carries exactly the static load at the target gap.
  EXPECT_NEAR(rig.force.force(0.010, ff, 1.0), rig.vehicle.staticLoadPerCoil(), 1e-7);
}

TEST(VehicleStatic, AtRestAtTargetGapEveryAccelerationIsZero) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  const State x{};
  State dx{};
  Vehicle::Workspace ws;
  v.derivative(3.0, x, uniformCurrents(v.feedforwardCurrent()), dx, &ws);
  for (int c = 0; c < Vehicle::kCoils; ++c) {
    EXPECT_NEAR(ws.gap[c], 0.010, 1e-15) << "coil " << c;
    EXPECT_EQ(ws.contact[c], Contact::none) << "coil " << c;
    EXPECT_FALSE(ws.deep_saturation[c]);
    EXPECT_FALSE(ws.out_of_fit[c]);
  }
  for (int i = 0; i < Vehicle::kDof; ++i) {
    EXPECT_EQ(dx[i], 0.0) << "rate " << i;
    EXPECT_LT(std::abs(dx[Vehicle::kDof + i]), 1e-9) << "acceleration " << i;
  }
  // The springs sit at their static preload: zero deflection.
  std::array<double, Vehicle::kSprings> d, r;
  v.springDeflections(3.0, x, d, r);
  for (int s = 0; s < Vehicle::kSprings; ++s) {
    EXPECT_EQ(d[s], 0.0);
    EXPECT_EQ(r[s], 0.0);
  }
}

TEST(VehicleStatic, InitialStateSitsOnTheSkids) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  const State x = v.initialState();
  EXPECT_NEAR(x[Vehicle::kBodyZ], 0.010, 1e-15);
  for (int m = 0; m < Vehicle::kModules; ++m) {
    EXPECT_NEAR(x[Vehicle::moduleZ(m)], 0.010, 1e-15);
    EXPECT_EQ(x[Vehicle::modulePitch(m)], 0.0);
  }
  State dx{};
  Vehicle::Workspace ws;
  v.derivative(0.0, x, uniformCurrents(0.0), dx, &ws);
  for (int c = 0; c < Vehicle::kCoils; ++c) EXPECT_NEAR(ws.gap[c], 0.020, 1e-15);
  // Exactly at the skid gap the penalty contact is not yet compressed: the body is held by
  // its springs' preload, the unpowered modules start to settle onto the skids.
  const double preload = kMc * kG / 20.0;
  EXPECT_LT(std::abs(dx[Vehicle::kDof + Vehicle::kBodyZ]), 1e-9);
  for (int m = 0; m < Vehicle::kModules; ++m)
    EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::moduleZ(m)], kG + 2.0 * preload / kMm, 1e-9);
  // Pressed into the skids by the static load (4 coils x 1e8 N/m), each module is at rest.
  State xs = x;
  const double sink = (kMm * kG + 2.0 * preload) / (4.0 * 1.0e8);
  for (int m = 0; m < Vehicle::kModules; ++m) xs[Vehicle::moduleZ(m)] += sink;
  xs[Vehicle::kBodyZ] += sink;
  v.derivative(0.0, xs, uniformCurrents(0.0), dx, &ws);
  for (int c = 0; c < Vehicle::kCoils; ++c) EXPECT_EQ(ws.contact[c], Contact::skid) << c;
  for (int i = 0; i < Vehicle::kDof; ++i) EXPECT_LT(std::abs(dx[Vehicle::kDof + i]), 1e-6) << i;
}

TEST(VehicleStatic, ClosedLoopPidSatSettlesAtTargetGapAndFeedforward) {
  Scenario sc = quietScenario();
  sc.sim.duration = 3.0;
  sc.sim.metrics_from = 2.5;
  sc.output.every = 1e-2;
  sc.output.columns = {"gap_*", "current_*"};
  validateScenario(sc, "test");
  sim::RunOptions opt;
  opt.keep_series = true;
  const auto r = sim::runScenario(sc, opt);
  ASSERT_EQ(r.status, sim::RunStatus::ok);
  const Rig rig(sc);
  const double ff = rig.vehicle.feedforwardCurrent();
  int gaps = 0, currents = 0;
  for (std::size_t i = 1; i < r.columns.size(); ++i) {
    const std::string& name = r.columns[i];
    const double last = r.series[i].back();
    if (name.rfind("gap_rate_", 0) == 0) {
      EXPECT_LT(std::abs(last), 1e-5) << name;
    } else if (name.rfind("gap_", 0) == 0) {
      EXPECT_NEAR(last, 0.010, 1e-5) << name;
      ++gaps;
    } else if (name.rfind("current_", 0) == 0) {
      EXPECT_NEAR(last, ff, 0.05) << name;
      EXPECT_NEAR(last, 43.0, 0.05) << name;
      ++currents;
    }
  }
  EXPECT_EQ(gaps, Vehicle::kUnits + Vehicle::kCoils);
  EXPECT_EQ(currents, Vehicle::kUnits);
  EXPECT_EQ(r.report["metrics"]["contacts"].get<long long>(), 0);
}

// ---------------------------------------------------------------------------------------------
// Symmetry

TEST(VehicleSymmetry, SameRailsGiveNoRollAndIdenticalSides) {
  Scenario sc = quietScenario();
  sc.eddy.coils = "leading";  // the eddy loss is symmetric left/right too
  sc.track.speed = 40.0;
  sc.track.start_time = 0.8;
  sc.track.irregularity.type = "random";
  sc.track.irregularity.rails = "same";
  sc.track.irregularity.seed = 7;
  sc.sim.duration = 2.0;
  sc.sim.metrics_from = 1.5;
  sc.output.every = 1e-3;
  sc.output.columns = {"body_roll", "module_z_*", "module_pitch_*", "gap_*", "current_*", "z_r_*"};
  validateScenario(sc, "test");
  sim::RunOptions opt;
  opt.keep_series = true;
  const auto r = sim::runScenario(sc, opt);
  ASSERT_EQ(r.status, sim::RunStatus::ok);

  double max_roll = 0.0;
  for (double v : r.series[col(r, "body_roll")]) max_roll = std::max(max_roll, std::abs(v));
  EXPECT_LT(max_roll, 1e-12);

  // Every left column against its right twin, over the whole run.
  int pairs = 0;
  double worst = 0.0, input = 0.0;
  for (std::size_t i = 1; i < r.columns.size(); ++i) {
    const std::string& name = r.columns[i];
    const auto p = name.find("L");
    if (p == std::string::npos || name == "body_roll") continue;
    std::string twin = name;
    twin[p] = 'R';
    const std::size_t k = col(r, twin);
    ASSERT_EQ(r.series[i].size(), r.series[k].size());
    const bool is_current = name.rfind("current_", 0) == 0;
    for (std::size_t n = 0; n < r.series[i].size(); ++n) {
      const double d = std::abs(r.series[i][n] - r.series[k][n]);
      worst = std::max(worst, is_current ? d * 1e-3 : d);  // currents: 1e-9 A allowed
    }
    if (name == "z_r_1L_front")
      for (double z : r.series[i]) input = std::max(input, std::abs(z));
    ++pairs;
  }
  // module z and pitch; unit gaps and rates; coil gaps; currents; rails.
  EXPECT_EQ(pairs, 10 + 2 * 20 / 2 + 40 / 2 + 20 / 2 + 20 / 2);
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(input, 1e-4);  // the track input is really there (faded in from t = 0.8 s)
}

TEST(VehicleSymmetry, IndependentRailsDifferAndSensorsAverageTheirCoils) {
  Scenario sc = quietScenario();
  sc.track.speed = 40.0;
  sc.track.irregularity.type = "random";
  sc.track.irregularity.rails = "independent";
  const Rig rig(sc);
  const Vehicle& v = rig.vehicle;
  State x{};
  x[Vehicle::moduleZ(0)] = 1e-4;
  x[Vehicle::modulePitch(0)] = 2e-4;
  x[Vehicle::kDof + Vehicle::moduleZ(0)] = 0.01;
  const double t = 1.7;  // reference point at s = 28 m, past the onset
  State dx{};
  Vehicle::Workspace ws;
  v.derivative(t, x, uniformCurrents(v.feedforwardCurrent()), dx, &ws);
  double diff = 0.0;
  for (int j = 0; j < 5; ++j)
    for (int k = 0; k < 4; ++k) {
      const int cl = 4 * Vehicle::module(j, 0) + k, cr = 4 * Vehicle::module(j, 1) + k;
      double zl, dl, zr, dr;
      // The coil offset first, as the vehicle sums it (RailProbe: pos + offset).
      const double s = rig.track.position(t) + (kBogieX[j] + kCoilX[k]);
      rig.track.rail(0, s, zl, dl);
      rig.track.rail(1, s, zr, dr);
      EXPECT_EQ(ws.rail[cl], zl);
      EXPECT_EQ(ws.rail[cr], zr);
      diff = std::max(diff, std::abs(zl - zr));
    }
  EXPECT_GT(diff, 1e-4);
  // Each unit's sensor is the mean of its two coils' gaps and rates.
  std::array<control::Measurement, Vehicle::kUnits> meas;
  v.sense(t, x, meas);
  for (int u = 0; u < Vehicle::kUnits; ++u) {
    EXPECT_EQ(meas[u].t, t);
    EXPECT_NEAR(meas[u].gap, 0.5 * (ws.gap[2 * u] + ws.gap[2 * u + 1]), 1e-16) << u;
    EXPECT_NEAR(meas[u].gap_rate, 0.5 * (ws.gap_rate[2 * u] + ws.gap_rate[2 * u + 1]), 1e-16) << u;
  }
  // Unit 0 (coils 1+2 of module 1L at e = 1.05, 0.35 m): gap = 10 mm + z_m - 0.7 theta - rail.
  EXPECT_NEAR(meas[0].gap, 0.010 + 1e-4 - 0.7 * 2e-4 - 0.5 * (ws.rail[0] + ws.rail[1]), 1e-15);
}

TEST(VehicleSymmetry, UniformInputWithoutEddyGivesNoPitch) {
  // Level track, no irregularity, eddy off: every coil sees the same input (the lift-off from
  // 20 mm); nothing may pitch, neither the body nor any module.
  Scenario sc = quietScenario();
  sc.sim.duration = 2.0;
  sc.sim.metrics_from = 1.5;
  sc.output.every = 1e-3;
  sc.output.columns = {"body_pitch", "body_z", "module_pitch_*", "module_z_1L"};
  validateScenario(sc, "test");
  sim::RunOptions opt;
  opt.keep_series = true;
  const auto r = sim::runScenario(sc, opt);
  ASSERT_EQ(r.status, sim::RunStatus::ok);
  double worst = 0.0;
  for (std::size_t i = 1; i < r.columns.size(); ++i) {
    if (r.columns[i].find("pitch") == std::string::npos) continue;
    for (double v : r.series[i]) worst = std::max(worst, std::abs(v));
  }
  EXPECT_LT(worst, 1e-12);
  // The vehicle did lift off (the check is not vacuous).
  const auto& z = r.series[col(r, "module_z_1L")];
  EXPECT_NEAR(z.front(), 0.010, 1e-12);
  EXPECT_LT(std::abs(z.back()), 1e-4);
}

TEST(VehicleSymmetry, LeadingCoilEddyLossPitchesOnlyTheFrontModules) {
  Scenario sc = quietScenario();
  sc.eddy.coils = "leading";
  sc.track.speed = 40.0;
  const Rig rig(sc);
  const Vehicle& v = rig.vehicle;
  EXPECT_NEAR(v.leadEddyFactor(), 0.80, 0.01);
  State dx{};
  v.derivative(3.0, State{}, uniformCurrents(v.feedforwardCurrent()), dx, nullptr);
  const double f = rig.force.force(0.010, v.feedforwardCurrent(), 1.0);
  const double lost = f * (1.0 - v.leadEddyFactor());
  for (int m = 0; m < Vehicle::kModules; ++m) {
    const double az = dx[Vehicle::kDof + Vehicle::moduleZ(m)];
    const double ap = dx[Vehicle::kDof + Vehicle::modulePitch(m)];
    if (m < 2) {
      // The front coil (e = +1.05 m) lifts less: the module drops (z down) and its front
      // goes down, i.e. theta < 0 (a point at +x moves by -x theta).
      EXPECT_NEAR(az, lost / kMm, 1e-9 * lost) << m;
      EXPECT_NEAR(ap, -1.05 * lost / kImy, 1e-9 * lost) << m;
    } else {
      EXPECT_LT(std::abs(az), 1e-9) << m;
      EXPECT_LT(std::abs(ap), 1e-9) << m;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Spring kinematics, eq. (22)-(23)

TEST(VehicleSprings, DeflectionsFollowEquation22) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  State x{};
  const double zc = 0.002, tcx = 0.001, tcy = -0.0005;
  const double zcd = 0.03, tcxd = -0.02, tcyd = 0.01;
  x[Vehicle::kBodyZ] = zc;
  x[Vehicle::kBodyRoll] = tcx;
  x[Vehicle::kBodyPitch] = tcy;
  x[Vehicle::kDof + Vehicle::kBodyZ] = zcd;
  x[Vehicle::kDof + Vehicle::kBodyRoll] = tcxd;
  x[Vehicle::kDof + Vehicle::kBodyPitch] = tcyd;
  // Module 3 = bogie 2, right side; module 8 = bogie 5, left side.
  const int m3 = Vehicle::module(1, 1), m8 = Vehicle::module(4, 0);
  ASSERT_EQ(m3, 3);
  ASSERT_EQ(m8, 8);
  x[Vehicle::moduleZ(m3)] = 0.004;
  x[Vehicle::modulePitch(m3)] = 0.002;
  x[Vehicle::kDof + Vehicle::moduleZ(m3)] = -0.05;
  x[Vehicle::kDof + Vehicle::modulePitch(m3)] = 0.04;
  x[Vehicle::moduleZ(m8)] = -0.003;
  x[Vehicle::modulePitch(m8)] = -0.001;

  std::array<double, Vehicle::kSprings> d, r;
  v.springDeflections(3.0, x, d, r);

  // Module 3 (right: y = -0.93), front spring (b = +1.3) and rear spring (b = -1.3), c = 2.9.
  EXPECT_NEAR(d[2 * m3 + 0], (zc - (2.9 + 1.3) * tcy - 0.93 * tcx) - (0.004 - 1.3 * 0.002), 1e-15);
  EXPECT_NEAR(d[2 * m3 + 1], (zc - (2.9 - 1.3) * tcy - 0.93 * tcx) - (0.004 + 1.3 * 0.002), 1e-15);
  EXPECT_NEAR(r[2 * m3 + 0], (zcd - 4.2 * tcyd - 0.93 * tcxd) - (-0.05 - 1.3 * 0.04), 1e-15);
  EXPECT_NEAR(r[2 * m3 + 1], (zcd - 1.6 * tcyd - 0.93 * tcxd) - (-0.05 + 1.3 * 0.04), 1e-15);
  // Module 8 (left: y = +0.93), c = -5.8: the rearmost springs at -4.5 and -7.1 m.
  EXPECT_NEAR(d[2 * m8 + 0], (zc + 4.5 * tcy + 0.93 * tcx) - (-0.003 - 1.3 * -0.001), 1e-15);
  EXPECT_NEAR(d[2 * m8 + 1], (zc + 7.1 * tcy + 0.93 * tcx) - (-0.003 + 1.3 * -0.001), 1e-15);
  EXPECT_NEAR(r[2 * m8 + 0], zcd + 4.5 * tcyd + 0.93 * tcxd, 1e-15);
  EXPECT_NEAR(r[2 * m8 + 1], zcd + 7.1 * tcyd + 0.93 * tcxd, 1e-15);
  // Module 0 (front left, c = 5.8, springs at 7.1 and 4.5 m) and its right twin, module 1.
  EXPECT_NEAR(d[0], zc - 7.1 * tcy + 0.93 * tcx, 1e-15);
  EXPECT_NEAR(d[1], zc - 4.5 * tcy + 0.93 * tcx, 1e-15);
  EXPECT_NEAR(d[2], zc - 7.1 * tcy - 0.93 * tcx, 1e-15);
  EXPECT_NEAR(d[3], zc - 4.5 * tcy - 0.93 * tcx, 1e-15);
  // Signs: tcy < 0 is nose down (a point at +x moves by -x tcy > 0, i.e. down), so the
  // front springs are compressed more than the rear ones.
  EXPECT_GT(d[0], d[2 * 9 + 1]);
}

// ---------------------------------------------------------------------------------------------
// Generalised forces, eqs. (21), (24)-(27)

TEST(VehicleForces, BodyPitchIsRestoredBySprings) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  const double ff = v.feedforwardCurrent();
  State x{};
  const double th = 1e-4;  // body nose up: front points move up (z - x theta)
  x[Vehicle::kBodyPitch] = th;
  State dx{};
  v.derivative(3.0, x, uniformCurrents(ff), dx, nullptr);
  // Sum of x_b^2 over the 20 springs: 2 sides x 2 x (7.1^2 + 4.5^2 + 4.2^2 + 1.6^2 + 1.3^2).
  const double sxx = 4.0 * (7.1 * 7.1 + 4.5 * 4.5 + 4.2 * 4.2 + 1.6 * 1.6 + 1.3 * 1.3);
  EXPECT_NEAR(sxx, 370.2, 1e-9);
  const double a_pitch = dx[Vehicle::kDof + Vehicle::kBodyPitch];
  EXPECT_LT(a_pitch, 0.0);  // restoring
  EXPECT_NEAR(a_pitch, -kKz * th * sxx / kIcy, 1e-12);
  EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::kBodyZ], 0.0, 1e-9);
  EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::kBodyRoll], 0.0, 1e-9);
  // Each module is pulled to follow the body (eq. 27): front spring extended by (c+1.3) th,
  // rear by (c-1.3) th; moment -sum b f = 2 * 1.3^2 * k th, the same for every module.
  for (int m = 0; m < Vehicle::kModules; ++m) {
    const double c = kBogieX[m / 2];
    const double f_front = -kKz * (c + 1.3) * th, f_rear = -kKz * (c - 1.3) * th;
    EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::modulePitch(m)],
                -(1.3 * f_front - 1.3 * f_rear) / kImy, 1e-9) << m;
    EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::modulePitch(m)], 2.0 * 1.69 * kKz * th / kImy, 1e-9);
    EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::moduleZ(m)], (f_front + f_rear) / kMm, 1e-9) << m;
  }
}

TEST(VehicleForces, OneModuleDroppedLoadsTheBodyAtItsCorner) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  const double ff = v.feedforwardCurrent();
  State x{};
  const double d = 0.001;  // module 1L (front left) 1 mm down: both its springs extend by d
  x[Vehicle::moduleZ(0)] = d;
  State dx{};
  Vehicle::Workspace ws;
  v.derivative(3.0, x, uniformCurrents(ff), dx, &ws);
  const double df = -kKz * d;  // change of each of its two spring forces (compression +)
  const double* a = dx.data() + Vehicle::kDof;
  // eq. (21): m_c z_c'' = m_c g - sum f.
  EXPECT_NEAR(a[Vehicle::kBodyZ], -2.0 * df / kMc, 1e-9);
  EXPECT_GT(a[Vehicle::kBodyZ], 0.0);
  // eq. (25): I_cy theta'' = sum x_b f; the front-left corner goes down, i.e. nose down.
  EXPECT_NEAR(a[Vehicle::kBodyPitch], (7.1 * df + 4.5 * df) / kIcy, 1e-10);
  EXPECT_LT(a[Vehicle::kBodyPitch], 0.0);
  // eq. (24): I_cx theta_x'' = -sum y f; the left side (y > 0) goes down: theta_x > 0.
  EXPECT_NEAR(a[Vehicle::kBodyRoll], -kBy * 2.0 * df / kIcx, 1e-9);
  EXPECT_GT(a[Vehicle::kBodyRoll], 0.0);
  // eq. (26): m_m z_m'' = m_m g + sum f - sum F: gap 11 mm, force from the force law.
  const double preload = kMc * kG / 20.0;
  const double fcoil = rig.force.force(0.011, ff, 1.0);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(ws.gap[k], 0.011, 1e-15);
  EXPECT_NEAR(a[Vehicle::moduleZ(0)], (kMm * kG + 2.0 * (preload + df) - 4.0 * fcoil) / kMm, 1e-9);
  EXPECT_NEAR(a[Vehicle::modulePitch(0)], 0.0, 1e-9);
  // Only module 0 moves; the others see nothing at this instant.
  for (int m = 1; m < Vehicle::kModules; ++m) {
    EXPECT_NEAR(a[Vehicle::moduleZ(m)], 0.0, 1e-9) << m;
    EXPECT_NEAR(a[Vehicle::modulePitch(m)], 0.0, 1e-9) << m;
  }
}

TEST(VehicleForces, OneUnitsExtraCurrentPitchesItsModuleNoseUp) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  const double ff = v.feedforwardCurrent();
  Currents cur = uniformCurrents(ff);
  // Unit 6 = module 3 (bogie 2, right), front unit: coils 1 and 2 at e = +1.05, +0.35 m.
  cur[6] = ff + 5.0;
  State dx{};
  v.derivative(3.0, State{}, cur, dx, nullptr);
  const double dF = rig.force.force(0.010, ff + 5.0, 1.0) - rig.force.force(0.010, ff, 1.0);
  ASSERT_GT(dF, 0.0);
  const double* a = dx.data() + Vehicle::kDof;
  // eq. (27): I_my theta_m'' = sum e F - sum b f: more lift at the front, nose up (theta > 0).
  EXPECT_NEAR(a[Vehicle::modulePitch(3)], (1.05 + 0.35) * dF / kImy, 1e-9);
  EXPECT_GT(a[Vehicle::modulePitch(3)], 0.0);
  EXPECT_NEAR(a[Vehicle::moduleZ(3)], -2.0 * dF / kMm, 1e-9);
  for (int m = 0; m < Vehicle::kModules; ++m) {
    if (m == 3) continue;
    EXPECT_NEAR(a[Vehicle::moduleZ(m)], 0.0, 1e-9);
    EXPECT_NEAR(a[Vehicle::modulePitch(m)], 0.0, 1e-9);
  }
  EXPECT_NEAR(a[Vehicle::kBodyPitch], 0.0, 1e-12);
}

TEST(VehicleForces, SpringDampingActsOnTheRate) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  State x{};
  x[Vehicle::kDof + Vehicle::kBodyZ] = 0.1;  // body moving down at 0.1 m/s
  State dx{};
  v.derivative(3.0, x, uniformCurrents(v.feedforwardCurrent()), dx, nullptr);
  EXPECT_EQ(dx[Vehicle::kBodyZ], 0.1);
  EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::kBodyZ], -20.0 * kCz * 0.1 / kMc, 1e-9);
  for (int m = 0; m < Vehicle::kModules; ++m)
    EXPECT_NEAR(dx[Vehicle::kDof + Vehicle::moduleZ(m)], 2.0 * kCz * 0.1 / kMm, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// Vertical curve and air-spring leveling (SPEC 4)

/// The state at the sag's middle where every module follows its rail exactly (mean gap 10 mm,
/// pitched with the rail) and the body lies on the least-squares line through the modules'
/// spring points (per side), all rates zero. Returns the time.
double sagState(const Vehicle& v, State& x) {
  // Sag from s = 50 m to 120 m; the body centre at s = 85 m.
  const double t = 1.0 + 85.0 / 25.0;
  const double pos = v.track().position(t);
  EXPECT_NEAR(pos, 85.0, 1e-12);
  x.fill(0.0);
  std::vector<double> xs, zs;
  for (int m = 0; m < Vehicle::kModules; ++m) {
    const int j = m / 2, side = m % 2;
    double sz = 0.0, sez = 0.0, see = 0.0;
    for (int k = 0; k < 4; ++k) {
      double zr, dzr;
      v.track().rail(side, pos + kBogieX[j] + kCoilX[k], zr, dzr);
      sz += zr, sez += kCoilX[k] * zr, see += kCoilX[k] * kCoilX[k];
    }
    // gap_k = 10 mm + z_m - e_k theta_m - z_r(k): least-squares zero offset and slope.
    x[Vehicle::moduleZ(m)] = sz / 4.0;
    x[Vehicle::modulePitch(m)] = -sez / see;
    if (side == 0)
      for (int i = 0; i < 2; ++i) {
        xs.push_back(kBogieX[j] + kSpringX[i]);
        zs.push_back(x[Vehicle::moduleZ(m)] - kSpringX[i] * x[Vehicle::modulePitch(m)]);
      }
  }
  double mx = 0.0, mz = 0.0;
  for (std::size_t i = 0; i < xs.size(); ++i) mx += xs[i], mz += zs[i];
  mx /= static_cast<double>(xs.size()), mz /= static_cast<double>(xs.size());
  double sxz = 0.0, sxx = 0.0;
  for (std::size_t i = 0; i < xs.size(); ++i)
    sxz += (xs[i] - mx) * (zs[i] - mz), sxx += (xs[i] - mx) * (xs[i] - mx);
  // Body point z_c - x theta_cy on the line mz + slope (x - mx).
  const double slope = sxz / sxx;
  x[Vehicle::kBodyZ] = mz - slope * mx;
  x[Vehicle::kBodyPitch] = -slope;
  return t;
}

Scenario sagScenario(const std::string& leveling) {
  Scenario sc = quietScenario();
  sc.track.speed = 25.0;
  sc.track.curve.type = "vertical";
  sc.sim.duration = 16.0;
  sc.vehicle.leveling = leveling;
  return sc;
}

TEST(VehicleCurve, WithoutLevelingTheSagLoadsTheEndSpringsByAbout10kN) {
  const Rig rig(sagScenario("none"));
  const Vehicle& v = rig.vehicle;
  State x;
  const double t = sagState(v, x);
  // Each module follows its rail: every coil gap is 10 mm up to the parabola's residual.
  State dx{};
  Vehicle::Workspace ws;
  v.derivative(t, x, uniformCurrents(v.feedforwardCurrent()), dx, &ws);
  for (int c = 0; c < Vehicle::kCoils; ++c) EXPECT_NEAR(ws.gap[c], 0.010, 0.5e-3) << c;

  std::array<double, Vehicle::kSprings> d, r;
  v.springDeflections(t, x, d, r);
  // In the sag the rail is the parabola h = u^2 / (2R); its deviation from the least-squares
  // line through the spring positions x_i is (x_i^2 - <x^2>) / (2R), <x^2> = 185.1 / 10 m^2;
  // the rail is higher than the line at the ends, so the end springs are compressed.
  const double mean_x2 = (7.1 * 7.1 + 4.5 * 4.5 + 4.2 * 4.2 + 1.6 * 1.6 + 1.3 * 1.3) / 5.0;
  for (int m = 0; m < Vehicle::kModules; ++m)
    for (int i = 0; i < 2; ++i) {
      const double xb = kBogieX[m / 2] + kSpringX[i];
      EXPECT_NEAR(d[2 * m + i], (xb * xb - mean_x2) / 2000.0, 1e-9) << m << " " << i;
    }
  // The outer springs: ~16 mm, ~9.6 kN more than static on each end unit's spring.
  for (int s : {0, 2, 2 * 8 + 1, 2 * 9 + 1}) {
    EXPECT_NEAR(d[s], 0.01595, 1e-5) << s;
    EXPECT_GT(kKz * d[s], 9.0e3) << s;
    EXPECT_LT(kKz * d[s], 10.5e3) << s;
  }
  // The middle bogie's springs are unloaded: body above the rail's mean.
  EXPECT_LT(d[2 * 4], 0.0);
  // The body's total spring load is still the static one (the fit has zero mean deviation).
  double sum = 0.0;
  for (double e : d) sum += e;
  EXPECT_NEAR(sum, 0.0, 1e-9);
}

TEST(VehicleCurve, IdealLevelingRemovesTheCurveDeviation) {
  const Rig rig(sagScenario("ideal"));
  const Vehicle& v = rig.vehicle;
  State x;
  const double t = sagState(v, x);
  std::array<double, Vehicle::kSprings> d, r, corr, corr_r;
  v.springDeflections(t, x, d, r);
  v.levelingCorrection(t, corr, corr_r);
  for (int s = 0; s < Vehicle::kSprings; ++s) {
    EXPECT_LT(std::abs(d[s]), 1e-9) << s;
    EXPECT_LT(std::abs(r[s]), 1e-9) << s;  // constant curvature: the deviation does not change
  }
  // The correction itself is the negative of the rigid-geometry deviation.
  EXPECT_NEAR(corr[0], -0.01595, 1e-5);
  // Off the curve the correction is zero.
  v.levelingCorrection(1.0, corr, corr_r);
  for (int s = 0; s < Vehicle::kSprings; ++s) {
    EXPECT_EQ(corr[s], 0.0);
    EXPECT_EQ(corr_r[s], 0.0);
  }
}

// ---------------------------------------------------------------------------------------------
// Finite differences

TEST(VehicleJacobian, CentralDifferencesAgreeAtTwoStepSizes) {
  Scenario sc = quietScenario();
  sc.eddy.coils = "leading";
  sc.track.irregularity.type = "sine";
  const Rig rig(sc);
  const Vehicle& v = rig.vehicle;
  // A generic operating point near the target gap, away from contacts and the saturation peak.
  State x{};
  for (int i = 0; i < Vehicle::kDof; ++i) {
    const double w = static_cast<double>(i + 1);
    x[i] = 1e-4 * std::sin(1.3 * w) / v.coordinateScale(i);
    x[Vehicle::kDof + i] = 1e-3 * std::cos(0.7 * w) / v.coordinateScale(i);
  }
  Currents cur;
  for (int u = 0; u < Vehicle::kUnits; ++u) cur[u] = v.feedforwardCurrent() + std::sin(u + 0.5);
  const double t = 1.7;  // the coils are on the sine

  auto jac = [&](double h, std::vector<double>& J) {
    J.assign(Vehicle::kStates * Vehicle::kStates, 0.0);
    for (int j = 0; j < Vehicle::kStates; ++j) {
      const double step = h / v.coordinateScale(j);
      State xp = x, xm = x, fp{}, fm{};
      xp[j] += step, xm[j] -= step;
      v.derivative(t, xp, cur, fp, nullptr);
      v.derivative(t, xm, cur, fm, nullptr);
      for (int i = 0; i < Vehicle::kStates; ++i)
        J[i * Vehicle::kStates + j] = (fp[i] - fm[i]) / (2.0 * step);
    }
  };
  std::vector<double> J1, J2;
  jac(1e-6, J1);
  jac(1e-7, J2);
  double jmax = 0.0;
  for (double e : J1) {
    ASSERT_TRUE(std::isfinite(e));
    jmax = std::max(jmax, std::abs(e));
  }
  for (std::size_t k = 0; k < J1.size(); ++k) {
    ASSERT_TRUE(std::isfinite(J2[k]));
    EXPECT_NEAR(J1[k], J2[k], 1e-6 * jmax + 1e-5 * std::abs(J1[k]))
        << "row " << k / Vehicle::kStates << " col " << k % Vehicle::kStates;
  }
  auto at = [&](int i, int j) { return J1[i * Vehicle::kStates + j]; };
  constexpr int V = Vehicle::kDof;
  // The top half is the identity on the rates.
  for (int i = 0; i < V; ++i)
    for (int j = 0; j < Vehicle::kStates; ++j) EXPECT_NEAR(at(i, j), j == V + i ? 1.0 : 0.0, 1e-9);
  // Linear spring entries, by hand.
  const double rel = 1e-6;
  EXPECT_NEAR(at(V + 0, 0), -20.0 * kKz / kMc, rel * 20.0 * kKz / kMc);
  EXPECT_NEAR(at(V + 0, V + 0), -20.0 * kCz / kMc, rel * 20.0 * kCz / kMc);
  EXPECT_NEAR(at(V + 2, 2), -kKz * 370.2 / kIcy, rel * kKz * 370.2 / kIcy);
  EXPECT_NEAR(at(V + 1, 1), -kKz * 20.0 * kBy * kBy / kIcx, rel * kKz * 20.0 * kBy * kBy / kIcx);
  EXPECT_NEAR(at(V + 0, Vehicle::moduleZ(4)), 2.0 * kKz / kMc, rel * 2.0 * kKz / kMc);
  // The magnet's negative stiffness: d(z_m'')/d(z_m) > 0 net of the springs' -2 k / m_m.
  const int mz = Vehicle::moduleZ(5);
  double dFdg = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double g = 0.010 + x[mz] - kCoilX[k] * x[Vehicle::modulePitch(5)];
    double zr, dzr;
    rig.track.rail(1, rig.track.position(t) + kBogieX[2] + kCoilX[k], zr, dzr);
    const double gap = g - zr, hh = 1e-7;
    const double I = cur[2 * 5 + k / 2];
    dFdg += (rig.force.force(gap + hh, I, 1.0) - rig.force.force(gap - hh, I, 1.0)) / (2.0 * hh);
  }
  EXPECT_NEAR(at(V + mz, mz), (-2.0 * kKz - dFdg) / kMm, 1e-4 * std::abs(dFdg) / kMm);
  EXPECT_GT(at(V + mz, mz), 0.0);
}


// ---------------------------------------------------------------------------------------------
// Contacts: the dynamics store zeros instead of evaluating the penalty forces when no coil is in
// contact (anyContact); the stored forces must be those of contactForce() either way.

TEST(VehicleContact, AnyContactSeesEveryPositionOnlyPastTheBounds) {
  const ContactParams c;  // skid 20 mm, rail 2 mm
  const double skid_past = std::nextafter(c.skid_gap, 1.0), rail_past = std::nextafter(c.rail_gap, 0.0);
  for (int n = 1; n <= 41; ++n) {
    std::vector<double> gap(static_cast<std::size_t>(n), 0.010);
    EXPECT_FALSE(anyContact(c, gap.data(), n)) << n;
    for (int p = 0; p < n; ++p) {
      for (double g : {skid_past, rail_past, 1.0, -1.0, std::numeric_limits<double>::infinity()}) {
        gap[p] = g;
        EXPECT_TRUE(anyContact(c, gap.data(), n)) << "n " << n << " at " << p << " gap " << g;
        EXPECT_FALSE(anyContact(c, gap.data(), p)) << "only the first " << p;
      }
      // On the bounds and for NaN: no contact, and contactForce() is +0.0 whatever the rate.
      for (double g : {c.skid_gap, c.rail_gap, std::numeric_limits<double>::quiet_NaN()}) {
        gap[p] = g;
        EXPECT_FALSE(anyContact(c, gap.data(), n)) << "n " << n << " at " << p << " gap " << g;
        for (double rate : {0.0, -3.0, 3.0, std::numeric_limits<double>::infinity(),
                            -std::numeric_limits<double>::infinity(),
                            std::numeric_limits<double>::quiet_NaN()}) {
          const double f = contactForce(c, g, rate);
          EXPECT_EQ(f, 0.0);
          EXPECT_FALSE(std::signbit(f)) << g << " " << rate;
          EXPECT_EQ(contactKind(c, g), Contact::none);
        }
      }
      gap[p] = 0.010;
    }
  }
}

TEST(VehicleContact, OneCoilInContactGetsTheForceOfItsGapTheOthersZero) {
  const Rig rig(quietScenario());
  const Vehicle& v = rig.vehicle;
  const ContactParams c;
  const Currents cur = uniformCurrents(v.feedforwardCurrent());
  auto bits = [](double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, sizeof u);
    return u;
  };
  // One workspace for everything, as the loop reuses its stage workspace: a free state after a
  // contact must not keep the contact's forces (or kinds).
  Vehicle::Workspace ws;
  State dx{};
  // Evaluates x (flags: as at a step boundary, else as an RK4 stage) and checks every coil's
  // stored contact force against contactForce() bit for bit; returns the coils in contact.
  auto evaluate = [&](const State& x, bool flags, const std::string& what) {
    v.kinematics(0.0, x, ws);
    v.dynamics(0.0, x, cur, ws, dx, flags);
    int in_contact = 0;
    for (int k = 0; k < Vehicle::kCoils; ++k) {
      EXPECT_EQ(bits(ws.contact_force[k]), bits(contactForce(c, ws.gap[k], ws.gap_rate[k])))
          << what << " coil " << k;
      if (flags) {
        EXPECT_EQ(ws.contact[k], contactKind(c, ws.gap[k])) << what << " coil " << k;
      }
      in_contact += contactKind(c, ws.gap[k]) != Contact::none;
    }
    return in_contact;
  };
  const State free{};  // every gap at the target, at rest
  // Each module in turn lowered and pitched so that only its front or rear coil passes the rail
  // bound (gap 1.39 mm; the module's other coils at 7.1-18.6 mm) or the skid bound (20.25 mm;
  // the others at 9.75-16.75 mm).
  // {module z, module pitch, the coil of the module in contact}
  const double cases[4][3] = {{0.0, 0.0082, 0}, {0.0, -0.0082, 3}, {0.005, -0.005, 0}, {0.005, 0.005, 3}};
  for (int m = 0; m < Vehicle::kModules; ++m) {
    for (const auto& zp : cases) {
      State x{};
      x[Vehicle::moduleZ(m)] = zp[0];
      x[Vehicle::modulePitch(m)] = zp[1];
      x[Vehicle::kDof + Vehicle::moduleZ(m)] = 0.2;  // and moving, so the damping counts
      const std::string what = "module " + std::to_string(m) + " pitch " + std::to_string(zp[1]);
      EXPECT_EQ(evaluate(x, true, what), 1) << what;
      const int touching = Vehicle::kCoilsPerModule * m + static_cast<int>(zp[2]);
      EXPECT_NE(ws.contact[touching], Contact::none) << what;
      EXPECT_NE(ws.contact_force[touching], 0.0) << what << ": the coil in contact carries a force";
      EXPECT_EQ(evaluate(free, false, what + ", then free (stage)"), 0);
      EXPECT_EQ(evaluate(x, false, what + ", again (stage)"), 1);
      EXPECT_EQ(evaluate(free, true, what + ", then free (boundary)"), 0);
      for (int k = 0; k < Vehicle::kCoils; ++k) EXPECT_EQ(ws.contact[k], Contact::none) << k;
    }
  }
}

}  // namespace
}  // namespace maglev::plant
