#pragma once
/// The simulation loop (STYLE: sense, control, actuate, integrate, record), generic over the
/// plant and the controller type. Fixed-step RK4 (boost::numeric::odeint::runge_kutta4 on a
/// fixed-size std::array state); controllers sampled every control period and held in between
/// (zero-order hold); events checked at step boundaries; the time of step n is n*dt exactly.

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <type_traits>
#include <vector>

#include <boost/numeric/odeint/algebra/array_algebra.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

#include "maglev/control/controller.h"
#include "maglev/io/scenario.h"
#include "maglev/metrics/run_metrics.h"
#include "maglev/plant/common.h"
#include "maglev/sim/checks.h"
#include "maglev/sim/events.h"

namespace maglev::sim {

/// How a run ended.
enum class RunStatus { ok, diverged, interrupted };

/// A state component, derivative or current whose magnitude exceeds this (or is not finite) is a
/// divergence: event `non_finite`, status diverged. No physical quantity of these plants comes
/// near it (in SI units), and below it the metrics' sums of squares and the Sperling index's
/// cubes cannot overflow, so a diverged run's metrics are finite numbers, never NaN or Inf.
inline constexpr double kDivergenceBound = 1e30;

/// Everything accumulated over the metrics window.
template <int NUnits>
struct WindowAccumulator {
  // Per unit, as metrics::Stat accumulates them, in arrays so that the step's update
  // vectorises: the largest |e| and the sum of e^2 of the gap error, the same of the current,
  // and the steps at a current limit. Every unit gets one value per window step (`steps`).
  std::array<double, NUnits> err_max{}, err_sq{}, cur_max{}, cur_sq{};
  std::array<long long, NUnits> at_limit{};
  /// Unit u's statistics over the window.
  metrics::UnitStats unit(int u) const {
    metrics::UnitStats s;
    s.error.max_abs = err_max[u], s.error.sum_sq = err_sq[u], s.error.n = steps;
    s.current.max_abs = cur_max[u], s.current.sum_sq = cur_sq[u], s.current.n = steps;
    s.steps_at_limit = at_limit[u];
    return s;
  }
  metrics::Stat magnet_accel, magnet_accel_raw;
  // Row-rate accelerations for the Sperling index (curve-subtracted and raw).
  std::array<std::vector<double>, 3> body, body_raw;
  std::vector<double> magnet_rows;
  double t_first = -1.0, t_last = -1.0;
  long long steps = 0;
};

namespace detail {

/// A run's step size and count, control and row strides (in steps), the metrics window's start
/// (half a step early, so that the step at metrics_from is in), target gap and current limit:
/// what both loops (this one and sim/chain.h's) read from the scenario.
struct LoopTiming {
  double dt;
  std::int64_t n_steps, ctrl_stride, row_stride;
  double from, target, current_max;
};

/// The scenario's LoopTiming; reserves the window's rows in `acc` (no allocation per step).
template <class Acc>
LoopTiming loopTiming(const Scenario& sc, Acc& acc) {
  const double dt = sc.sim.dt;
  const std::int64_t n_steps = std::llround(sc.sim.duration / dt);
  const std::int64_t row_stride = std::max<std::int64_t>(1, std::llround(sc.output.every / dt));
  const std::int64_t window_rows = (n_steps - std::llround(sc.sim.metrics_from / dt)) / row_stride + 2;
  for (auto& v : acc.body) v.reserve(static_cast<std::size_t>(std::max<std::int64_t>(window_rows, 0)));
  acc.magnet_rows.reserve(static_cast<std::size_t>(std::max<std::int64_t>(window_rows, 0)));
  return {dt, n_steps, std::max<std::int64_t>(1, std::llround(sc.sim.control_period / dt)), row_stride,
          sc.sim.metrics_from - 0.5 * dt, sc.sim.target_gap, sc.controller.current_max};
}

/// The events of one step boundary (SPEC 4; sim/events.h): contacts, deep saturation and out of
/// fit per coil, the current limits per unit (of `current`). Skipped when nothing is on and no
/// episode is open (the usual case: the marks would change nothing).
template <class Plant>
void markStepEvents(EventLog& events, const typename Plant::Workspace& ws, const double* current,
                    double current_max, double t) {
  const bool any_on = eventOn<Plant::kCoils, Plant::kUnits>(
      ws.contact.data(), ws.deep_saturation.data(), ws.out_of_fit.data(), current, current_max);
  if (!any_on && events.openEpisodes() == 0) return;
  for (int c = 0; c < Plant::kCoils; ++c) {
    events.mark(EventKind::skid_contact, c, ws.contact[c] == plant::Contact::skid, t);
    events.mark(EventKind::rail_contact, c, ws.contact[c] == plant::Contact::rail, t);
    events.mark(EventKind::deep_saturation, c, ws.deep_saturation[c], t);
    events.mark(EventKind::out_of_fit, c, ws.out_of_fit[c], t);
  }
  for (int u = 0; u < Plant::kUnits; ++u) {
    events.mark(EventKind::current_upper_limit, u, current[u] >= current_max, t);
    events.mark(EventKind::current_lower_limit, u, current[u] <= 0.0, t);
  }
}

/// The window's acceleration statistics of one step, and on row steps the rows of the Sperling
/// signals (curve-subtracted, and raw on a curve).
template <int NUnits>
void accumulateAccelerations(WindowAccumulator<NUnits>& acc, const plant::MetricSignals& ms,
                             bool row_due, bool curve) {
  acc.magnet_accel.add(ms.magnet_accel - ms.magnet_accel_geo);
  acc.magnet_accel_raw.add(ms.magnet_accel);
  if (row_due) {
    for (int i = 0; i < 3; ++i) {
      acc.body[i].push_back(ms.body_accel[i] - ms.body_accel_geo[i]);
      if (curve) acc.body_raw[i].push_back(ms.body_accel[i]);
    }
    acc.magnet_rows.push_back(ms.magnet_accel - ms.magnet_accel_geo);
  }
}

}  // namespace detail

/// Loop counters that the caller reads after the run.
struct LoopInfo {
  RunStatus status = RunStatus::ok;
  std::int64_t steps_done = 0;
  double t_end = 0.0;
};

/// Runs `plant` with one controller per unit. `row(t, x, dx, currents, ws, ms)` is called every
/// output row; `stop` (optional) is polled to interrupt; `progress` (optional) receives the
/// simulated time every 1024 steps. No heap allocation per step, except
/// in the event log when an episode is stored.
template <class Plant, class Ctrl, class RowFn>
LoopInfo simulate(const Scenario& sc, const Plant& plant, std::array<Ctrl, Plant::kUnits>& ctrls,
                  WindowAccumulator<Plant::kUnits>& acc, EventLog& events, RowFn&& row,
                  const std::atomic<bool>* stop = nullptr,
                  std::atomic<double>* progress = nullptr) {
  using State = typename Plant::State;
  using Currents = typename Plant::Currents;
  namespace odeint = boost::numeric::odeint;
  odeint::runge_kutta4<State, double, State, double, odeint::array_algebra> stepper;

  const auto [dt, n_steps, ctrl_stride, row_stride, from, target, current_max] = detail::loopTiming(sc, acc);

  State x = plant.initialState();
  State dx{};
  Currents current{};
  typename Plant::Workspace ws;
  std::array<control::Measurement, Plant::kUnits> meas;
  plant::MetricSignals ms;
  LoopInfo info;

  // The RK4 stages see the currents held over the step (scratch workspace allocated once).
  typename Plant::Workspace stage_ws;
  plant::TrackCache<typename Plant::Sample> track;
  auto system = [&](const State& xs, State& dxs, double ts) {
    plant.kinematics(xs, track.at(plant, ts), stage_ws);
    plant.dynamics(ts, xs, current, stage_ws, dxs, false);
  };

  for (std::int64_t n = 0;; ++n) {
    const double t = static_cast<double>(n) * dt;
    info.t_end = t;
    // Divergence (docs/reliability.md): the state is checked before the controllers see it, so
    // that their reported final values are those of the last good step; then the derivative and
    // the currents. The stop is at this step; its row is not recorded.
    bool diverged = detail::beyond<Plant::kStates>(x.data(), kDivergenceBound);
    if (!diverged) {
      plant.kinematics(x, track.at(plant, t), ws);
      if (n % ctrl_stride == 0) {
        plant.senseFrom(t, ws, meas);
        for (int u = 0; u < Plant::kUnits; ++u) current[u] = ctrls[u].update(meas[u]);
      }
      plant.dynamics(t, x, current, ws, dx, true);
      diverged = detail::beyond<Plant::kStates>(dx.data(), kDivergenceBound) ||
                 detail::beyond<Plant::kUnits>(current.data(), kDivergenceBound);
    }
    if (diverged) {
      info.steps_done = n;
      events.mark(EventKind::non_finite, 0, true, t);
      info.status = RunStatus::diverged;
      break;
    }

    detail::markStepEvents<Plant>(events, ws, current.data(), current_max, t);

    const bool in_window = t >= from;
    const bool row_due = n % row_stride == 0;
    if (in_window || row_due) plant.metricSignals(t, x, dx, ms);
    if (in_window) {
      if (acc.t_first < 0.0) acc.t_first = t;
      acc.t_last = t;
      ++acc.steps;
      static_assert(
          [] {
            for (int u = 0; u < Plant::kUnits; ++u)
              if (Plant::unitFirstCoil(u) != Plant::kCoilsPerUnit * u) return false;
            return true;
          }(),
          "the window statistics take unit u's coils at kCoilsPerUnit u");
      detail::unitWindow<Plant::kUnits, Plant::kCoilsPerUnit>(
          ws.gap.data(), current.data(), target, current_max,
          {acc.err_max.data(), acc.err_sq.data(), acc.cur_max.data(), acc.cur_sq.data(),
           acc.at_limit.data()});
      detail::accumulateAccelerations(acc, ms, row_due, plant.hasCurve());
    }
    if (row_due) {
      // A row function may return false when a value it would record is not finite (a derived
      // signal of a finite state): that is a divergence too, and the row is not recorded.
      if constexpr (std::is_same_v<decltype(row(t, x, dx, current, ws, ms)), bool>) {
        if (!row(t, x, dx, current, ws, ms)) {
          info.steps_done = n;
          events.mark(EventKind::non_finite, 0, true, t);
          info.status = RunStatus::diverged;
          break;
        }
      } else {
        row(t, x, dx, current, ws, ms);
      }
    }
    info.steps_done = n;
    if (n >= n_steps) break;
    if ((n & 1023) == 0) {
      if (progress) progress->store(t, std::memory_order_relaxed);
      if (stop && stop->load(std::memory_order_relaxed)) {
        info.status = RunStatus::interrupted;
        break;
      }
    }
    stepper.do_step(system, x, dx, t, dt);
  }
  events.finish(info.t_end);
  return info;
}

}  // namespace maglev::sim
