#pragma once
/// The chain loop: the simulation loop of sim/simulation.h with the Part II components composed
/// around the plant (SPEC 9-11; docs/model.md "The levitation chain"). sim/run.cc chooses it
/// when some Part II key differs from its default (usesChain) or when user control laws run;
/// otherwise the loop of sim/simulation.h runs unchanged, so the off mode costs nothing.
///
/// Composed continuous state (the continuous model Chain::derivative and the linear analysis use):
///   [ plant states | actuator states (unit currents I_u, then 3 energy integrals) | guideway ]
/// The guideway slice is empty with the rigid guideway (RigidGuideway); the elastic guideway
/// (guideway::Spans, SPEC 12; docs/guideway.md) holds its spans' modal coordinates there. The
/// loop integrates the plant and actuator slices by RK4 and lets the guideway advance its own,
/// linear, slice over its own steps (Spans: girder steps of up to 1 ms, the exact modal
/// solution under a straight-line fit of the RK4-weighted stage loads; the stages read the
/// deflection from the girder step's predictor, added to the track sample's rails); with the
/// rigid guideway that is RK4 on the whole state, as before.
///
/// Order inside one step (t_n = n dt):
///   guideway step boundary (the spans the coils reach by t_n+1 enter its slots; its step
///   begins) -> kinematics from the track sample with the guideway's deflection in its rails
///   (so gap -= w, rate -= dw/dt) -> dynamics with the actual currents (ideal: the held command;
///   coil: the current states) -> at a control sample: sensors (gap, rate, acceleration at t_n
///   with the currents held over the previous step, current) -> controllers -> current loop ->
///   chopper voltage held over the control period -> the actuator's dI/dt from the circuit
///   equation -> the guideway's modal derivative from the coil and contact forces -> records
///   -> RK4 over the step (each stage's forces to the guideway) -> the guideway's step ends.

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <type_traits>
#include <vector>

#include <boost/numeric/odeint/algebra/array_algebra.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

#include "maglev/actuator/coil.h"
#include "maglev/control/controller.h"
#include "maglev/fault/faults.h"
#include "maglev/io/scenario.h"
#include "maglev/load/loads.h"
#include "maglev/metrics/run_metrics.h"
#include "maglev/plant/common.h"
#include "maglev/sensor/sensors.h"
#include "maglev/sim/checks.h"
#include "maglev/sim/events.h"
#include "maglev/sim/simulation.h"
#include "maglev/simd.h"

