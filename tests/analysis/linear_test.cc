// The linear analysis (analysis/): block algebra (ZOH, interconnection, frequency evaluation),
// the single point's Jacobian against SPEC 3's closed form, poles by hand and by the
// characteristic polynomial, the vehicle's closed-form Jacobian against central differences,
// invariance of poles and participation to the order of states, and margins of textbook loops.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/Polynomials>

#include "maglev/analysis/frequency.h"
#include "maglev/analysis/linear_system.h"
#include "maglev/analysis/lti.h"
#include "maglev/analysis/modes.h"
#include "maglev/analysis/operating_point.h"
#include "maglev/analysis/plant_model.h"
#include "maglev/io/config.h"
#include "maglev/magnet/force.h"

namespace maglev::analysis {
namespace {

Scenario singlePoint(const std::string& file = "single_point_pid_sine.toml") {
  return loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/" + file);
}

/// A SISO block from its matrices.
Lti siso(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& c, double d,
         double ts = 0.0) {
  Lti s;
  s.a = a, s.b = b, s.c = c, s.d = Eigen::MatrixXd::Constant(1, 1, d), s.ts = ts;
  for (int i = 0; i < a.rows(); ++i) s.states.push_back("x" + std::to_string(i)), s.state_groups.push_back("g" + std::to_string(i));
  s.inputs = {"u"}, s.outputs = {"y"};
  return s;
}

/// Companion-form realisation of num(s) / den(s) (den monic of degree n > deg num).
Lti transfer(const std::vector<double>& num_desc, const std::vector<double>& den_desc) {
  const int n = static_cast<int>(den_desc.size()) - 1;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n), b = Eigen::MatrixXd::Zero(n, 1), c = Eigen::MatrixXd::Zero(1, n);
  for (int i = 0; i + 1 < n; ++i) a(i, i + 1) = 1.0;
  for (int i = 0; i < n; ++i) a(n - 1, i) = -den_desc[n - i] / den_desc[0];
  b(n - 1, 0) = 1.0;
  const int m = static_cast<int>(num_desc.size());
  for (int i = 0; i < m; ++i) c(0, i) = num_desc[m - 1 - i] / den_desc[0];
  return siso(a, b, c, 0.0);
}

TEST(AnalysisLti, ZeroOrderHoldOfAFirstOrderLag) {
  // x' = -a x + u: A_d = e^(-a T), B_d = (1 - e^(-a T)) / a.
  const double a = 3.0, t = 0.1;
  const Lti d = zeroOrderHold(siso(Eigen::MatrixXd::Constant(1, 1, -a), Eigen::MatrixXd::Constant(1, 1, 1.0),
                                   Eigen::MatrixXd::Constant(1, 1, 1.0), 0.0),
                              t);
  EXPECT_NEAR(d.a(0, 0), std::exp(-a * t), 1e-15);
  EXPECT_NEAR(d.b(0, 0), (1.0 - std::exp(-a * t)) / a, 1e-15);
  EXPECT_EQ(d.ts, t);
  // A double integrator: B_d = [T^2/2, T].
  Eigen::MatrixXd a2(2, 2);
  a2 << 0, 1, 0, 0;
  Eigen::MatrixXd b2(2, 1);
  b2 << 0, 1;
  const Lti d2 = zeroOrderHold(siso(a2, b2, Eigen::MatrixXd::Identity(1, 2), 0.0), t);
  EXPECT_NEAR(d2.b(0, 0), t * t / 2, 1e-15);
  EXPECT_NEAR(d2.b(1, 0), t, 1e-15);
  EXPECT_NEAR(d2.a(0, 1), t, 1e-15);
}

TEST(AnalysisLti, ConnectClosesAFeedbackLoopAndSumsInputs) {
  // Plant 1/(s + 1), controller gain k: closed loop 1/(s + 1 + k) from the reference.
  const double k = 4.0;
  Lti p = siso(Eigen::MatrixXd::Constant(1, 1, -1.0), Eigen::MatrixXd::Constant(1, 1, 1.0),
               Eigen::MatrixXd::Constant(1, 1, 1.0), 0.0);
  p.inputs = {"pu"}, p.outputs = {"py"}, p.states = {"px"};
  Lti c;
  c.a.resize(0, 0), c.b.resize(0, 1), c.c.resize(1, 0), c.d = Eigen::MatrixXd::Constant(1, 1, -k);
  c.inputs = {"cu"}, c.outputs = {"cy"};
  std::vector<int> off;
  const Lti cl = connect({&p, &c}, {{"py", "cu"}, {"cy", "pu"}}, {{"r", "pu"}}, {"py", "cy"}, &off);
  ASSERT_EQ(cl.nx(), 1);
  EXPECT_EQ(off, (std::vector<int>{0, 1}));
  EXPECT_NEAR(cl.a(0, 0), -1.0 - k, 1e-15);
  EXPECT_NEAR(cl.b(0, 0), 1.0, 1e-15);  // the reference adds to the controller's output
  EXPECT_NEAR(cl.c(1, 0), -k, 1e-15);
  // An algebraic loop through D is solved: y = d (r + y) with d = 0.5 gives y = r.
  Lti g;
  g.a.resize(0, 0), g.b.resize(0, 1), g.c.resize(1, 0), g.d = Eigen::MatrixXd::Constant(1, 1, 0.5);
  g.inputs = {"gu"}, g.outputs = {"gy"};
  const Lti alg = connect({&g}, {{"gy", "gu"}}, {{"r", "gu"}}, {"gy"});
  EXPECT_NEAR(alg.d(0, 0), 1.0, 1e-15);
  // A loop with unit gain is singular.
  g.d(0, 0) = 1.0;
  EXPECT_THROW(connect({&g}, {{"gy", "gu"}}, {{"r", "gu"}}, {"gy"}), std::invalid_argument);
  EXPECT_THROW(connect({&p}, {{"nope", "pu"}}, {}, {"py"}), std::invalid_argument);
}

TEST(AnalysisLti, HessenbergSolveAndFrequencyEvaluatorMatchDenseAlgebra) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Random(9, 9), b = Eigen::MatrixXd::Random(9, 2), c = Eigen::MatrixXd::Random(3, 9);
  Lti s;
  s.a = a, s.b = b, s.c = c, s.d = Eigen::MatrixXd::Random(3, 2);
  for (int i = 0; i < 9; ++i) s.states.push_back("x" + std::to_string(i)), s.state_groups.push_back("g");
  s.inputs = {"u0", "u1"}, s.outputs = {"y0", "y1", "y2"};
  for (double ts : {0.0, 0.01}) {
    s.ts = ts;
    const FrequencyEvaluator ev(s);
    for (double w : {0.0, 0.3, 7.0, 150.0}) {
      const std::complex<double> z = ts > 0 ? std::exp(std::complex<double>(0, w * ts)) : std::complex<double>(0, w);
      const Eigen::MatrixXcd m = z * Eigen::MatrixXcd::Identity(9, 9) - a.cast<std::complex<double>>();
      const Eigen::MatrixXcd dense = c.cast<std::complex<double>>() * m.partialPivLu().solve(b.cast<std::complex<double>>()) +
                                     s.d.cast<std::complex<double>>();
      EXPECT_LT((ev.at(w) - dense).norm(), 1e-10 * dense.norm()) << ts << " " << w;
    }
  }
}

