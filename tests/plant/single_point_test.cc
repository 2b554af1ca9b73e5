// The single-point levitation unit (SPEC 3): static equilibrium at the target gap, the signs of
// the equation of motion, the eddy factor per coil, the skid contact, the external force step
// and the sensor.

#include "maglev/plant/single_point.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "maglev/io/scenario.h"
#include "maglev/magnet/force.h"
#include "maglev/track/track.h"

namespace maglev::plant {
namespace {

Scenario flatScenario() {
  Scenario sc;
  sc.sim.plant = "single_point";
  sc.force.model = "saturation+eddy";
  sc.eddy.coils = "none";  // eddy off
  sc.track.irregularity.type = "none";
  sc.track.curve.type = "none";
  sc.track.speed = 40.0;
  return sc;
}

/// Plant with the force law and the track it refers to.
struct Rig {
  explicit Rig(const Scenario& s) : sc(s), force(s.force), trk(s.track, -100.0, 300.0),
                                    plant(sc, force, trk) {}
  Scenario sc;
  magnet::LevitationForce force;
  track::Track trk;
  SinglePoint plant;
};

TEST(SinglePointPlant, RestsAtTheTargetGapWithTheStaticCurrent) {
  const Rig rig(flatScenario());
  const double i0 = rig.plant.feedforwardCurrent();
  EXPECT_NEAR(i0, 28.4, 0.05);
  EXPECT_NEAR(rig.plant.staticLoadPerCoil(), 750.0 * 9.81 / 2.0, 1e-9);
  SinglePoint::State x{0.0, 0.0}, dx{};
  SinglePoint::Workspace ws;
  rig.plant.derivative(3.0, x, {i0}, dx, &ws);
  EXPECT_EQ(dx[0], 0.0);
  EXPECT_NEAR(dx[1], 0.0, 1e-9);  // m/s^2
  for (int c = 0; c < SinglePoint::kCoils; ++c) {
    EXPECT_DOUBLE_EQ(ws.gap[c], 0.010);
    EXPECT_EQ(ws.contact[c], Contact::none);
    EXPECT_FALSE(ws.deep_saturation[c]);
    EXPECT_FALSE(ws.out_of_fit[c]);
    EXPECT_NEAR(ws.force[c], rig.plant.staticLoadPerCoil(), 1e-6);
  }
  std::array<control::Measurement, 1> m;
  rig.plant.sense(3.0, x, m);
  EXPECT_DOUBLE_EQ(m[0].gap, 0.010);
  EXPECT_EQ(m[0].gap_rate, 0.0);
  EXPECT_EQ(m[0].t, 3.0);
}

TEST(SinglePointPlant, SignsOfTheEquationOfMotion) {
  const Rig rig(flatScenario());
  const double i0 = rig.plant.feedforwardCurrent();
  SinglePoint::State dx{};
  // No current: free fall (z down positive).
  rig.plant.derivative(0.0, {0.0, 0.0}, {0.0}, dx, nullptr);
  EXPECT_NEAR(dx[1], 9.81, 1e-12);
  // More current lifts the magnet (negative acceleration), less lets it fall.
  rig.plant.derivative(0.0, {0.0, 0.0}, {i0 + 1.0}, dx, nullptr);
  EXPECT_LT(dx[1], -0.1);
  rig.plant.derivative(0.0, {0.0, 0.0}, {i0 - 1.0}, dx, nullptr);
  EXPECT_GT(dx[1], 0.1);
  // Negative stiffness: closer to the rail (z < 0) at the same current pulls harder.
  rig.plant.derivative(0.0, {-1e-3, 0.0}, {i0}, dx, nullptr);
  EXPECT_LT(dx[1], 0.0);
  rig.plant.derivative(0.0, {1e-3, 0.0}, {i0}, dx, nullptr);
  EXPECT_GT(dx[1], 0.0);
  // Velocity is the derivative of position.
  rig.plant.derivative(0.0, {0.0, 0.123}, {i0}, dx, nullptr);
  EXPECT_EQ(dx[0], 0.123);
}

TEST(SinglePointPlant, LeadingCoilEddyFactor) {
  Scenario sc = flatScenario();
  sc.eddy.coils = "leading";
  const Rig rig(sc);
  EXPECT_NEAR(rig.plant.phi()[0], magnet::eddyFactorLead(40.0, 3.5e-3, 0.7), 1e-15);
  EXPECT_EQ(rig.plant.phi()[1], 1.0);
  const double i0 = rig.plant.feedforwardCurrent();  // phi = 1 by definition (SPEC 5)
  SinglePoint::State dx{};
  SinglePoint::Workspace ws;
  rig.plant.derivative(2.0, {0.0, 0.0}, {i0}, dx, &ws);
  EXPECT_NEAR(ws.force[0], rig.plant.phi()[0] * ws.force[1], 1e-9);
  // The lost force makes the unit sink: a = (1 - phi) F / m.
  EXPECT_NEAR(dx[1], (1.0 - rig.plant.phi()[0]) * ws.force[1] / 750.0, 1e-9);
  sc.eddy.coils = "all";
  const Rig all(sc);
  EXPECT_EQ(all.plant.phi()[0], all.plant.phi()[1]);
  EXPECT_LT(all.plant.phi()[1], 1.0);
  sc.force.model = "saturation";
  const Rig none(sc);
  EXPECT_EQ(none.plant.phi()[0], 1.0);
}

TEST(SinglePointPlant, StartsOnTheSkidsAndTheSkidPushesUp) {
  const Rig rig(flatScenario());
  const auto x0 = rig.plant.initialState();
  EXPECT_DOUBLE_EQ(x0[0], 0.010);  // gap 20 mm at rest
  EXPECT_EQ(x0[1], 0.0);
  SinglePoint::State dx{};
  SinglePoint::Workspace ws;
  // 1 mm into the skid: each coil's contact pushes up with 1e8 N/m.
  rig.plant.derivative(0.0, {0.011, 0.0}, {0.0}, dx, &ws);
  EXPECT_EQ(ws.contact[0], Contact::skid);
  EXPECT_NEAR(ws.contact_force[0], -1e5, 1e-6);
  EXPECT_NEAR(dx[1], 9.81 - 2e5 / 750.0, 1e-9);
  // The contact never pulls: moving away from the skid fast gives no force.
  rig.plant.derivative(0.0, {0.01001, -1.0}, {0.0}, dx, &ws);
  EXPECT_EQ(ws.contact_force[0], 0.0);
  // Below the rail gap the rail pushes down.
  rig.plant.derivative(0.0, {-0.0085, 0.0}, {0.0}, dx, &ws);
  EXPECT_EQ(ws.contact[0], Contact::rail);
  EXPECT_GT(ws.contact_force[0], 0.0);
}

TEST(SinglePointPlant, ExternalForceStepAndTrackUnderTheUnit) {
  Scenario sc = flatScenario();
  sc.single_point.external_force = "step";
  sc.single_point.step_time = 3.0;
  sc.single_point.step_force = 750.0;  // + 1 m/s^2, downward
  sc.track.irregularity.type = "sine";
  sc.track.irregularity.onset_length = 0.0;
  const Rig rig(sc);
  const double i0 = rig.plant.feedforwardCurrent();
  EXPECT_EQ(rig.plant.externalForce(2.999), 0.0);
  EXPECT_EQ(rig.plant.externalForce(3.0), 750.0);
  // At t = 1 + 23/4/40 s the unit is over the sine's crest: rail 3 mm lower (z down), so a magnet
  // at z = 3 mm sees the target gap.
  const double t = 1.0 + 23.0 / 4.0 / 40.0;
  double zr, rate;
  rig.plant.railAt(t, zr, rate);
  EXPECT_NEAR(zr, 0.003, 1e-15);
  EXPECT_NEAR(rate, 0.0, 1e-15);
  std::array<control::Measurement, 1> m;
  rig.plant.sense(t, {0.003, 0.0}, m);
  EXPECT_NEAR(m[0].gap, 0.010, 1e-15);
  SinglePoint::State dx{};
  rig.plant.derivative(t, {0.003, 0.0}, {i0}, dx, nullptr);
  EXPECT_NEAR(dx[1], 0.0, 1e-9);
  rig.plant.derivative(3.5, {0.0, 0.0}, {0.0}, dx, nullptr);
  EXPECT_NEAR(dx[1], 9.81 + 1.0, 1e-12);
  // The gap rate is the magnet's velocity less the rail's rate.
  const double t2 = 1.0;  // sine node: rail rate = A k v
  rig.plant.railAt(t2, zr, rate);
  EXPECT_NEAR(rate, 0.003 * 2.0 * 3.14159265358979323846 / 23.0 * 40.0, 1e-12);
  rig.plant.sense(t2, {0.0, 0.01}, m);
  EXPECT_NEAR(m[0].gap_rate, 0.01 - rate, 1e-15);
}

}  // namespace
}  // namespace maglev::plant