namespace maglev::sim {

/// The guideway component of the chain with the rigid guideway of Part I: no states, no
/// deflection, nothing to do at a step boundary. The elastic guideway (guideway::Spans, SPEC
/// 12) has the same members: its number of states and run-time data, the deflection added to
/// the rail under every coil after the plant's kinematics (gap -= w, rate -= dw/dt), the modal
/// derivative from the coil and contact forces in the workspace, and its step-boundary work
/// (enter: spans the coils reach enter the state; record: outputs and per-span records;
/// finish). In the loop its slice is not part of the RK4 state: beginStep .. endStep advance it
/// over each step (guideway::Spans: the modal equations' exact transition under the stages'
/// loads), stageSample gives the track sample at an RK4 stage with the deflection in its rails
/// (rigid: the sample itself), firstStage and stageLoads take the stages' forces.
struct RigidGuideway {
  static constexpr int kStates = 0;
  struct Data {};
  RigidGuideway() = default;
  template <class Plant>
  RigidGuideway(const Scenario& /*sc*/, const Plant& /*plant*/) {}
  template <class Workspace>
  void deflect(double /*t*/, const double* /*q*/, Workspace& /*ws*/) const {}
  template <class Workspace>
  void derivative(double /*t*/, const double* /*q*/, const Workspace& /*ws*/, double* /*dq*/) const {}
  void enter(double /*t*/, double /*t_next*/, double* /*q*/, Data& /*d*/) const {}
  void beginStep(double /*t*/, const double* /*q*/, Data& /*d*/) const {}
  template <class Plant, class Cache>
  const auto& stageSample(double ts, const Plant& plant, Cache& track, Data& /*d*/) const {
    return track.at(plant, ts);
  }
  template <class Workspace>
  void firstStage(double /*t*/, const double* /*q*/, const Workspace& /*ws*/, double* /*dq*/, Data& /*d*/) const {}
  template <class Workspace>
  void stageLoads(double /*ts*/, const Workspace& /*ws*/, Data& /*d*/) const {}
  void endStep(double /*t*/, double /*dt*/, bool /*last*/, double* /*q*/, Data& /*d*/) const {}
  bool sliceChanged(const Data& /*d*/) const { return false; }
  void record(double /*t*/, const double* /*q*/, const double* /*dq*/, bool /*in_window*/, Data& /*d*/) const {}
  void finish(const double* /*q*/, Data& /*d*/) const {}
};

/// Where each component's slice of the composed state sits.
template <class Plant, class Guideway = RigidGuideway>
struct ChainLayout {
  static constexpr int kPlantAt = 0;
  static constexpr int kPlant = Plant::kStates;
  /// The unit currents I_u [A] (coil, voltage; unused with ideal), then the run's electrical
  /// energy integrals [J]: int sum U I dt, int sum R I^2 dt, and the mechanical work of the
  /// magnetic forces int sum F (-d delta/dt) dt (SPEC 9's energy balance).
  static constexpr int kActuatorAt = kPlantAt + kPlant;
  static constexpr int kEnergyAt = kActuatorAt + Plant::kUnits;
  static constexpr int kActuator = Plant::kUnits + 3;
  static constexpr int kGuidewayAt = kActuatorAt + kActuator;
  static constexpr int kGuideway = Guideway::kStates;
  static constexpr int kStates = kGuidewayAt + kGuideway;
  using State = std::array<double, kStates>;
  /// What the loop's RK4 integrates (the plant's and the actuator's slices; with the rigid
  /// guideway the whole State), and the guideway's slice, which the guideway advances itself.
  using Core = std::array<double, kGuidewayAt>;
  using GuidewaySlice = std::array<double, kGuideway>;
};

/// The chain's model: every Part II component's parameters after defaults and design, constant
/// over a run (STYLE: model vs data). Its mutable counterpart is ChainData.
template <class Plant, class Guideway = RigidGuideway>
class Chain {
 public:
  static constexpr int kUnits = Plant::kUnits;
  static constexpr int kCoilsPerUnit = Plant::kCoilsPerUnit;
  static constexpr int kCoils = Plant::kCoils;
  using Layout = ChainLayout<Plant, Guideway>;
  using GuidewayType = Guideway;
  using State = typename Layout::State;
  using PlantState = typename Plant::State;
  using Currents = typename Plant::Currents;
  using Workspace = typename Plant::Workspace;
  using Sample = typename Plant::Sample;

  /// What is held over a step: the unit currents (ideal actuator), the chopper voltages
  /// (coil, voltage), and units whose current is frozen (the current_stuck fault with coil).
  struct Held {
    Currents current{};
    Currents voltage{};
    std::array<std::uint8_t, kUnits> frozen{};
    bool any_frozen = false;
  };

  Chain(const Scenario& sc, const Plant& plant)
      : plant_(plant),
        type_(actuator::parseType(sc.actuator.type)),
        circuit_(actuator::circuitOf(sc)),
        loop_design_(actuator::designLoop(sc, kCoilsPerUnit)),
        sensor_design_(sensor::designSensors(sc)),
        loads_(sc, plant),
        guideway_(sc, plant) {
    loop_.kp = loop_design_.kp;
    loop_.ki = loop_design_.ki;
    loop_.period = loop_design_.period;
    loop_.dc_voltage = circuit_.dc_voltage;
  }