// SPEC 3's closed form: F = xi phi k I^2 / delta^2 per coil; the analytic Jacobian agrees with
// central differences of the plant's own derivative to 1e-6 relative (entry-wise on A and B).
TEST(AnalysisSinglePoint, JacobianAgreesWithCentralDifferences) {
  const Scenario sc = singlePoint();
  const auto m = makeContinuousModel(sc);
  const OperatingPoint op = solveOperatingPoint(sc, *m, 0.0);
  const Lti an = linearizeAnalytic(sc, *m, op.x, op.u);
  const Lti fd = linearizeCentral(*m, op.x, op.u, op.w);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c)
      if (an.a(r, c) != 0.0) {
        EXPECT_NEAR(fd.a(r, c) / an.a(r, c), 1.0, 1e-6) << r << c;
      }
  EXPECT_NEAR(fd.b(1, 0) / an.b(1, 0), 1.0, 1e-6);
  EXPECT_LT(relativeDifference(an.a, fd.a), 1e-6);
  EXPECT_LT(relativeDifference(an.b, fd.b), 1e-6);
  EXPECT_LT(relativeDifference(an.c, fd.c), 1e-6);
  EXPECT_LT(relativeDifference(an.d, fd.d), 1e-6);
  // The force partials by hand at 10 mm against a difference of the force law itself.
  const magnet::LevitationForce law(sc.force);
  double fdg, fdi;
  forcePartials(sc.force, 0.010, 28.0, 0.8, fdg, fdi);
  const double h = 1e-8;
  EXPECT_NEAR(fdg, (law.force(0.010 + h, 28.0, 0.8) - law.force(0.010 - h, 28.0, 0.8)) / (2 * h), 1e-6 * std::abs(fdg));
  EXPECT_NEAR(fdi, (law.force(0.010, 28.0 + 1e-5, 0.8) - law.force(0.010, 28.0 - 1e-5, 0.8)) / 2e-5, 1e-6 * fdi);
}

