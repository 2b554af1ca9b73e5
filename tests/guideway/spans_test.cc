// The elastic guideway (SPEC 12; guideway/spans.h, docs/guideway.md): the modal frequencies'
// closed form; a constant force crossing a span against the analytic modal solution and, at a
// crawl, the static influence line; the free vibration of a span the load has left; the work of
// a moving force equal to the modal energy it puts in; the parked vehicle's static midspan
// deflection against the beam formula for its coil loads; a very stiff girder against the
// rigid guideway; the run's energy balance; bad guideway keys.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <boost/numeric/odeint/algebra/array_algebra.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

#include "maglev/guideway/spans.h"
#include "maglev/io/config.h"
#include "maglev/sim/run.h"
#include "support/test_support.h"

namespace maglev {
namespace {

using guideway::Spans;
using State = std::array<double, Spans::kStates>;

/// A measured figure for RecordProperty, to four significant digits.
std::string sig(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

std::string source(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }

const std::vector<double>& column(const sim::RunResult& r, const std::string& name) {
  const auto it = std::find(r.columns.begin(), r.columns.end(), name);
  if (it == r.columns.end()) throw std::runtime_error("no column " + name);
  return r.series[static_cast<std::size_t>(it - r.columns.begin())];
}

sim::RunResult run(const Scenario& sc) {
  sim::RunOptions opt;
  opt.keep_series = true;
  return sim::runScenario(sc, opt);
}

/// A load of one point (what guideway::Spans needs of a plant: its coils' offsets and static
/// load); the force it puts on the girder is given to derivativeFromLoads.
struct PointLoad {
  static constexpr int kCoils = 1;
  double load = 1.0e5;
  double coilOffset(int) const { return 0.0; }
  double staticLoadPerCoil() const { return load; }
};

/// A scenario whose reference point moves at `v` from the first pier at t = 0.
Scenario crossing(double v, int modes, double zeta, std::int64_t count, double dt = 1e-4) {
  Scenario sc;
  sc.sim.dt = dt;
  sc.guideway.type = "spans";
  sc.guideway.modes = modes;
  sc.guideway.damping_ratio = zeta;
  sc.guideway.span_count = count;
  sc.track.speed = v;
  sc.track.start_time = 0.0;
  sc.track.start_position = 0.0;
  return sc;
}

/// Integrates the guideway alone under the constant point force `p` as the chain loop does
/// (its step: enter, beginStep, the first stage, record, the three later RK4 stages' loads,
/// endStep's exact modal transition), calling `each(t, g, data)` at every step.
template <class Each>
void integrate(const Spans& gw, double p, double dt, double t_end, Each&& each) {
  State g{}, dg{};
  Spans::Data d;
  const double load[guideway::kMaxPositions] = {p};
  const auto steps = static_cast<long>(std::llround(t_end / dt));
  for (long n = 0; n <= steps; ++n) {
    const double t = static_cast<double>(n) * dt;
    gw.enter(t, t + dt, g.data(), d);
    gw.beginStep(t, g.data(), d);
    gw.firstStageFrom(t, g.data(), load, dg.data(), d);
    gw.record(t, g.data(), dg.data(), true, d);
    each(t, gw.current(g.data(), d), d);
    if (n == steps) break;
    for (const double ts : {t + 0.5 * dt, t + 0.5 * dt, t + dt}) gw.stageLoadsFrom(ts, load, d);
    gw.endStep(t, dt, n + 1 == steps, g.data(), d);
  }
}

/// The analytic midspan deflection of a damped simply supported beam (N modes) under a
/// constant force P entering at t = 0 with speed v, at rest before, while the force is on it
/// (0 <= t <= L/v): q_n'' + 2 zeta w q_n' + w^2 q_n = (2P/(mu L)) sin(W t), W = n pi v / L.
double analyticMidspan(const guideway::SpanModel& m, double p, double v, double t) {
  double w = 0.0;
  for (int n = 1; n <= m.modes; ++n) {
    const double om = m.omega[n - 1], big = n * std::numbers::pi * v / m.length;
    // The modal load 2 P / (mu L) from the keys (not from the model's own factor).
    const double z = m.damping_ratio, wd = om * std::sqrt(1.0 - z * z), f = 2.0 * p / (m.mass_per_length * m.length);
    const double den = (om * om - big * big) * (om * om - big * big) + (2.0 * z * om * big) * (2.0 * z * om * big);
    const double a = f * (om * om - big * big) / den, b = -f * 2.0 * z * om * big / den;
    const double c1 = -b, c2 = (z * om * c1 - a * big) / wd;
    const double q = a * std::sin(big * t) + b * std::cos(big * t) +
                     std::exp(-z * om * t) * (c1 * std::cos(wd * t) + c2 * std::sin(wd * t));
    w += q * std::sin(n * std::numbers::pi / 2.0);
  }
  return w;
}

TEST(Spans, ModalFrequenciesAreTheClosedForm) {
  // omega_n = (n pi / L)^2 sqrt(EI / mu); SPEC 12's defaults give f_1 = 5.6 Hz.
  GuidewayParams p;
  const auto m = guideway::spanModelOf(p);
  for (int n = 1; n <= guideway::kMaxModes; ++n) {
    const double k = n * std::numbers::pi / 25.0;
    EXPECT_NEAR(m.omega[n - 1], k * k * std::sqrt(2.5e10 / 5000.0), 1e-12 * m.omega[n - 1]) << n;
    if (n == 1) RecordProperty("relative_difference_mode1", sig(m.omega[0] / (k * k * std::sqrt(2.5e10 / 5000.0)) - 1.0));
  }
  EXPECT_NEAR(m.frequencyHz(1), 5.6199, 1e-4);
  p.span_length = 32.0, p.mass_per_length = 7000.0, p.bending_stiffness = 4e10;
  const auto m2 = guideway::spanModelOf(p);
  EXPECT_NEAR(m2.omega[2], std::pow(3.0 * std::numbers::pi / 32.0, 2) * std::sqrt(4e10 / 7000.0), 1e-9);
  // And the frequencies a run reports are these.
  Scenario sc = loadScenario(source("scenarios/single_point_pid_sine.toml"),
                             {"guideway.type=spans", "guideway.first_pier=-60", "sim.duration=0.05", "sim.metrics_from=0"});
  const auto r = run(sc);
  const auto& f = r.report["metrics"]["guideway"]["frequencies_hz"];
  ASSERT_EQ(f.size(), 5u);
  for (int n = 1; n <= 5; ++n) EXPECT_DOUBLE_EQ(f[n - 1].get<double>(), m.frequencyHz(n));
}

TEST(Spans, ConstantForceCrossingASpanMatchesTheModalSeries) {
  // 100 kN at 40 m/s over two 25-m spans (alpha = v / (2 L f_1) = 0.14), 5 modes, 2 % damping:
  // each span's midspan deflection while the force is on it, against the closed-form solution
  // (span 1, entered at rest at t = L / v, checks the odd spans' shapes).
  const double v = 40.0, p = 1.0e5, dt = 1e-4;
  const Scenario sc = crossing(v, 5, 0.02, 2);
  const Spans gw(sc, PointLoad{p});
  const auto& m = gw.model();
  const double t1 = m.length / v;
  double worst = 0.0, peak = 0.0;
  int checked = 0;
  integrate(gw, p, dt, 2.0 * t1, [&](double t, const double* g, const Spans::Data& d) {
    const int k = t < t1 ? 0 : 1;
    ASSERT_EQ(d.live[k].index, k);
    const double sim = gw.midspan(g + Spans::index(k, 0));
    const double ref = analyticMidspan(m, p, v, t - k * t1);
    worst = std::max(worst, std::abs(sim - ref));
    peak = std::max(peak, std::abs(ref));
    checked += k;
  });
  EXPECT_GT(checked, 5000);
  EXPECT_GT(peak, 1.05 * p * guideway::midspanInfluence(m.length, m.bending_stiffness, 12.5));
  EXPECT_LT(worst / peak, 1e-3) << "largest difference " << worst << " m of " << peak << " m";
  RecordProperty("relative_difference", sig(worst / peak));
}

// The accessors the linear analysis names the guideway's states by (spans.h): q and q' of
// (slot, mode), the modal states that can move, the span each slot holds.
TEST(Spans, StateAccessorsNameTheModalStates) {
  const Scenario sc = crossing(10.0, 3, 0.02, 0);
  const Spans gw(sc, PointLoad{});
  EXPECT_EQ(gw.modesInUse(), 3);
  EXPECT_EQ(gw.modalStatesInUse(), 2 * guideway::kLoaded * 3);
  std::vector<int> seen;
  for (int j = 0; j < guideway::kLoaded; ++j)
    for (int n = 0; n < guideway::kMaxModes; ++n) {
      EXPECT_EQ(Spans::stateIndex(j, n, false), Spans::index(j, n));
      EXPECT_EQ(Spans::stateIndex(j, n, true), Spans::index(j, n) + Spans::kModal);
      seen.push_back(Spans::stateIndex(j, n, false));
      seen.push_back(Spans::stateIndex(j, n, true));
    }
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end());  // distinct
  EXPECT_LT(seen.back(), Spans::kWork);
  // The point load enters span 0, then span 1 (slot 1) after one span length.
  State g{};
  Spans::Data d;
  for (int j = 0; j < guideway::kLoaded; ++j) EXPECT_EQ(Spans::spanInSlot(d, j), -1);
  gw.enter(0.0, 1e-3, g.data(), d);
  EXPECT_EQ(Spans::spanInSlot(d, Spans::slotOf(0)), 0);
  const double t1 = gw.model().length / 10.0 + 0.01;
  gw.enter(t1, t1 + 1e-3, g.data(), d);
  EXPECT_EQ(Spans::spanInSlot(d, Spans::slotOf(1)), 1);
  EXPECT_EQ(Spans::spanInSlot(d, Spans::slotOf(0)), 0);  // left behind, still in the state
}

// The girder step (docs/guideway.md "Integration"): 1 ms, shortened so that the highest mode
// turns by at most 1 rad in it; a coil reaching a pier ends it early (the crossing test above
// runs through such ends), so do the run's last step and a span's entry.
TEST(Spans, GirderStepIsAMillisecondUnlessAModeIsFast) {
  EXPECT_EQ(Spans(crossing(10.0, 5, 0.02, 0), PointLoad{}).girderStride(), 10);  // omega_5 h = 0.88
  EXPECT_EQ(Spans(crossing(10.0, 8, 0.02, 0), PointLoad{}).girderStride(), 4);   // omega_8 = 2260 rad/s
  EXPECT_EQ(Spans(crossing(10.0, 5, 0.02, 0, 1e-3), PointLoad{}).girderStride(), 1);
  Scenario stiff = crossing(10.0, 1, 0.02, 0);
  stiff.guideway.bending_stiffness = 4e14;  // 711 Hz
  EXPECT_EQ(Spans(stiff, PointLoad{}).girderStride(), 2);
}

/// A track for plant::TrackCache that counts its samples: one coil, a rail rising 1 mm/s.
struct CountingTrack {
  using Sample = plant::TrackSample<1>;
  mutable int samples = 0;
  void trackSample(double t, Sample& s) const {
    ++samples;
    s.t = t;
    s.rail[0] = 1e-3 * t;
    s.rail_rate[0] = 1e-3;
  }
};

TEST(Spans, StageSamplesCarryTheDeflectionOncePerStageTimeAndGirderStep) {
  // A constant 100-kN force crossing at 10 m/s, stepped as the chain loop does; the stage
  // samples (the track sample with the deflection in its rail) read from one plant::TrackCache.
  const double p = 1.0e5, dt = 1e-4;
  const Spans gw(crossing(10.0, 5, 0.02, 0), PointLoad{p});
  ASSERT_EQ(gw.girderStride(), 10);
  State g{}, dg{};
  Spans::Data d;
  const double load[guideway::kMaxPositions] = {p};
  CountingTrack track, plain_track;  // plain: the same times through TrackCache::at
  plant::TrackCache<CountingTrack::Sample> cache, plain;
  double worst_start = 0.0, worst_inside = 0.0, largest = 0.0;
  int checked_starts = 0;
  for (long n = 0; n <= 2000; ++n) {
    const double t = static_cast<double>(n) * dt;
    gw.enter(t, t + dt, g.data(), d);
    const bool start = gw.sliceChanged(d);
    gw.beginStep(t, g.data(), d);
    const int before = track.samples;
    const auto& s = gw.stageSample(t, track, cache, d);
    plain.at(plain_track, t);
    // At a girder step's start the time's sample (the previous loop step's last stage, with the
    // old girder step's predictor) is taken again: the deflection is the exact one.
    if (start && n > 0) {
      EXPECT_EQ(track.samples, before + 1) << t;
      ++checked_starts;
    }
    std::array<double, guideway::kMaxPositions> w{}, wd{};
    gw.deflectionAt(t, gw.current(g.data(), d), w.data(), wd.data(), nullptr);
    const double dw = s.rail[0] - 1e-3 * t, dwd = s.rail_rate[0] - 1e-3;
    largest = std::max(largest, std::abs(w[0]));
    if (start) {
      worst_start = std::max({worst_start, std::abs(dw - w[0]), std::abs(dwd - wd[0]) * dt});
    } else {
      // Inside: the cubic predictor against the records' exact solution under the start's load.
      worst_inside = std::max(worst_inside, std::abs(dw - w[0]));
    }
    // The same (time, girder step) again: the same sample, not sampled or deflected twice.
    const int again = track.samples;
    const auto& s2 = gw.stageSample(t, track, cache, d);
    EXPECT_EQ(&s2, &s);
    EXPECT_EQ(track.samples, again);
    EXPECT_EQ(s2.rail[0] - 1e-3 * t, dw);
    gw.firstStageFrom(t, g.data(), load, dg.data(), d);
    gw.record(t, g.data(), dg.data(), true, d);
    if (n == 2000) break;
    for (const double ts : {t + 0.5 * dt, t + 0.5 * dt, t + dt}) {
      gw.stageSample(ts, track, cache, d);
      plain.at(plain_track, ts);
      gw.stageLoadsFrom(ts, load, d);
    }
    gw.endStep(t, dt, n + 1 == 2000, g.data(), d);
  }
  // At most the plain cache's samples (two or three per loop step: t + dt/2, and t + dt unless
  // it rounds differently from the next step's n dt) and one more at each girder step's start.
  EXPECT_LE(track.samples, plain_track.samples + checked_starts);
  EXPECT_GE(track.samples, 2 * 2000);
  EXPECT_EQ(checked_starts, 200);  // 0.2 s of 1-ms girder steps after the first, the last step's
  ASSERT_GT(largest, 1e-4);
  EXPECT_LT(worst_start, 1e-15 * 1e3 * largest);  // exact (rounding)
  EXPECT_LT(worst_inside, 1e-3 * largest);
  RecordProperty("largest_deflection_mm", sig(1e3 * largest));
  RecordProperty("start_difference_relative", sig(worst_start / largest));
  RecordProperty("inside_difference_relative", sig(worst_inside / largest));
}

TEST(Spans, CrawlingForceFollowsTheStaticInfluenceLine) {
  // At 0.5 m/s (W_1 / omega_1 = 1.8e-3) the midspan deflection is the static influence line
  // P a (3 L^2 - 4 a^2) / (48 EI) of the force's position a, to the 5 modes' truncation (7e-4
  // for a force at midspan) and the small dynamic part.
  const double v = 0.5, p = 1.0e5, dt = 1e-3;
  const Scenario sc = crossing(v, 5, 0.02, 1, dt);
  const Spans gw(sc, PointLoad{p});
  const auto& m = gw.model();
  const double peak = p * guideway::midspanInfluence(m.length, m.bending_stiffness, 12.5);
  double worst = 0.0;
  integrate(gw, p, dt, m.length / v, [&](double t, const double* g, const Spans::Data&) {
    const double a = v * t;
    if (a < 1.0 || a > m.length - 1.0) return;
    worst = std::max(worst, std::abs(gw.midspan(g) - p * guideway::midspanInfluence(m.length, m.bending_stiffness, a)));
  });
  EXPECT_LT(worst / peak, 1.5e-3) << worst;
  RecordProperty("relative_difference", sig(worst / peak));
}

TEST(Spans, WorkOfAMovingForceIsTheModalEnergyItPutsIn) {
  // Undamped girder, 200 kN crossing one span at 30 m/s: the work integral the girder steps
  // keep (sum of the exact work of their straight-line loads) equals the modal energy the force
  // leaves behind, and both equal the closed form's: each mode free of the force at t1 = L / v
  // with q = a (sin W t - (W / omega) sin omega t), q' = a W (cos W t - cos omega t),
  // a = 2 P / (mu L (omega^2 - W^2)), W = n pi v / L. Also the trapezoidal rule of the force's
  // power P w_t(x_P(t), t) over the steps' samples (the states between girder-step boundaries
  // are the records' prediction from the step's start) against that energy.
  const double v = 30.0, p = 2.0e5, dt = 1e-4;
  const Scenario sc = crossing(v, 5, 0.0, 1);
  const Spans gw(sc, PointLoad{p});
  const auto& m = gw.model();
  double work = 0.0, prev = 0.0, energy = 0.0, work_state = 0.0;
  bool first = true;
  integrate(gw, p, dt, 1.2 * m.length / v, [&](double t, const double* g, const Spans::Data&) {
    double w[guideway::kMaxPositions], wd[guideway::kMaxPositions], wt[guideway::kMaxPositions];
    gw.deflectionAt(t, g, w, wd, wt);
    const double power = p * wt[0];
    if (!first) work += 0.5 * (prev + power) * dt;
    first = false;
    prev = power;
    energy = gw.modalEnergy(g);
    work_state = g[Spans::kWork];
  });
  double closed = 0.0;
  const double t1 = m.length / v;
  for (int n = 1; n <= 5; ++n) {
    const double om = std::pow(n * std::numbers::pi / 25.0, 2) * std::sqrt(2.5e10 / 5000.0);
    const double big = n * std::numbers::pi * v / 25.0, a = 2.0 * p / (5000.0 * 25.0 * (om * om - big * big));
    const double q = a * (std::sin(big * t1) - big / om * std::sin(om * t1));
    const double qd = a * big * (std::cos(big * t1) - std::cos(om * t1));
    closed += 0.25 * 5000.0 * 25.0 * (qd * qd + om * om * q * q);
  }
  ASSERT_GT(closed, 1.0);
  EXPECT_NEAR(work_state / energy, 1.0, 1e-9);
  EXPECT_NEAR(energy / closed, 1.0, 1e-4) << energy << " J against " << closed << " J";
  EXPECT_NEAR(work / closed, 1.0, 1e-2) << work << " J against " << closed << " J";
  RecordProperty("closed_form_J", sig(closed));
  RecordProperty("energy_relative", sig(energy / closed - 1.0));
  RecordProperty("state_relative", sig(work_state / energy - 1.0));
  RecordProperty("trapezoid_relative", sig(work / closed - 1.0));
}

TEST(Spans, SpansLeftBehindVibrateFreely) {
  // A force at 40 m/s over unbounded spans: span 0 leaves the state when span 4 enters and
  // vibrates on, propagated exactly every millisecond; against an RK4 integration of span 0's
  // own modal equations (loaded while the force is on it, free after) to 1e-6 of its peak.
  const double v = 40.0, p = 1.0e5, dt = 1e-4;
  const Scenario sc = crossing(v, 5, 0.02, 0);
  const Spans gw(sc, PointLoad{p});
  const auto& m = gw.model();
  std::array<double, 10> q{};  // span 0 alone: q_1..5, then rates
  auto sys = [&](const std::array<double, 10>& x, std::array<double, 10>& dx, double t) {
    const double a = v * t;
    for (int n = 0; n < 5; ++n) {
      const double f = (a < m.length) ? p * std::sin((n + 1) * std::numbers::pi * a / m.length) : 0.0;
      dx[n] = x[5 + n];
      dx[5 + n] = 2.0 / (m.mass_per_length * m.length) * f - 2.0 * m.damping_ratio * m.omega[n] * x[5 + n] - m.omega[n] * m.omega[n] * x[n];
    }
  };
  namespace odeint = boost::numeric::odeint;
  odeint::runge_kutta4<std::array<double, 10>, double, std::array<double, 10>, double, odeint::array_algebra> rk;
  double worst = 0.0, peak = 0.0, t_prev = 0.0;
  int seen_free = 0;
  std::vector<double> ref;  // span 0's midspan deflection at every step
  integrate(gw, p, dt, 6.0 * m.length / v, [&](double t, const double*, const Spans::Data& d) {
    if (t > 0.0) rk.do_step(sys, q, t_prev, t - t_prev);
    t_prev = t;
    ref.push_back(q[0] - q[2] + q[4]);
    peak = std::max(peak, std::abs(ref.back()));
    // A free span is propagated every millisecond: compare it at its own time.
    for (int i = 0; i < d.n_free; ++i)
      if (d.free[i].record.index == 0) {
        ++seen_free;
        const auto k = static_cast<std::size_t>(std::llround(d.free[i].t / dt));
        worst = std::max(worst, std::abs(gw.midspan(d.free[i].q.data()) - ref[k]));
      }
  });
  EXPECT_GT(seen_free, 100);
  EXPECT_LT(worst, 1e-6 * peak) << worst << " of " << peak;
  RecordProperty("relative_difference", sig(worst / peak));
}

/// The vehicle parked with its centre at midspan of span 0 (25 m from 0), levitated by PIDSAT
/// on a flat track, the ideal current source.
Scenario parked(const std::vector<std::string>& more = {}) {
  std::vector<std::string> sets = {"guideway.type=spans", "track.speed=0", "track.start_position=12.5",
                                   "track.irregularity.type=none", "eddy.coils=none",
                                   "sim.duration=3", "sim.metrics_from=2", "output.every=1e-3",
                                   "output.columns=all"};
  sets.insert(sets.end(), more.begin(), more.end());
  return loadScenario(source("scenarios/paper/straight_random_pidsat.toml"), sets);
}

TEST(Spans, ParkedVehicleDeflectsTheSpanAsTheBeamFormulaSays) {
  // Damping 30 % lets the lift-off's girder transient die out within the 3 s; the static
  // midspan deflection is then sum_i F_i a_i (3 L^2 - 4 a_i^2) / (48 EI) over the 40 coil forces
  // at the end (exact beam, against 5 modes: the truncation is below 1e-4 for these loads).
  const Scenario sc = parked({"guideway.damping_ratio=0.3"});
  const auto r = run(sc);
  ASSERT_EQ(r.report["status"], "ok");
  const auto names = r.report["metrics"]["guideway"];
  double beam = 0.0;
  for (int m = 0; m < 10; ++m)
    for (int k = 0; k < 4; ++k) {
      const std::string coil = std::to_string(m / 2 + 1) + (m % 2 == 0 ? "L" : "R") + "_c" + std::to_string(k + 1);
      const double f = column(r, "force_" + coil).back();
      const double a = 12.5 + (2 - m / 2) * 2.9 + (1.5 - k) * 0.7;
      beam += f * guideway::midspanInfluence(25.0, 2.5e10, a);
    }
  const double w = column(r, "girder_deflection").back();
  EXPECT_NEAR(w / beam, 1.0, 1e-3) << w << " m against " << beam << " m";
  RecordProperty("midspan_mm", sig(w * 1e3));
  RecordProperty("relative_difference", sig(w / beam - 1.0));
  EXPECT_NEAR(beam, 2.93e-3, 0.05e-3);
  // And near the DAF's static reference (the nominal loads, each coil (m_c + 10 m_m) g / 40).
  EXPECT_NEAR(w / (names["static_midspan_mm"].get<double>() * 1e-3), 1.0, 5e-3);
  // The gap sensors see the deflection: the gaps are measured from the deflected rail.
  EXPECT_NEAR(column(r, "gap_meas_3L_front").back(), column(r, "gap_3L_front").back(), 1e-15);
  EXPECT_NEAR(column(r, "z_r_3L_front").back(), w, 0.1e-3);  // the rail under the centre unit
}

TEST(Spans, GapRateIncludesTheConvectiveTerm) {
  // At 40 m/s over deflected spans the gap rate a unit senses, which loses dw/dt = w_t + v w_x,
  // is the time derivative of its gap (central differences of the 0.1-ms rows); without the
  // convective v w_x (up to 0.01 m/s here) they would differ by far more than the tolerance.
  const Scenario sc = loadScenario(source("scenarios/paper/straight_random_pidsat.toml"),
                                   {"guideway.type=spans", "guideway.first_pier=-60", "track.irregularity.type=none",
                                    "sim.duration=2.3", "sim.metrics_from=2", "output.every=1e-4",
                                    "output.columns=gap_1L_front,gap_rate_1L_front,girder_deflection"});
  const auto r = run(sc);
  const auto& g = column(r, "gap_1L_front");
  const auto& rate = column(r, "gap_rate_1L_front");
  double worst = 0.0, largest = 0.0;
  for (std::size_t i = 20000; i + 1 < g.size(); ++i) {
    const double diff = (g[i + 1] - g[i - 1]) / 2e-4;
    worst = std::max(worst, std::abs(diff - rate[i]));
    largest = std::max(largest, std::abs(rate[i]));
  }
  ASSERT_GT(largest, 1e-3);
  EXPECT_LT(worst, 2e-3 * largest) << worst << " of " << largest;
  RecordProperty("relative_difference", sig(worst / largest));
}

TEST(Spans, VeryStiffGirderGivesTheRigidGuidewaysGaps) {
  // EI = 4e14 N m^2 (static deflection 0.19 um; 1e14 gave a largest difference of 0.95 um, too
  // near the limit), one mode (f_1 = 711 Hz, omega_1 dt = 0.45): the moving vehicle's unit gaps
  // differ from the rigid guideway's by less than 1 um throughout.
  const std::vector<std::string> base = {"sim.duration=2.5", "sim.metrics_from=2", "output.columns=gap_*"};
  Scenario rigid = loadScenario(source("scenarios/paper/straight_random_pidsat.toml"), base);
  std::vector<std::string> stiff = base;
  for (const char* s : {"guideway.type=spans", "guideway.first_pier=-60", "guideway.bending_stiffness=4e14",
                        "guideway.modes=1"})
    stiff.push_back(s);
  const auto a = run(rigid), b = run(loadScenario(source("scenarios/paper/straight_random_pidsat.toml"), stiff));
  double worst = 0.0;
  int compared = 0;
  for (std::size_t c = 0; c < a.columns.size(); ++c) {
    if (a.columns[c].rfind("gap_", 0) != 0 || a.columns[c].find("rate") != std::string::npos) continue;
    const auto& x = a.series[c];
    const auto& y = column(b, a.columns[c]);
    ASSERT_EQ(x.size(), y.size());
    for (std::size_t i = 0; i < x.size(); ++i) worst = std::max(worst, std::abs(x[i] - y[i]));
    ++compared;
  }
  EXPECT_EQ(compared, 60);  // 20 unit gaps, 40 coil gaps
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(worst, 1e-8);  // the girder is there
  RecordProperty("largest_gap_difference_um", sig(worst * 1e6));
}

TEST(Spans, RunEnergyBalanceCloses) {
  // Classic force law, undamped girder, the vehicle at 40 m/s over 25-m spans (spans leave the
  // state as it goes): the work of the coil forces on the girders = the modal energy in the
  // state + the energy the spans carried out of it (released), to integration accuracy.
  const Scenario sc = loadScenario(source("scenarios/paper/straight_random_pidsat.toml"),
                                   {"guideway.type=spans", "guideway.first_pier=-60", "guideway.damping_ratio=0",
                                    "force.model=classic", "sim.duration=3", "sim.metrics_from=2"});
  const auto r = run(sc);
  const auto& e = r.report["metrics"]["guideway"]["energy"];
  const double work = e["work_J"].get<double>();
  ASSERT_GT(work, 10.0);
  EXPECT_EQ(e["dissipated_J"].get<double>(), 0.0);
  EXPECT_GT(e["released_J"].get<double>(), 0.0);
  EXPECT_LT(std::abs(e["balance_residual_J"].get<double>()) / work, 1e-6) << e.dump();
  RecordProperty("relative_residual", sig(e["balance_residual_J"].get<double>() / work));
}

TEST(Spans, RigidByDefaultAndSpansOnlyWhenAsked) {
  // guideway.type = rigid (the default) keeps the loop of sim/simulation.h whatever the other
  // guideway keys say; spans runs in the chain and reports its metrics and columns.
  Scenario sc = loadScenario(source("scenarios/single_point_pid_sine.toml"),
                             {"sim.duration=0.05", "sim.metrics_from=0", "guideway.span_length=30"});
  EXPECT_FALSE(usesChain(sc));
  const auto a = run(sc);
  EXPECT_FALSE(a.report["metrics"].contains("guideway"));
  sc.guideway.type = "spans";
  sc.guideway.first_pier = -60.0;
  EXPECT_TRUE(usesChain(sc));
  const auto b = run(sc);
  EXPECT_EQ(b.report["run"]["loop"], "chain");
  EXPECT_EQ(b.report["metrics"]["guideway"]["span_length"], 30.0);
  EXPECT_NE(std::find(b.columns.begin(), b.columns.end(), "girder_deflection"), b.columns.end());
}

TEST(Spans, BadGuidewayKeysExitTwoAndWriteNothing) {
  using test::TempDir;
  const std::string sc = test::quote(source("scenarios/paper/straight_random_pidsat.toml"));
  struct Case {
    std::string set, expect;
  };
  const std::vector<Case> cases = {
      {"guideway.span_length=0", "guideway.span_length"},
      {"guideway.span_length=-25", "guideway.span_length"},
      {"guideway.damping_ratio=-0.01", "guideway.damping_ratio"},
      {"guideway.modes=0", "guideway.modes"},
      {"guideway.modes=9", "guideway.modes"},
      {"guideway.first_pier=5000", "lies beyond the track"},
      {"guideway.span_length=3", "too short for this vehicle"},
      {"guideway.modes=8 --set guideway.bending_stiffness=1e15", "too fast"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.set);
    const TempDir tmp;
    const auto r = test::runCommand(test::maglevCommand("run " + sc + " --out res --set guideway.type=spans --set " + c.set),
                                    tmp.path(), tmp.path() / "o", tmp.path() / "e");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(tmp.path() / "res"));
  }
  // The check's slots agree with the component's: 4.6 m spans fit the vehicle, 4.5 m do not.
  const Scenario ok = loadScenario(source("scenarios/paper/straight_random_pidsat.toml"),
                             {"guideway.type=spans", "guideway.span_length=4.6", "guideway.modes=1"});
  EXPECT_EQ(ok.guideway.span_length, 4.6);
  EXPECT_EQ(guideway::kLoaded, 4);
  EXPECT_THROW(loadScenario(source("scenarios/paper/straight_random_pidsat.toml"),
                            {"guideway.type=spans", "guideway.span_length=4.5", "guideway.modes=1"}),
               ConfigError);
}

}  // namespace
}  // namespace maglev
