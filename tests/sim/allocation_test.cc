// The simulation step allocates nothing (issue 4): global operator new is replaced by a counting
// one, and a run twice as long must make exactly as many allocations.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "maglev/control/pidsat.h"
#include "maglev/io/config.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/vehicle.h"
#include "maglev/sim/run.h"
#include "maglev/sim/simulation.h"
#include "maglev/track/track.h"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// The nothrow form too (std::stable_sort's temporary buffer uses it): otherwise its memory comes from
// the default operator new and goes back through the free() below, which AddressSanitizer reports.
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
// (GCC 12 sees these frees beside inlined library code that allocated with the default new and
// warns; every allocation of the binary goes through the operator new above.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace {

long allocationsForRun(double duration) {
  using namespace maglev;
  Scenario sc = loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/paper/straight_random_pidsat.toml");
  sc.sim.duration = duration;
  sc.sim.metrics_from = 0.5;
  magnet::LevitationForce force(sc.force);
  track::Track trk(sc.track, -60.0, 400.0);
  plant::Vehicle plant(sc, force, trk);
  const double ff = plant.feedforwardCurrent();
  std::array<control::PidSat, plant::Vehicle::kUnits> ctrls{
#define C control::PidSat(sc.controller.pidsat, 100.0, 0.01, ff, 1e-4)
      C, C, C, C, C, C, C, C, C, C, C, C, C, C, C, C, C, C, C, C
#undef C
  };
  sim::WindowAccumulator<plant::Vehicle::kUnits> acc;
  sim::EventLog events(plant::Vehicle::kCoils, sc.sim.dt, sc.sim.metrics_from);
  long rows = 0;
  auto row = [&](double, const auto&, const auto&, const auto&, const auto&, const auto&) { ++rows; };
  const long before = g_allocations.load();
  sim::simulate(sc, plant, ctrls, acc, events, row);
  const long after = g_allocations.load();
  EXPECT_GT(rows, 0);
  return after - before;
}

long allocationsForChainRun(double duration) {
  using namespace maglev;
  // Every Part II component on: coil, real sensors with the observer, a payload, a body
  // moment from a sine, a fault (events.faults).
  Scenario sc = loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/paper/straight_random_pidsat.toml",
                             {"actuator.type=coil", "sensor.type=real", "sensor.rate=observer",
                              "load.payload_mass=1000", "load.payload_time=0.6", "load.payload_ramp=0.2",
                              "load.pitch_moment.type=sine", "load.pitch_moment.amplitude=1000",
                              "fault=[{kind=\"sensor_bias\", unit=\"2L_front\", time=0.7, value=1e-4}]"});
  sc.sim.duration = duration;
  sc.sim.metrics_from = 0.5;
  const long before = g_allocations.load();
  const auto r = sim::runScenario(sc, {});
  const long after = g_allocations.load();
  EXPECT_EQ(r.report["run"]["loop"], "chain");
  return after - before;
}

TEST(Allocation, ChainLoopAllocatesNothingPerStep) {
  // A whole run (setup, metrics.json) allocates; a run twice as long must allocate as much
  // (after runs of both lengths that fill the per-process caches: the random profiles of the two
  // tracks, the scenario registry).
  allocationsForChainRun(1.0);
  allocationsForChainRun(2.0);
  const long short_run = allocationsForChainRun(1.0);
  const long long_run = allocationsForChainRun(2.0);
  EXPECT_EQ(short_run, long_run) << "allocations grow with the number of steps";
}

TEST(Allocation, StepLoopAllocatesNothingPerStep) {
  const long short_run = allocationsForRun(1.0);   // 10 000 steps
  const long long_run = allocationsForRun(2.0);    // 20 000 steps
  // Only the up-front reservations and the few stored event episodes (lift-off contacts).
  EXPECT_EQ(short_run, long_run) << "allocations grow with the number of steps";
  EXPECT_LT(long_run, 64);
}

}  // namespace
