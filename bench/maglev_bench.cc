// Google Benchmark suite (issue 4): force law, right-hand sides, one RK4 step with the
// controllers, whole 10-s runs. `make bench` runs it; real-time factors are reported as the
// counter `rt_factor` (simulated seconds per wall second).
#include <benchmark/benchmark.h>

#include <boost/numeric/odeint/algebra/array_algebra.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

#include "maglev/control/pidsat.h"
#include "maglev/control/robust_pi.h"
#include "maglev/guideway/spans.h"
#include "maglev/io/config.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/single_point.h"
#include "maglev/plant/vehicle.h"
#include "maglev/sim/run.h"
#include "maglev/track/random_profile.h"
#include "maglev/track/track.h"

namespace {

using namespace maglev;

std::string paper(const std::string& name) {
  return std::string(MAGLEV_SOURCE_DIR) + "/scenarios/paper/" + name + ".toml";
}

void BM_ForceOneCoil(benchmark::State& st) {
  magnet::LevitationForce f(ForceParams{});
  double gap = 0.0095, cur = 43.0, acc = 0.0;
  for (auto _ : st) {
    acc += f.force(gap, cur, 0.8);
    gap += 1e-9;
    benchmark::DoNotOptimize(acc);
  }
}
BENCHMARK(BM_ForceOneCoil);

/// Runs `plant` from its initial state (on the skids) for `seconds` under PIDSAT, as sim::simulate
/// steps it (RK4, dt = Ts = 0.1 ms): x and cur are then a levitated operating point.
template <class Plant>
void levitate(const Scenario& sc, const Plant& plant, double seconds, typename Plant::State& x,
              typename Plant::Currents& cur) {
  std::vector<control::PidSat> ctrls;
  for (int u = 0; u < Plant::kUnits; ++u)
    ctrls.emplace_back(sc.controller.pidsat, sc.controller.current_max, sc.sim.target_gap,
                       plant.feedforwardCurrent(), sc.sim.control_period);
  namespace odeint = boost::numeric::odeint;
  odeint::runge_kutta4<typename Plant::State, double, typename Plant::State, double,
                       odeint::array_algebra>
      stepper;
  typename Plant::State dx{};
  typename Plant::Workspace ws, stage;
  std::array<control::Measurement, Plant::kUnits> meas;
  plant::TrackCache<typename Plant::Sample> track;
  auto sys = [&](const typename Plant::State& xs, typename Plant::State& d, double ts) {
    plant.kinematics(xs, track.at(plant, ts), stage);
    plant.dynamics(ts, xs, cur, stage, d, false);
  };
  x = plant.initialState();
  const auto steps = std::llround(seconds / sc.sim.dt);
  for (long long n = 0; n < steps; ++n) {
    const double t = static_cast<double>(n) * sc.sim.dt;
    plant.kinematics(x, track.at(plant, t), ws);
    plant.senseFrom(t, ws, meas);
    for (int u = 0; u < Plant::kUnits; ++u) cur[u] = ctrls[u].update(meas[u]);
    plant.dynamics(t, x, cur, ws, dx, true);
    stepper.do_step(sys, x, dx, t, sc.sim.dt);
  }
}

/// The right-hand side at the initial state on the skids (`levitated` false: the figures of
/// earlier sessions) or at the operating point after 2 s of levitation (`levitated` true: no
/// contact, the currents near the feedforward, as in most of a run).
template <class Plant>
void rhs(benchmark::State& st, const std::string& file, bool levitated = false) {
  const Scenario sc = loadScenario(file);
  magnet::LevitationForce force(sc.force);
  track::Track trk(sc.track, -50.0, 500.0);
  Plant plant(sc, force, trk);
  auto x = plant.initialState();
  typename Plant::State dx;
  typename Plant::Currents cur;
  cur.fill(plant.feedforwardCurrent());
  if (levitated) levitate(sc, plant, 2.0, x, cur);
  typename Plant::Workspace ws;
  long n = 0;
  for (auto _ : st) {
    // Times 2..10 s over and over: the coils stay on the sampled track (positions past its end
    // read a zero profile, which would make the track part look free).
    const double t = 2.0 + static_cast<double>(n++ % 80000) * 1e-4;
    plant.kinematics(t, x, ws);
    plant.dynamics(t, x, cur, ws, dx, false);
    benchmark::DoNotOptimize(dx);
  }
}
void BM_RhsSinglePoint(benchmark::State& st) {
  rhs<plant::SinglePoint>(st, std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_pid_sine.toml");
}
void BM_RhsVehicle(benchmark::State& st) { rhs<plant::Vehicle>(st, paper("straight_random_pidsat")); }
void BM_RhsSinglePointLevitated(benchmark::State& st) {
  rhs<plant::SinglePoint>(st, std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_pid_sine.toml", true);
}
void BM_RhsVehicleLevitated(benchmark::State& st) {
  rhs<plant::Vehicle>(st, paper("straight_random_pidsat"), true);
}
BENCHMARK(BM_RhsSinglePoint);
BENCHMARK(BM_RhsVehicle);
BENCHMARK(BM_RhsSinglePointLevitated);
BENCHMARK(BM_RhsVehicleLevitated);

void BM_Rk4StepVehicleWithControllers(benchmark::State& st) {
  const Scenario sc = loadScenario(paper("straight_random_pidsat"));
  magnet::LevitationForce force(sc.force);
  track::Track trk(sc.track, -50.0, 500.0);
  plant::Vehicle plant(sc, force, trk);
  std::vector<control::PidSat> ctrls;
  for (int u = 0; u < plant::Vehicle::kUnits; ++u)
    ctrls.emplace_back(sc.controller.pidsat, 100.0, 0.01, plant.feedforwardCurrent(), 1e-4);
  namespace odeint = boost::numeric::odeint;
  odeint::runge_kutta4<plant::Vehicle::State, double, plant::Vehicle::State, double,
                       odeint::array_algebra>
      stepper;
  auto x = plant.initialState();
  plant::Vehicle::State dx;
  plant::Vehicle::Currents cur{};
  plant::Vehicle::Workspace ws, stage;
  std::array<control::Measurement, plant::Vehicle::kUnits> meas;
  plant::TrackCache<plant::Vehicle::Sample> track;  // as in sim::simulate
  auto sys = [&](const plant::Vehicle::State& xs, plant::Vehicle::State& d, double ts) {
    plant.kinematics(xs, track.at(plant, ts), stage);
    plant.dynamics(ts, xs, cur, stage, d, false);
  };
  long n = 0;
  for (auto _ : st) {
    const double t = static_cast<double>(n++ % 100000) * 1e-4;  // 0..10 s: on the track
    plant.kinematics(x, track.at(plant, t), ws);
    plant.senseFrom(t, ws, meas);
    for (int u = 0; u < plant::Vehicle::kUnits; ++u) cur[u] = ctrls[u].update(meas[u]);
    plant.dynamics(t, x, cur, ws, dx, true);
    stepper.do_step(sys, x, dx, t, 1e-4);
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_Rk4StepVehicleWithControllers);

// The elastic guideway's work in one RK4 step of the vehicle (SPEC 12): four deflections and
// four modal derivatives at the step's three distinct times (two new mode-shape samples),
// with the vehicle's 20 coil positions on two 25-m spans.
void BM_SpansStepVehicle(benchmark::State& st) {
  Scenario sc = loadScenario(paper("straight_random_pidsat"), {"guideway.type=spans"});
  magnet::LevitationForce force(sc.force);
  track::Track trk(sc.track, -50.0, 500.0);
  plant::Vehicle plant(sc, force, trk);
  guideway::Spans gw(sc, plant);
  std::array<double, guideway::Spans::kStates> g{}, dg{};
  for (int j = 0; j < guideway::kLoaded; ++j)
    for (int n = 0; n < 5; ++n) g[guideway::Spans::index(j, n)] = 1e-3 / (n + 1), g[guideway::Spans::kModal + guideway::Spans::index(j, n)] = 1e-3;
  std::array<double, guideway::kMaxPositions> w{}, wd{}, load{};
  load.fill(13130.0);
  long k = 0;
  for (auto _ : st) {
    // The reference point crosses the pier at 0 + 12.5 m: coils on two spans.
    const double t = 1.0 + 0.3125 + static_cast<double>(k++ % 1000) * 1e-4;
    for (const double ts : {t, t + 0.5e-4, t + 0.5e-4, t + 1e-4}) {
      gw.deflectionAt(ts, g.data(), w.data(), wd.data(), nullptr);
      gw.derivativeFromLoads(ts, g.data(), load.data(), dg.data());
    }
    benchmark::DoNotOptimize(dg);
    benchmark::DoNotOptimize(w);
  }
}
BENCHMARK(BM_SpansStepVehicle);

// One track sample of the vehicle on the random track (rails under its 20 coil positions, the
// levelling), as a step takes twice: profile held whole, and streamed (what runs whose profile
// exceeds Track::kWholeProfileNodes get), at the positions a 40 m/s run passes.
void trackSample(benchmark::State& st, std::size_t whole_limit) {
  const Scenario sc = loadScenario(paper("straight_random_pidsat"));
  magnet::LevitationForce force(sc.force);
  track::Track trk(sc.track, -50.0, 500.0, whole_limit);
  plant::Vehicle plant(sc, force, trk);
  plant::Vehicle::Sample smp;
  long n = 0;
  for (auto _ : st) {
    plant.trackSample(static_cast<double>(n++ % 200000) * 0.5e-4, smp);
    benchmark::DoNotOptimize(smp.rail.data());
  }
}
void BM_TrackSampleVehicleRandomWhole(benchmark::State& st) {
  trackSample(st, track::Track::kWholeProfileNodes);
}
void BM_TrackSampleVehicleRandomStreamed(benchmark::State& st) { trackSample(st, 0); }
BENCHMARK(BM_TrackSampleVehicleRandomWhole);
BENCHMARK(BM_TrackSampleVehicleRandomStreamed);

// Whole runs. One untimed run first fills the per-process caches (the random profile's
// synthesis, BM_RandomProfileSynthesis, and the beta1 design rule), as in `reproduce` and sweeps,
// where they are paid once per distinct configuration.
void runCase(benchmark::State& st, const std::string& file, const std::vector<std::string>& sets = {},
             bool force_chain = false) {
  const Scenario sc = loadScenario(file, sets);
  sim::RunOptions opt;  // no files: the simulation, metrics and events only
  opt.force_chain = force_chain;
  benchmark::DoNotOptimize(sim::runScenario(sc, opt).report);
  double simulated = 0.0;
  for (auto _ : st) {
    const auto r = sim::runScenario(sc, opt);
    simulated += sc.sim.duration;
    benchmark::DoNotOptimize(r.report);
  }
  st.counters["rt_factor"] = benchmark::Counter(simulated, benchmark::Counter::kIsRate);
}
void BM_Run10sStraightRandomPidsat(benchmark::State& st) { runCase(st, paper("straight_random_pidsat")); }
void BM_Run10sStraightRandomRobustPi(benchmark::State& st) { runCase(st, paper("straight_random_robustpi")); }
// The levitation chain (issue 17): the same 10-s run with the coil, chopper and PI current loop
// and the real sensors (noise on every gap, accelerometer and current sensor, the observer's
// rate). Budget: at most 1.5x BM_Run10sStraightRandomPidsat (docs/performance.md).
void BM_Run10sStraightRandomPidsatCoilRealSensors(benchmark::State& st) {
  runCase(st, paper("straight_random_pidsat"),
          {"actuator.type=coil", "sensor.type=real", "sensor.rate=observer"});
}
void BM_Run10sStraightRandomPidsatCoil(benchmark::State& st) {
  runCase(st, paper("straight_random_pidsat"), {"actuator.type=coil"});
}
void BM_Run10sStraightRandomPidsatRealSensors(benchmark::State& st) {
  runCase(st, paper("straight_random_pidsat"), {"sensor.type=real", "sensor.rate=observer"});
}
// The same 10-s PIDSAT run on the elastic guideway (SPEC 12; docs/guideway.md): 25-m spans
// from 60 m behind the start, so that the vehicle is on spans all the run (about 18 spans),
// and the rigid run in the chain loop (the loop the spans run in, with its guideway empty).
void BM_Run10sStraightRandomPidsatSpans(benchmark::State& st) {
  runCase(st, paper("straight_random_pidsat"), {"guideway.type=spans", "guideway.first_pier=-60"});
}
void BM_Run10sStraightRandomPidsatChain(benchmark::State& st) {
  runCase(st, paper("straight_random_pidsat"), {}, true);
}
// Real sensors with the difference estimator: nobody reads the accelerometer or the current
// sensor (PIDSAT, ideal actuator), so they are not sampled; ...Sampled records their columns,
// which makes the loop sample them (one more plant evaluation and two noise draws per unit per
// sample: the work every real-sensor run did before).
void BM_Run10sStraightRandomPidsatRealSensorsDifference(benchmark::State& st) {
  runCase(st, paper("straight_random_pidsat"), {"sensor.type=real", "sensor.rate=difference"});
}
void BM_Run10sStraightRandomPidsatRealSensorsDifferenceSampled(benchmark::State& st) {
  runCase(st, paper("straight_random_pidsat"),
          {"sensor.type=real", "sensor.rate=difference", "output.columns=default,accel_meas_*,current_meas_*"});
}
void BM_Run5sSinglePointPidsat(benchmark::State& st) {
  runCase(st, std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_pid_sine.toml");
}
// The random profile of the straight case (2000 harmonics on the grid its 10-s run traverses).
void BM_RandomProfileSynthesis(benchmark::State& st) {
  const Scenario sc = loadScenario(paper("straight_random_pidsat"));
  const auto& ir = sc.track.irregularity;
  const track::RandomProfileSpec spec{ir.psd_av, ir.psd_omega_c, ir.psd_omega_r, ir.wavelength_min,
                                      ir.wavelength_max, static_cast<int>(ir.bands),
                                      static_cast<std::uint64_t>(ir.seed), ir.grid, ir.amplitude};
  const double reach = plant::Vehicle::reach(sc);
  for (auto _ : st) {
    auto p = track::synthesizeRandomProfile(spec, 0.0, sc.track.speed * sc.sim.duration + 2.0 * reach);
    benchmark::DoNotOptimize(p.z.data());
  }
}
BENCHMARK(BM_RandomProfileSynthesis)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Run10sStraightRandomPidsat)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomRobustPi)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomPidsatSpans)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomPidsatChain)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run5sSinglePointPidsat)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomPidsatCoilRealSensors)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomPidsatCoil)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomPidsatRealSensors)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomPidsatRealSensorsDifference)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Run10sStraightRandomPidsatRealSensorsDifferenceSampled)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