// With the classic law at the target gap, F = m g / 2 per coil and dF/d delta = -2F/delta:
// the open-loop poles are +-sqrt(2 g / delta_0) (44.29 1/s at 10 mm).
TEST(AnalysisSinglePoint, OpenLoopPolesByHand) {
  Scenario sc = singlePoint();
  sc.force.model = "classic";
  sc.sim.duration = 5.0;
  const auto m = makeContinuousModel(sc);
  const Eigen::VectorXd x0 = Eigen::VectorXd::Zero(2), w0 = Eigen::VectorXd::Zero(m->nw());
  const Eigen::VectorXd u0 = Eigen::VectorXd::Constant(1, m->feedforwardCurrent());
  const Lti p = linearizeCentral(*m, x0, u0, w0);
  const Eigen::VectorXcd poles = analysis::poles(p);
  const double expect = std::sqrt(2.0 * sc.sim.gravity / sc.sim.target_gap);
  std::vector<double> re = {poles(0).real(), poles(1).real()};
  std::sort(re.begin(), re.end());
  EXPECT_NEAR(re[0], -expect, 1e-6 * expect);
  EXPECT_NEAR(re[1], expect, 1e-6 * expect);
  EXPECT_NEAR(expect, 44.294469, 1e-5);
  EXPECT_EQ(poles(0).imag(), 0.0);
}

// PIDSAT on the single point, continuous: m s^3 + F_I kD s^2 + (F_d + F_I kP) s + F_I kI = 0
// (F_d = dF/d delta < 0, F_I = dF/dI, both coils summed), from the closed form.
TEST(AnalysisSinglePoint, PidClosedLoopPolesMatchTheCharacteristicPolynomial) {
  Scenario sc = singlePoint();
  sc.controller.pidsat.ki = 50.0;  // an integral large enough to move its pole visibly
  const LinearSystem ls = linearize(sc, {IntegratorMode::held});
  const double mass = sc.single_point.mass;
  const double fd = -ls.plant.a(1, 0) * mass, fi = -ls.plant.b(1, 0) * mass;
  const auto& p = sc.controller.pidsat;
  Eigen::VectorXd coeff(4);  // ascending powers
  coeff << fi * p.ki, fd + fi * p.kp, fi * p.kd, mass;
  Eigen::PolynomialSolver<double, 3> solver(coeff);
  const auto roots = solver.roots();
  const Eigen::VectorXcd cl = poles(ls.closed_continuous);
  ASSERT_EQ(cl.size(), 3);
  for (int i = 0; i < 3; ++i) {
    double best = 1e300;
    for (int j = 0; j < 3; ++j) best = std::min(best, std::abs(cl(i) - roots(j)));
    EXPECT_LT(best, 1e-9 * std::abs(cl(i))) << cl(i);
  }
  // Independently of the closed form: the characteristic polynomial from the analytic partials.
  double a, b, fd2 = 0.0, fi2 = 0.0;
  for (int c = 0; c < 2; ++c) {
    forcePartials(sc.force, sc.sim.target_gap + ls.op.x(0), ls.op.u(0), c == 0 ? 0.8013 : 1.0, a, b);
    fd2 += a, fi2 += b;
  }
  EXPECT_NEAR(fd2 / fd, 1.0, 1e-3);  // phi_lead(40 m/s) = 0.8013 to four digits
  EXPECT_NEAR(fi2 / fi, 1.0, 1e-3);
}

// Without integral action the controller block is static (no integrator pole at exactly z = 1,
// which would read as "not stable").
TEST(AnalysisSinglePoint, NoIntegralActionNoIntegratorState) {
  Scenario sc = singlePoint();
  sc.controller.pidsat.ki = 0.0;
  const LinearSystem ls = linearize(sc);
  EXPECT_EQ(ls.closed_discrete.nx(), 2);
  EXPECT_TRUE(stable(ls.closed_discrete));
  EXPECT_FALSE(ls.op.settled);
  sc.controller.type = "robustpi";
  sc.controller.robustpi.integral_ratio = 0.0;
  sc.controller.robustpi.beta1 = 60.0;
  const LinearSystem lr = linearize(sc);
  EXPECT_EQ(lr.closed_continuous.nx(), 2);
  EXPECT_GT(lr.op.units[0].gap_error, 0.0);  // the static law needs a standing error
}