  const Plant& plant() const { return plant_; }
  actuator::Type actuatorType() const { return type_; }
  /// True when the unit currents are states (coil, voltage).
  bool currentIsState() const { return type_ != actuator::Type::ideal; }
  const actuator::Circuit& circuit() const { return circuit_; }
  const actuator::LoopDesign& loopDesign() const { return loop_design_; }
  const actuator::CurrentLoop& currentLoop() const { return loop_; }
  const sensor::SensorDesign& sensorDesign() const { return sensor_design_; }
  const load::Loads<Plant>& loads() const { return loads_; }
  const Guideway& guideway() const { return guideway_; }

  /// The plant's initial state (on the skids), zero currents and energies.
  State initialState() const {
    State x{};
    const PlantState xp = plant_.initialState();
    std::copy(xp.begin(), xp.end(), x.begin() + Layout::kPlantAt);
    return x;
  }

  /// The unit currents the magnets carry in state `x` under `held`: the held command (ideal)
  /// or the current states, floored at 0 (the diodes; an RK4 stage may overshoot below).
  void actualCurrents(const State& x, const Held& held, Currents& cur) const { actualCurrents(x.data(), held, cur); }
  /// The same from a state laid out as State from `x` on (the guideway's slice not read).
  void actualCurrents(const double* x, const Held& held, Currents& cur) const {
    if (!currentIsState()) {
      cur = held.current;
      return;
    }
    for (int u = 0; u < kUnits; ++u) {
      const double i = x[Layout::kActuatorAt + u];
      cur[u] = i > 0.0 ? i : 0.0;  // a select: the loop vectorises
    }
  }

  /// Gaps, gap rates and rails of every coil in state `x` (the plant's kinematics; the
  /// guideway's deflection is added here by issue 19).
  void kinematics(const State& x, const Sample& track, Workspace& ws) const {
    plant_.kinematicsAt(x.data() + Layout::kPlantAt, track, ws);
    guideway_.deflect(track.t, x.data() + Layout::kGuidewayAt, ws);
  }

  /// The composed derivative dx/dt = f(x, held, track, t) (the function issue 18 linearises:
  /// u = `held`, w = the track sample). Fills `ws` (and its event flags when `flags`).
  void derivative(double t, const State& x, const Held& held, const Sample& track, Workspace& ws,
                  State& dx, bool flags) const {
    Currents cur;
    actualCurrents(x, held, cur);
    kinematics(x, track, ws);
    plantDynamics(t, x, cur, ws, dx, flags);
    actuatorDerivative(cur, held, ws, dx);
    guidewayDerivative(t, x, ws, dx);
  }

  /// The guideway part of the derivative from the forces in `ws` (after the plant's dynamics).
  void guidewayDerivative(double t, const State& x, const Workspace& ws, State& dx) const {
    guideway_.derivative(t, x.data() + Layout::kGuidewayAt, ws, dx.data() + Layout::kGuidewayAt);
  }

  /// The plant part of the derivative from the kinematics in `ws` with currents `cur`, the
  /// loads (payload, external forces) applied to the body's accelerations.
  void plantDynamics(double t, const State& x, const Currents& cur, Workspace& ws, State& dx,
                     bool flags) const {
    plantDynamics(t, x.data(), cur, ws, dx.data(), flags);
  }
  void plantDynamics(double t, const double* x, const Currents& cur, Workspace& ws, double* dx,
                     bool flags) const {
    plant_.dynamicsAt(t, x + Layout::kPlantAt, cur, ws, dx + Layout::kPlantAt, flags);
    if (loads_.active()) loads_.apply(t, dx + Layout::kPlantAt);
  }
  /// The plant's kinematics alone (no guideway deflection).
  void plantKinematics(const double* x, const Sample& track, Workspace& ws) const {
    plant_.kinematicsAt(x + Layout::kPlantAt, track, ws);
  }

