// The two levitation controllers (SPEC 5): PIDSAT's law, clamps and anti-windup; RobustPI's
// generalized PI with u = I^2, its adaptation (eq. 15, forward Euler), clamps and telemetry.
// (The beta1 design rule's tests are in tests/analysis/beta1_rule_test.cc.)

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "maglev/control/controller.h"
#include "maglev/control/pidsat.h"
#include "maglev/control/robust_pi.h"
#include "maglev/io/config.h"
#include "maglev/io/scenario.h"

namespace maglev::control {
namespace {

constexpr double kTarget = 0.010, kImax = 100.0, kTs = 1e-4;

Measurement meas(double gap, double rate, double t = 0.0) { return Measurement{t, gap, rate}; }

PidSatParams pidParams(double ki = 0.1) {
  PidSatParams p;
  p.kp = 6000.0;
  p.ki = ki;
  p.kd = 60.0;
  return p;
}

TEST(ControllerPidSat, OutputIsFeedforwardPlusPd) {
  PidSat c(pidParams(), kImax, kTarget, 28.4, kTs);
  // e = +0.1 mm (gap too large: more current), rate +1 mm/s.
  const double i = c.update(meas(0.0101, 0.001));
  EXPECT_NEAR(i, 28.4 + 6000.0 * 1e-4 + 60.0 * 1e-3, 1e-12);
  EXPECT_FALSE(c.telemetry().at_limit);
  EXPECT_EQ(c.telemetry().current, i);
  EXPECT_EQ(c.telemetry().b_hat, 0.0);
  // At the target, at rest: exactly the feedforward (the integral is still tiny).
  PidSat c0(pidParams(), kImax, kTarget, 28.4, kTs);
  EXPECT_EQ(c0.update(meas(kTarget, 0.0)), 28.4);
  // Gap too small: less current.
  PidSat c1(pidParams(), kImax, kTarget, 28.4, kTs);
  EXPECT_NEAR(c1.update(meas(0.0095, -0.01)), 28.4 - 3.0 - 0.6, 1e-12);
}

TEST(ControllerPidSat, IntegralAdvancesByErrorTimesPeriod) {
  PidSat c(pidParams(1000.0), kImax, kTarget, 30.0, kTs);
  const double e = 2e-4;
  const double i1 = c.update(meas(kTarget + e, 0.0));
  EXPECT_NEAR(i1, 30.0 + 6000.0 * e, 1e-12);  // the integral enters from the next sample on
  EXPECT_NEAR(c.integral(), e * kTs, 1e-18);
  const double i2 = c.update(meas(kTarget + e, 0.0));
  EXPECT_NEAR(i2, 30.0 + 6000.0 * e + 1000.0 * e * kTs, 1e-12);
  EXPECT_NEAR(c.integral(), 2.0 * e * kTs, 1e-18);
  c.reset();
  EXPECT_EQ(c.integral(), 0.0);
}

TEST(ControllerPidSat, ClampsAndFreezesTheIntegral) {
  PidSat c(pidParams(1000.0), kImax, kTarget, 28.4, kTs);
  c.update(meas(kTarget + 1e-4, 0.0));
  const double before = c.integral();
  // Lift-off: e = 10 mm, rate 0.5 m/s -> far above I_max.
  EXPECT_EQ(c.update(meas(0.020, 0.5)), kImax);
  EXPECT_TRUE(c.telemetry().at_limit);
  EXPECT_EQ(c.integral(), before);
  EXPECT_EQ(c.update(meas(0.020, 0.5)), kImax);
  EXPECT_EQ(c.integral(), before);
  // Far too close to the rail: clamped at 0, integral still frozen.
  EXPECT_EQ(c.update(meas(0.003, -0.5)), 0.0);
  EXPECT_TRUE(c.telemetry().at_limit);
  EXPECT_EQ(c.integral(), before);
  // Back inside: it advances again.
  c.update(meas(kTarget + 1e-4, 0.0));
  EXPECT_NEAR(c.integral(), before + 1e-4 * kTs, 1e-18);
  EXPECT_FALSE(c.telemetry().at_limit);
}

RobustPiParams rpiParams(double b_hat0 = 0.0) {
  RobustPiParams p;
  p.kp = 5000.0;
  p.integral_ratio = 3.0;
  p.sigma = 0.1;
  p.gamma = 1.0;
  p.zeta = 0.01;
  p.varphi = 9.81;
  p.b_hat0 = b_hat0;
  return p;
}

TEST(ControllerRobustPi, CurrentIsSqrtOfTheGeneralizedPiLaw) {
  const double beta1 = 150.0;
  const RobustPiParams p = rpiParams(0.0);
  RobustPi c(p, beta1, kImax, kTarget, kTs);
  const double e1 = 1e-3, e2 = 0.01;
  const double omega = beta1 * e1 + e2;  // 0.16
  const double i = c.update(meas(kTarget + e1, e2));
  // b_hat(0) = 0: no adaptive gain on the first sample, u = kp s, s = omega.
  EXPECT_NEAR(i, std::sqrt(p.kp * omega), 1e-12);
  EXPECT_EQ(c.telemetry().adaptive_gain, 0.0);
  EXPECT_EQ(c.telemetry().adaptive_share, 0.0);
  EXPECT_NEAR(c.integral(), omega * kTs, 1e-18);
  // b_hat after one forward-Euler step of eq. 15 from 0.
  const double psi = 1.0 + p.varphi + e1 + e2;
  const double s = omega;
  const double b1 = kTs * (p.sigma * psi * psi * s * s / (psi * s + p.zeta));
  EXPECT_NEAR(c.bHat(), b1, 1e-15);
  EXPECT_EQ(c.telemetry().b_hat, c.bHat());

  // Second sample: s includes theta * integral, dkp = b_hat psi^2 / (psi |s| + zeta).
  const double e1b = 5e-4, e2b = -0.02;
  const double omega_b = beta1 * e1b + e2b;  // 0.055
  const double s_b = omega_b + p.integral_ratio * omega * kTs;
  const double psi_b = 1.0 + p.varphi + std::abs(e1b) + std::abs(e2b);
  const double denom = psi_b * std::abs(s_b) + p.zeta;
  const double dkp = b1 * psi_b * psi_b / denom;
  const double u = (p.kp + dkp) * s_b;
  const double i2 = c.update(meas(kTarget + e1b, e2b));
  EXPECT_NEAR(i2, std::sqrt(u), 1e-12);
  EXPECT_NEAR(c.telemetry().adaptive_gain, dkp, 1e-12);
  EXPECT_NEAR(c.telemetry().adaptive_share, dkp / (p.kp + dkp), 1e-12);
  EXPECT_NEAR(c.bHat(), b1 + kTs * (-p.sigma * p.gamma * b1 + p.sigma * psi_b * psi_b * s_b * s_b / denom),
              1e-15);
  EXPECT_NEAR(c.integral(), (omega + omega_b) * kTs, 1e-18);
  EXPECT_FALSE(c.telemetry().at_limit);
}

TEST(ControllerRobustPi, AdaptationStepByHandFromNonZeroEstimate) {
  const double beta1 = 100.0;
  const RobustPiParams p = rpiParams(2.0);
  RobustPi c(p, beta1, kImax, kTarget, kTs);
  EXPECT_EQ(c.bHat(), 2.0);
  const double e1 = -2e-4, e2 = 0.05;
  const double s = beta1 * e1 + e2;  // 0.03
  const double psi = 1.0 + p.varphi + std::abs(e1) + std::abs(e2);
  const double denom = psi * std::abs(s) + p.zeta;
  const double dkp = 2.0 * psi * psi / denom;
  const double i = c.update(meas(kTarget + e1, e2));
  EXPECT_NEAR(i, std::sqrt((p.kp + dkp) * s), 1e-12);
  // Forward Euler of b_hat' = -sigma gamma b_hat + sigma psi^2 s^2 / (psi |s| + zeta).
  const double expected = 2.0 + kTs * (-0.1 * 1.0 * 2.0 + 0.1 * psi * psi * s * s / denom);
  EXPECT_NEAR(c.bHat(), expected, 1e-15);
  EXPECT_NEAR(c.telemetry().adaptive_share, std::abs(dkp * s) / std::abs((p.kp + dkp) * s), 1e-12);
  c.reset();
  EXPECT_EQ(c.bHat(), 2.0);
  EXPECT_EQ(c.integral(), 0.0);
  EXPECT_EQ(c.telemetry().adaptive_gain, 0.0);  // cleared, so the share (computed on access)
  EXPECT_EQ(c.telemetry().adaptive_share, 0.0);
}

TEST(ControllerRobustPi, ClampsAndFreezesIntegralAndEstimate) {
  const double beta1 = 150.0;
  RobustPi c(rpiParams(1.0), beta1, kImax, kTarget, kTs);
  c.update(meas(kTarget + 1e-4, 0.0));
  const double integral = c.integral(), b_hat = c.bHat();
  // Lift-off: u = kp * (beta1 * 0.01 + 0.5) = 10000 >= I_max^2 = 10000 -> upper limit.
  EXPECT_EQ(c.update(meas(0.020, 1.0)), kImax);
  EXPECT_TRUE(c.telemetry().at_limit);
  // The adaptive share is of the unclamped command: |dkp s| / |u| = |dkp| / |kp + dkp|.
  const double dkp = c.telemetry().adaptive_gain;
  ASSERT_GT(dkp, 0.0);
  EXPECT_NEAR(c.telemetry().adaptive_share, dkp / (rpiParams(1.0).kp + dkp), 1e-12);
  EXPECT_EQ(c.integral(), integral);
  EXPECT_EQ(c.bHat(), b_hat);
  EXPECT_EQ(c.telemetry().b_hat, b_hat);
  // u < 0 (gap too small): I = 0, frozen.
  EXPECT_EQ(c.update(meas(0.005, -0.2)), 0.0);
  EXPECT_TRUE(c.telemetry().at_limit);
  EXPECT_EQ(c.integral(), integral);
  EXPECT_EQ(c.bHat(), b_hat);
  // Inside again: both advance.
  c.update(meas(kTarget + 1e-4, 0.0));
  EXPECT_GT(c.integral(), integral);
  EXPECT_NE(c.bHat(), b_hat);
  EXPECT_FALSE(c.telemetry().at_limit);
}

TEST(ControllerRobustPi, NoStandingErrorNeededToCarryTheLoad) {
  // The integral term carries the static current: at zero error, I^2 = kp theta int(omega)
  // (b_hat = 0 and sigma = 0 so the gain stays constant).
  RobustPiParams p = rpiParams(0.0);
  p.sigma = 0.0;
  RobustPi c(p, 150.0, kImax, kTarget, kTs);
  const double omega = 0.01;
  const int n = 20000;  // build up the integral with a constant omega
  for (int k = 0; k < n; ++k) c.update(meas(kTarget + omega / 150.0, 0.0));
  const double i = c.update(meas(kTarget, 0.0));
  EXPECT_NEAR(i * i, p.kp * p.integral_ratio * omega * n * kTs, 1e-6 * i * i);
}

}  // namespace
}  // namespace maglev::control