// The vehicle's closed-form Jacobian (SPEC 4) against central differences of its derivative.
TEST(AnalysisVehicle, ClosedFormJacobianAgreesWithCentralDifferences) {
  const Scenario sc = loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/paper/straight_sine_pidsat.toml");
  const LinearSystem ls = linearize(sc);
  EXPECT_EQ(ls.jacobian, "closed form");
  EXPECT_LT(ls.jacobian_check_ab, 1e-6);
  EXPECT_LT(ls.jacobian_check, 1e-6);
  EXPECT_LT(ls.op.max_derivative, 1e-9);
  // PIDSAT's paper gains: integrators held (kp / ki = 6e4 s), a standing error at the front unit.
  EXPECT_FALSE(ls.op.settled);
  EXPECT_GT(ls.op.units[0].gap_error, 1e-3);
  EXPECT_TRUE(stable(ls.closed_discrete));
  EXPECT_TRUE(stable(ls.closed_continuous));
  EXPECT_EQ(ls.closed_discrete.nx(), 46 + 20);
}

// Poles and participation do not depend on the order of the states.
TEST(AnalysisVehicle, PolesInvariantToStateOrder) {
  const Scenario sc = loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/paper/straight_sine_robustpi.toml");
  const LinearSystem ls = linearize(sc);
  Lti p = ls.plant;
  const int n = p.nx();
  std::vector<int> perm(n);
  for (int i = 0; i < n; ++i) perm[i] = (7 * i + 3) % n;  // 7 and 46 are coprime
  Eigen::PermutationMatrix<Eigen::Dynamic> pm(n);
  for (int i = 0; i < n; ++i) pm.indices()(i) = perm[i];
  Lti q = p;
  q.a = pm * p.a * pm.transpose();
  q.b = pm * p.b;
  q.c = p.c * pm.transpose();
  for (int i = 0; i < n; ++i) q.states[perm[i]] = p.states[i], q.state_groups[perm[i]] = p.state_groups[i];
  const Lti cl1 = closeLoop(zeroOrderHold(p, ls.ts), ls.controllers_discrete, ls.model->layout(), ls.suffixes);
  const Lti cl2 = closeLoop(zeroOrderHold(q, ls.ts), ls.controllers_discrete, ls.model->layout(), ls.suffixes);
  const ModeSet m1 = modes(cl1), m2 = modes(cl2);
  ASSERT_EQ(m1.modes.size(), m2.modes.size());
  for (const Mode& a : m1.modes) {
    const Mode* best = nullptr;
    for (const Mode& b : m2.modes)
      if (!best || std::abs(a.pole - b.pole) < std::abs(a.pole - best->pole)) best = &b;
    EXPECT_LT(std::abs(a.pole - best->pole), 1e-9) << a.pole;
    EXPECT_EQ(a.families.front().first, best->families.front().first) << a.pole;
  }
  EXPECT_EQ(m1.stable, m2.stable);
}

TEST(AnalysisModes, ParticipationNamesTheCoordinates) {
  EXPECT_EQ(groupFamily("module 1L bounce"), "module bounce");
  EXPECT_EQ(groupFamily("unit 1L_front controller integral"), "controller integral");
  EXPECT_EQ(groupFamily("body pitch"), "body pitch");
  // Two decoupled oscillators: each mode lives in its own group.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(4, 4);
  a(0, 1) = 1, a(1, 0) = -100, a(1, 1) = -2;   // 1.6 Hz, zeta 0.1
  a(2, 3) = 1, a(3, 2) = -1e4, a(3, 3) = -20;  // 15.9 Hz, zeta 0.1
  Lti s = siso(a, Eigen::MatrixXd::Zero(4, 1), Eigen::MatrixXd::Zero(1, 4), 0.0);
  s.state_groups = {"module 1L bounce", "module 1L bounce", "body pitch", "body pitch"};
  const ModeSet m = modes(s);
  ASSERT_EQ(m.modes.size(), 2u);
  EXPECT_NEAR(m.modes[0].natural_hz, 10.0 / (2 * std::numbers::pi), 1e-9);
  EXPECT_NEAR(m.modes[0].damping, 0.1, 1e-9);
  EXPECT_EQ(m.modes[0].groups.front().first, "module 1L bounce");
  EXPECT_NEAR(m.modes[0].groups.front().second, 1.0, 1e-12);
  EXPECT_EQ(m.modes[1].families.front().first, "body pitch");
  EXPECT_TRUE(m.stable);
  // The same block discretised: the continuous equivalents come back.
  const ModeSet md = modes(zeroOrderHold(s, 1e-3));
  EXPECT_NEAR(md.modes[1].natural_hz, 100.0 / (2 * std::numbers::pi), 1e-9);
  EXPECT_NEAR(md.modes[1].damping, 0.1, 1e-9);
}