  /// The actuator part: each unit's dI/dt from the circuit equation (a frozen unit: 0, held by
  /// the voltage R I minus the motion EMF), and the energy integrals' rates. Zero for ideal.
  /// `cur` are the actual currents (actualCurrents) of the state being differentiated.
  void actuatorDerivative(const Currents& cur, const Held& held, const Workspace& ws, State& dx) const {
    actuatorDerivative(cur, held, ws, dx.data());
  }
  void actuatorDerivative(const Currents& cur, const Held& held, const Workspace& ws, double* dx) const {
    double* d = dx + Layout::kActuatorAt;
    if (!currentIsState()) {
      std::fill(d, d + Layout::kActuator, 0.0);
      return;
    }
    static_assert(Plant::unitFirstCoil(kUnits - 1) == kCoilsPerUnit * (kUnits - 1),
                  "the units' coils are contiguous");
    actuator::unitCurrentRates(circuit_, {ws.gap.data(), ws.gap_rate.data(), ws.force.data(),
                                          cur.data(), held.voltage.data(), held.frozen.data(),
                                          held.any_frozen},
                               kUnits, kCoilsPerUnit, d, d + kUnits);
  }

  /// After each RK4 step: the diodes keep every current state >= 0.
  void project(State& x) const { project(x.data()); }
  void project(double* x) const {
    if (!currentIsState()) return;
    double* cur = x + Layout::kActuatorAt;
    for (int u = 0; u < kUnits; ++u) {
      if (cur[u] < 0.0) cur[u] = 0.0;
    }
  }

  /// The unit's magnetic energy summed over the units [J] (the energy balance).
  double magneticEnergy(const State& x, const Workspace& ws) const { return magneticEnergy(x.data(), ws); }
  double magneticEnergy(const double* x, const Workspace& ws) const {
    double w = 0.0;
    for (int u = 0; u < kUnits; ++u) {
      const double xi = x[Layout::kActuatorAt + u];
      w += circuit_.magneticEnergy(xi > 0.0 ? xi : 0.0, ws.gap.data() + Plant::unitFirstCoil(u),
                                   kCoilsPerUnit);
    }
    return w;
  }

  /// The plant's slice of `x` as the plant's own state type.
  static PlantState plantState(const State& x) {
    PlantState xp;
    std::copy(x.begin() + Layout::kPlantAt, x.begin() + Layout::kPlantAt + Layout::kPlant,
              xp.begin());
    return xp;
  }