// L(s) = 2 / (s (s + 1) (s + 2)): phase crossover at sqrt(2) rad/s, gain margin 6/2 = 3; the
// gain crossover solves w^2 (w^2 + 1)(w^2 + 4) = 4, PM = 180 - 90 - atan(w) - atan(w / 2).
TEST(AnalysisMargins, TextbookLoop) {
  const Lti l = transfer({2.0}, {1.0, 3.0, 2.0, 0.0});
  const Margins m = margins(l, 1e-3, 1e2);
  EXPECT_TRUE(m.closed_loop_stable);
  EXPECT_NEAR(m.gain_up, 3.0, 1e-9);
  EXPECT_NEAR(m.gain_up_hz * 2 * std::numbers::pi, std::sqrt(2.0), 1e-9);
  EXPECT_EQ(m.gain_down, 0.0);
  double lo = 0.1, hi = 2.0;
  for (int i = 0; i < 200; ++i) {
    const double w = 0.5 * (lo + hi), v = w * w * (w * w + 1) * (w * w + 4) - 4.0;
    (v > 0 ? hi : lo) = w;
  }
  const double wc = 0.5 * (lo + hi);
  const double pm = 90.0 - (std::atan(wc) + std::atan(wc / 2.0)) * 180.0 / std::numbers::pi;
  EXPECT_NEAR(m.phase_deg, pm, 1e-7);
  EXPECT_NEAR(m.phase_hz * 2 * std::numbers::pi, wc, 1e-9);
  EXPECT_NEAR(m.delay_s, pm * std::numbers::pi / 180.0 / wc, 1e-8);
  // M_s against a dense independent scan of |1 / (1 + L(jw))|.
  double ms = 0.0;
  for (int i = 0; i <= 200000; ++i) {
    const double w = 1e-2 * std::pow(1e4, i / 200000.0);
    const std::complex<double> s(0.0, w);
    ms = std::max(ms, 1.0 / std::abs(1.0 + 2.0 / (s * (s + 1.0) * (s + 2.0))));
  }
  EXPECT_NEAR(m.ms, ms, 1e-6 * ms);
  // Gain 6.5 > 6: unstable.
  Lti u = l;
  u.c *= 3.25;
  EXPECT_FALSE(margins(u, 1e-3, 1e2).closed_loop_stable);
}

// The PD-stabilised unstable magnet L(s) = (kp + kd s) / (s^2 - a^2): stable for k kp > a^2,
// so the gain can be reduced by a^2 / kp (at omega = 0) and raised without limit.
TEST(AnalysisMargins, UnstableOpenLoop) {
  const double a2 = 1962.0, kp = 5000.0, kd = 60.0;
  const Lti l = transfer({kd, kp}, {1.0, 0.0, -a2});
  const Margins m = margins(l, 1e-3, 1e3);
  EXPECT_TRUE(m.closed_loop_stable);
  EXPECT_NEAR(m.gain_down, a2 / kp, 1e-12);
  EXPECT_EQ(m.gain_down_hz, 0.0);
  EXPECT_TRUE(std::isinf(m.gain_up));
  // Gain crossover where |kp + j kd w| = w^2 + a^2.
  double lo = 1.0, hi = 1e3;
  for (int i = 0; i < 200; ++i) {
    const double w = 0.5 * (lo + hi);
    (std::hypot(kp, kd * w) > w * w + a2 ? lo : hi) = w;
  }
  const double wc = 0.5 * (lo + hi);
  const double phase = std::atan2(kd * wc, kp) - std::numbers::pi;  // of L at wc
  EXPECT_NEAR(m.phase_deg, (std::numbers::pi - std::abs(phase)) * 180.0 / std::numbers::pi, 1e-7);
}

// The discrete loop's margins: a pure gain k z^-1 (one sample of delay): unit crossover
// nowhere for k < 1; for k = 0.5 the gain margin is 2 at Nyquist (L(-1) = -0.5).
TEST(AnalysisMargins, DiscreteLoopUpToNyquist) {
  const double ts = 1e-3;
  const Lti l = siso(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Constant(1, 1, 0.5),
                     0.0, ts);
  const Margins m = margins(l, 1e-2);
  EXPECT_TRUE(m.closed_loop_stable);
  EXPECT_NEAR(m.gain_up, 2.0, 1e-9);
  EXPECT_NEAR(m.gain_up_hz, 0.5 / ts, 1e-6);
  EXPECT_TRUE(std::isinf(m.phase_deg));
}

}  // namespace
}  // namespace maglev::analysis