 private:
  const Plant& plant_;
  actuator::Type type_;
  actuator::Circuit circuit_;
  actuator::LoopDesign loop_design_;
  actuator::CurrentLoop loop_;
  sensor::SensorDesign sensor_design_;
  load::Loads<Plant> loads_;
  Guideway guideway_;
};

/// The chain's run-time data (STYLE: the model's mutable counterpart): what is held, the
/// current loops' integrals, the last sample's values for outputs and metrics.
template <class Plant, class Guideway = RigidGuideway>
struct ChainData {
  static constexpr int kUnits = Plant::kUnits;
  using Held = typename Chain<Plant, Guideway>::Held;
  ChainData(const Chain<Plant, Guideway>& chain, const Scenario& sc, const std::vector<std::string>& units)
      : sensors(chain.sensorDesign()), faults(sc.faults, units), has_faults(!sc.faults.empty()) {}
  Held held;
  sensor::SensorBank<kUnits> sensors;  ///< filter, delay-line and noise-stream states
  fault::FaultSchedule faults;         ///< the [[fault]] list and when each took effect
  fault::UnitFaults<kUnits> active{};  ///< what the faults do at the current sample
  bool has_faults = false;
  std::array<double, kUnits> loop_integral{};
  std::array<std::uint8_t, kUnits> voltage_limit{};  ///< the chopper clamped at the last sample
  /// Units whose controller returns the chopper voltage (actuator.type = voltage, a user law).
  std::array<std::uint8_t, kUnits> voltage_out{};
  /// Each unit's command at the last sample: the current command, or for a voltage-driven
  /// unit its actual current (what the current-limit events and time_at_limit read).
  std::array<double, kUnits> commanded{};
  std::array<double, kUnits> command_voltage{};  ///< a voltage-driven unit's output before the chopper
  std::array<control::Measurement, kUnits> meas{};  ///< what the controllers saw last
  /// Somebody reads the accelerometer (a user law, the observer, an accel_meas column): with the
  /// ideal actuator it costs one more plant evaluation per control sample.
  bool need_accel = true;
  /// An exception thrown inside the loop, for the caller to rethrow (simulateChain).
  std::exception_ptr error;
  typename Guideway::Data guideway;  ///< the guideway's run-time data (spans in the state, records)
};

/// What the chain adds to the window statistics (per unit, arrays as WindowAccumulator).
template <int NUnits>
struct ChainAccumulator {
  std::array<double, NUnits> volt_max{}, volt_sq{}, power_sum{}, power_max{};
  std::array<long long, NUnits> at_volt_limit{};
  double energy_first = 0.0, energy_last = 0.0;  ///< int sum U I dt at the window's ends [J]
  double window_distance = 0.0;                  ///< track travelled over the window [m]
  /// The energy balance over the run: int U I, int R I^2, mechanical work, magnetic energy at
  /// the start and the end [J].
  double e_in = 0.0, e_resistive = 0.0, e_mech = 0.0, w_start = 0.0, w_end = 0.0;
};

/// Runs `plant` in the chain with one controller per unit (see the file comment for the
/// order). As simulate(); `row(t, x, dx, currents, ws, ms, data)` receives the plant's state
/// and derivative and the actual currents. No heap allocation per step. Compiled for the CPU's
/// vector width (MAGLEV_TARGET_CLONES; without FMA contraction or reassociation every clone
/// computes the same bits): its per-unit loops and the RK4 algebra on the composed state.
#if defined(__GNUC__) && !defined(__clang__)
#define MAGLEV_CHAIN_FLATTEN __attribute__((flatten))
#else
#define MAGLEV_CHAIN_FLATTEN
#endif
template <class Plant, class Guideway, class Ctrl, class RowFn>
MAGLEV_TARGET_CLONES MAGLEV_CHAIN_FLATTEN LoopInfo simulateChain(const Scenario& sc, const Chain<Plant, Guideway>& chain,
                       std::array<Ctrl, Plant::kUnits>& ctrls, ChainData<Plant, Guideway>& data,
                       WindowAccumulator<Plant::kUnits>& acc,
                       ChainAccumulator<Plant::kUnits>& cacc, EventLog& events, RowFn&& row,
                       const std::atomic<bool>* stop = nullptr,
                       std::atomic<double>* progress = nullptr) {
  using C = Chain<Plant, Guideway>;
  using Layout = typename C::Layout;
  using State = typename C::State;
  using Core = typename Layout::Core;
  using GuidewaySlice = typename Layout::GuidewaySlice;
  using PlantState = typename Plant::State;
  using Currents = typename Plant::Currents;
  constexpr int kUnits = Plant::kUnits;
  constexpr int kCore = Layout::kGuidewayAt, kGuideway = Layout::kGuideway;
  namespace odeint = boost::numeric::odeint;
  odeint::runge_kutta4<Core, double, Core, double, odeint::array_algebra> stepper;
  const Plant& plant = chain.plant();
  const Guideway& gw = chain.guideway();
  auto& gd = data.guideway;

  const auto [dt, n_steps, ctrl_stride, row_stride, from, target, current_max] = detail::loopTiming(sc, acc);
  const bool is_state = chain.currentIsState();
  // The accelerometer with the ideal actuator reads the derivative with the currents held over
  // the previous step: one more plant evaluation per sample, done only when it is read.
  const bool need_accel = data.need_accel;
  const bool sense_truth = data.sensors.passesTruth() && !data.has_faults;

  // The state: RK4's part x (plant, actuator) and the guideway's slice xg (its step: the
  // guideway's beginStep .. endStep); dx and dg their derivatives at the step's start.
  Core x{};
  GuidewaySlice xg{};
  {
    const State x0 = chain.initialState();
    std::copy(x0.begin(), x0.begin() + kCore, x.begin());
    std::copy(x0.begin() + kCore, x0.end(), xg.begin());
  }
  Core dx{};
  GuidewaySlice dg{};
  PlantState xp{}, dxp{};
  Currents actual{};
  typename Plant::Workspace ws, stage_ws;
  std::array<control::Measurement, kUnits> truth;
  std::array<double, kUnits> accel{}, true_gap{}, true_rate{}, meas_current{};
  std::array<std::uint8_t, kUnits> forced{};
  plant::MetricSignals ms;
  LoopInfo info;
  plant::TrackCache<typename Plant::Sample> track;
  auto& held = data.held;
  // The track sample at ts with the guideway's deflection in its rails (the rigid guideway's:
  // the track's own sample), and the plant's kinematics from it.
  auto sampleAt = [&](double ts) -> const typename Plant::Sample& { return gw.stageSample(ts, plant, track, gd); };
  auto kinematics = [&](const double* xs, const typename Plant::Sample& smp, typename Plant::Workspace& w,
                        double /*ts*/) { chain.plantKinematics(xs, smp, w); };
  // The plant and actuator derivative at ts (Chain::derivative's order) with the guideway's
  // deflection from its step; the forces are left in `w`.
  auto core = [&](double ts, const double* xs, const typename Plant::Sample& smp, typename Plant::Workspace& w,
                  double* dxs, bool flags) {
    Currents cur;
    chain.actualCurrents(xs, held, cur);
    kinematics(xs, smp, w, ts);
    chain.plantDynamics(ts, xs, cur, w, dxs, flags);
    chain.actuatorDerivative(cur, held, w, dxs);
  };
  auto system = [&](const Core& xs, Core& dxs, double ts) {
    core(ts, xs.data(), sampleAt(ts), stage_ws, dxs.data(), false);
    gw.stageLoads(ts, stage_ws, gd);
  };
  bool energy_started = false;

  // Anything thrown inside the loop (a user law, the row writer) is caught here and handed to
  // the caller in data.error, which rethrows it after this function has returned: an exception
  // must not unwind through this target-cloned function's frame (GCC 12 restores the caller's
  // registers wrongly when unwinding out of a clone that realigns its stack for AVX-512).
  try {
  for (std::int64_t n = 0;; ++n) {
    const double t = static_cast<double>(n) * dt;
    info.t_end = t;
    // The guideway's slice and its derivative change only at its own steps' boundaries.
    const bool gw_changed = gw.sliceChanged(gd);
    bool diverged = detail::beyond<kCore>(x.data(), kDivergenceBound) ||
                    (gw_changed && detail::beyond<kGuideway>(xg.data(), kDivergenceBound));
    if (!diverged) {
      gw.enter(t, t + dt, xg.data(), gd);
      gw.beginStep(t, xg.data(), gd);
      const auto& smp = sampleAt(t);
      if (n % ctrl_stride == 0) {
        // Sense at t_n: the derivative with what was held over the previous step gives the
        // accelerations (with coil the plant part does not depend on the coming voltage).
        chain.actualCurrents(x.data(), held, actual);
        if (need_accel || is_state) {
          kinematics(x.data(), smp, ws, t);
          chain.plantDynamics(t, x.data(), actual, ws, dx.data(), is_state);
          plant.unitAccelerations(dx.data() + Layout::kPlantAt, accel.data());
        } else {
          kinematics(x.data(), smp, ws, t);
        }
        if (sense_truth) {
          // Ideal sensors, no faults: the measurements are the truth (what the sensor bank
          // would return), written in place.
          plant.senseFrom(t, ws, data.meas);
          for (int u = 0; u < kUnits; ++u) data.meas[u].accel = accel[u], data.meas[u].current = actual[u];
        } else {
          plant.senseFrom(t, ws, truth);
          for (int u = 0; u < kUnits; ++u) true_gap[u] = truth[u].gap, true_rate[u] = truth[u].gap_rate;
          if (data.has_faults) data.faults.at(t, data.active);
          data.sensors.sample(true_gap.data(), true_rate.data(), accel.data(), actual.data(),
                              data.has_faults ? data.active.sensors.data() : nullptr, data.meas.data());
          for (int u = 0; u < kUnits; ++u) data.meas[u].t = t;
        }
        for (int u = 0; u < kUnits; ++u) {
          const double out = ctrls[u].update(data.meas[u]);
          if (data.voltage_out[u]) {
            data.command_voltage[u] = out;
            data.commanded[u] = actual[u];
          } else {
            data.commanded[u] = out;
          }
        }
        // Actuate: ideal holds the commands; coil runs each unit's current loop and chopper.
        // Faults: amplifier_off (ideal: 0 A; coil: -U_dc, the integral frozen), current_stuck
        // (ideal: the command held; coil: the current state frozen).
        const auto& af = data.active;
        if (!is_state) {
          for (int u = 0; u < kUnits; ++u) {
            if (data.has_faults && af.amplifier_off[u]) held.current[u] = 0.0;
            else if (!(data.has_faults && af.current_stuck[u])) held.current[u] = data.commanded[u];
          }
          chain.actualCurrents(x.data(), held, actual);
          chain.plantDynamics(t, x.data(), actual, ws, dx.data(), true);
        } else {
          const auto& circuit = chain.circuit();
          for (int u = 0; u < kUnits; ++u) meas_current[u] = data.meas[u].current;
          // The current loops of every unit at once; then what replaces a unit's loop: a
          // voltage-mode law's output through the chopper, a failed amplifier's -U_dc.
          for (int u = 0; u < kUnits; ++u)
            forced[u] = data.voltage_out[u] | (data.has_faults ? af.amplifier_off[u] : std::uint8_t{0});
          chain.currentLoop().updateAll(data.commanded.data(), meas_current.data(), forced.data(), kUnits,
                                        data.loop_integral.data(), held.voltage.data(),
                                        data.voltage_limit.data());
          bool any_frozen = false;  // a local: held.any_frozen in the loop was a store-to-load chain
          for (int u = 0; u < kUnits; ++u) {
            held.frozen[u] = data.has_faults ? af.current_stuck[u] : std::uint8_t{0};
            any_frozen = any_frozen || held.frozen[u] != 0;
          }
          held.any_frozen = any_frozen;
          for (int u = 0; u < kUnits; ++u) {
            if (!forced[u]) continue;
            if (data.has_faults && af.amplifier_off[u]) {
              held.voltage[u] = -circuit.dc_voltage;
              data.voltage_limit[u] = 1;
            } else {
              const double vc = data.command_voltage[u];
              held.voltage[u] = circuit.chop(vc);
              data.voltage_limit[u] = (vc > circuit.dc_voltage || vc < -circuit.dc_voltage) ? 1 : 0;
            }
          }
        }
        chain.actuatorDerivative(actual, held, ws, dx.data());
        gw.firstStage(t, xg.data(), ws, dg.data(), gd);
      } else {
        core(t, x.data(), smp, ws, dx.data(), true);
        gw.firstStage(t, xg.data(), ws, dg.data(), gd);
        chain.actualCurrents(x.data(), held, actual);
      }
      diverged = detail::beyond<kCore>(dx.data(), kDivergenceBound) ||
                 (gw_changed && detail::beyond<kGuideway>(dg.data(), kDivergenceBound)) ||
                 detail::beyond<kUnits>(data.commanded.data(), kDivergenceBound) ||
                 detail::beyond<kUnits>(held.voltage.data(), kDivergenceBound);
    }
    if (diverged) {
      info.steps_done = n;
      events.mark(EventKind::non_finite, 0, true, t);
      info.status = RunStatus::diverged;
      break;
    }
    if (!energy_started) {
      cacc.w_start = chain.magneticEnergy(x.data(), ws);
      energy_started = true;
    }

    // The current-limit events read the controllers' commands.
    detail::markStepEvents<Plant>(events, ws, data.commanded.data(), current_max, t);

    const bool in_window = t >= from;
    const bool row_due = n % row_stride == 0;
    gw.record(t, xg.data(), dg.data(), in_window, gd);
    // The plant's slices as its own state type, for its metric and output functions.
    if (row_due)
      std::copy(x.begin() + Layout::kPlantAt, x.begin() + Layout::kPlantAt + Layout::kPlant, xp.begin());
    if (in_window || row_due)
      std::copy(dx.begin() + Layout::kPlantAt, dx.begin() + Layout::kPlantAt + Layout::kPlant, dxp.begin());
    if (in_window || row_due) plant.metricSignals(t, xp, dxp, ms);
    if (in_window) {
      if (acc.t_first < 0.0) {
        acc.t_first = t;
        cacc.energy_first = x[Layout::kEnergyAt];
      }
      acc.t_last = t;
      cacc.energy_last = x[Layout::kEnergyAt];
      ++acc.steps;
      // The gap error and the actual current per unit; time at a current limit from the
      // command (the controllers' clamp), as in the ideal loop where the two are one.
      std::array<long long, kUnits> unused{};
      detail::unitWindow<kUnits, Plant::kCoilsPerUnit>(
          ws.gap.data(), actual.data(), target, current_max,
          {acc.err_max.data(), acc.err_sq.data(), acc.cur_max.data(), acc.cur_sq.data(),
           unused.data()});
      for (int u = 0; u < kUnits; ++u) {
        const double c = data.commanded[u];
        acc.at_limit[u] += (c >= current_max || c <= 0.0) ? 1LL : 0LL;
      }
      if (is_state) {
        for (int u = 0; u < kUnits; ++u) {
          const double v = held.voltage[u], av = std::abs(v), p = v * actual[u];
          cacc.volt_max[u] = av > cacc.volt_max[u] ? av : cacc.volt_max[u];
          cacc.volt_sq[u] += v * v;
          cacc.power_sum[u] += p;
          cacc.power_max[u] = p > cacc.power_max[u] ? p : cacc.power_max[u];
          cacc.at_volt_limit[u] += data.voltage_limit[u];
        }
      }
      detail::accumulateAccelerations(acc, ms, row_due, plant.hasCurve());
    }
    if (row_due) {
      if (!row(t, xp, dxp, actual, ws, ms, data)) {
        info.steps_done = n;
        events.mark(EventKind::non_finite, 0, true, t);
        info.status = RunStatus::diverged;
        break;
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
    gw.endStep(t, dt, n + 1 >= n_steps, xg.data(), gd);
    chain.project(x.data());
  }
  } catch (...) {
    data.error = std::current_exception();
  }
  // The energy balance at the last step evaluated (x and ws are that step's).
  cacc.e_in = x[Layout::kEnergyAt];
  cacc.e_resistive = x[Layout::kEnergyAt + 1];
  cacc.e_mech = x[Layout::kEnergyAt + 2];
  cacc.w_end = chain.magneticEnergy(x.data(), ws);
  cacc.window_distance = plant.track().speed() * (acc.t_last - acc.t_first);
  gw.finish(xg.data(), gd);
  events.finish(info.t_end);
  return info;
}

}  // namespace maglev::sim
