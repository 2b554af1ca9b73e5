#pragma once
/// The elastic guideway (SPEC 12; docs/guideway.md): a row of simply supported Euler-Bernoulli
/// spans of length L, one girder line carrying both rails, each span modal:
///
///   w(xi, t) = sum_n q_n(t) sin(n pi xi / L),   xi = s - (first_pier + k L) on span k
///   q_n'' + 2 zeta omega_n q_n' + omega_n^2 q_n = (2 / (mu L)) sum_i P_i sin(n pi xi_i / L)
///   omega_n = (n pi / L)^2 sqrt(EI / mu)
///
/// P_i, positive down (z down), is what coil i puts on the girder: its levitation force (the
/// magnet pulls the rail down toward it) minus the contact force on the magnet (a skid that
/// pushes the magnet up pushes the girder down). The deflection w, positive down and measured
/// from the girder's line under its own weight, shrinks the gap: delta = z_m - (z_r + w), and
/// the gap rate loses dw/dt = w_t + v w_x (the convective term of the moving coil).
///
/// A component of the chain loop (sim/chain.h). Its slice of the composed state holds the
/// modal coordinates and rates of the spans the coils are on: span k in slot k mod kLoaded
/// (kLoaded slots; the checks keep the spans a vehicle covers at once below that), then the
/// work done on the girders by the coil forces and the energy dissipated by the modal damping.
/// A span enters its slot, at rest, when the first coil reaches it; the span that held the slot
/// (kLoaded spans behind, no coil on it) leaves the state and vibrates on freely, propagated
/// exactly (its modes' transition matrices) at every girder step's start, outside the state: at
/// most kFree such spans, each dropped once its amplitude bound is under 1 % of its largest
/// deflection, or the oldest when a new one needs the place. The plants never see the guideway:
/// the loop adds its deflection to each coil's rail in the track sample (deflect(), the
/// continuous model's form, subtracts it from the gaps after the kinematics) and hands it the
/// coil forces after the dynamics. The slice is part of the continuous model (derivative(), what
/// the linear analysis linearises), but the loop does not give it to RK4: the modal equations,
/// linear, are advanced by their exact solution over girder steps of 1 ms under the stages'
/// loads (beginStep .. endStep below; docs/guideway.md "Integration").

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <tuple>
#include <vector>

#include "maglev/io/scenario.h"

namespace maglev::guideway {

/// The most modes per span (guideway.modes <= this); the state holds this many per slot.
inline constexpr int kMaxModes = 8;
/// Spans in the composed state (the spans the coils are on): span k in slot k mod kLoaded.
inline constexpr int kLoaded = 4;
/// Spans the vehicle has left that keep vibrating (outside the state).
inline constexpr int kFree = 8;
/// Columns girder_slot<j>_*: the loaded slots, then the free spans.
inline constexpr int kSlots = kLoaded + kFree;
/// Most coils, and most distinct coil positions along the track, a plant may have (the vehicle
/// has 40 coils at 20 positions; loops over the positions run over all kMaxPositions, the
/// unused ones with zero shapes, so that they vectorise at a fixed length).
inline constexpr int kMaxCoils = 40;
inline constexpr int kMaxPositions = 24;
/// The guideway's slice of the composed state: q and q' of kMaxModes modes in each loaded
/// slot, then the work of the coil forces on the girders and the energy dissipated [J].
inline constexpr int kStatesOfSpans = 2 * kLoaded * kMaxModes + 2;

/// One span's modal parameters (every span of the row alike), from the guideway keys.
struct SpanModel {
  double length = 25.0;             ///< L [m]
  double mass_per_length = 5000.0;  ///< mu [kg/m]
  double bending_stiffness = 2.5e10;  ///< EI [N m^2]
  double damping_ratio = 0.02;      ///< zeta [-]
  int modes = 5;                    ///< N [-]
  double first_pier = 0.0;          ///< track position of span 0's first pier [m]
  std::int64_t count = 0;           ///< spans in the row; 0 = unbounded
  double inv_length = 1.0 / 25.0;   ///< 1 / L [1/m]
  std::array<double, kMaxModes> omega{};  ///< omega_n [rad/s] (n = 1..8 at index n-1)

  /// Modal mass of every mode, mu L / 2 [kg].
  double modalMass() const { return 0.5 * mass_per_length * length; }
  /// The factor 2 / (mu L) of the modal load [1/kg].
  double loadFactor() const { return 2.0 / (mass_per_length * length); }
  /// Natural frequency of mode n (1-based) [Hz].
  double frequencyHz(int n) const { return omega[n - 1] / (2.0 * std::numbers::pi); }
  /// Index of the span at track position s, or -1 off the row (before the first pier, past
  /// the last span).
  std::int64_t spanAt(double s) const {
    const double u = (s - first_pier) * inv_length;
    if (!(u >= 0.0)) return -1;
    const auto k = static_cast<std::int64_t>(u);
    return (count > 0 && k >= count) ? -1 : k;
  }
  /// Track position where span k starts [m].
  double spanStart(std::int64_t k) const { return first_pier + static_cast<double>(k) * length; }
};

/// The span model of the guideway keys.
SpanModel spanModelOf(const GuidewayParams& p);

/// Midspan deflection of a simply supported Euler-Bernoulli beam under a unit downward point
/// load at a (0 <= a <= L), exact: a (3 L^2 - 4 a^2) / (48 EI) for a <= L/2, symmetric [m/N].
double midspanInfluence(double length, double ei, double a);
/// The same from the model's N modes: sum_n 2 sin(n pi a / L) sin(n pi / 2) / (mu L omega_n^2).
double midspanInfluenceModal(const SpanModel& m, double a);

/// The static reference of the dynamic amplification factor: the largest midspan deflection of
/// one span under the given static coil loads (`loads[i]` at offsets[i] from the reference
/// point, N, down), over every position of the reference point, from the model's N modes (so
/// that a vehicle crawling over a span has DAF -> 1) [m]. `beam`, when given, receives the same
/// position's deflection from the exact beam formula.
double staticMidspan(const SpanModel& m, const double* offsets, const double* loads, int n,
                     double* beam = nullptr);

/// One span's record over a run (metrics.json guideway.spans).
struct SpanRecord {
  std::int64_t index = -1;
  double max_midspan = 0.0;     ///< largest |w(L/2)| inside the metrics window [m]
  double time_of_max = -1.0;    ///< when [s]
  double peak_accel = 0.0;      ///< largest |w''(L/2)| inside the window while loaded [m/s^2]
  double residual = 0.0;        ///< bound of |w(L/2)| when dropped: sum_n |s_n| amplitude_n [m]
  bool in_window = false;       ///< recorded at some time inside the window
  bool live_at_end = false;     ///< still vibrating when the run ended (not dropped)
};

/// A span the vehicle has left, vibrating freely outside the composed state.
struct FreeSpan {
  SpanRecord record;
  std::array<double, kMaxModes> q{}, qd{};  ///< modal coordinates [m] and rates [m/s]
  double t = 0.0;                           ///< the time they are at [s]
  double midspan = 0.0;                     ///< w(L/2) at that time [m]
};

/// What the guideway needs at one time, independent of the state: for every coil position its
/// span's first state index (slot * kMaxModes; 0 off the row), the mode shapes
/// sin(n pi xi / L) by mode and by position, and v times their slopes, all zero off the row;
/// and the runs of consecutive positions on one span (positions are ordered front first), with
/// a 0/1 mask of each run's positions.
struct SpanSample {
  double t = std::numeric_limits<double>::quiet_NaN();
  int segments = 0;
  std::array<int, kLoaded + 1> seg_begin{}, seg_end{}, seg_slot{};
  alignas(64) std::array<int, kMaxPositions> base{};
  /// Per run of positions (segment) 1 at its positions, 0 elsewhere (and at unused positions).
  alignas(64) std::array<std::array<double, kMaxPositions>, kLoaded> seg_mask{};
  alignas(64) std::array<std::array<double, kMaxPositions>, kMaxModes> phi{};    ///< [n][p]
  alignas(64) std::array<std::array<double, kMaxPositions>, kMaxModes> vdphi{};  ///< [n][p]
  alignas(64) std::array<std::array<double, kMaxModes>, kMaxPositions> phi_p{};  ///< [p][n]
};

/// The current girder step of the chain loop's partitioned integration (Spans::beginStep ..
/// endStep; docs/guideway.md "Integration"): its start t0 and mode-shape sample there, the
/// deflection under every coil at t0 with its first three total time derivatives (the
/// predictor the RK4 stages read), and each coil's girder-load moments so far.
struct SpanStep {
  double t = 0.0;                      ///< the girder step's start t0 [s]
  /// The first time after t0 a coil position reaches a pier (the row's ends included) [s]: a
  /// girder step ends before it, so that each coil stays on one span through it.
  double t_cross = 0.0;
  SpanSample sample;                   ///< the mode shapes at t0
  int sub = 0;                         ///< loop steps done inside the girder step
  int stage = 0;                       ///< RK4 stage inside the loop step
  /// w and its first three total time derivatives at t0, by coil [m, m/s, m/s^2, m/s^3].
  alignas(64) std::array<double, kMaxCoils> w0{}, wd0{}, wdd0{}, wddd0{};
  /// By coil over the girder step so far: the integrals of (t - t0)^k P dt, k = 0..3 [N s^(k+1)].
  alignas(64) std::array<double, kMaxCoils> impulse{}, moment{}, moment2{}, moment3{};
  /// The current loop step's stage loads by coil: the first stage's, the two middle ones' sum,
  /// the last one's [N].
  alignas(64) std::array<std::array<double, kMaxCoils>, 3> stage_load{};
  /// At t0: the modal load term f = 2 G / (mu L) [m/s^2] of every loaded mode.
  alignas(64) std::array<double, kMaxModes * kLoaded> force0{};
  /// The modal load's rate f' [m/s^3] the predictors assume: the straight-line fit's slope of
  /// the previous girder step (0 for a slot just entered).
  alignas(64) std::array<double, kMaxModes * kLoaded> slope{};
  /// Each loaded slot's first and one-past-last coil position at the last girder step's start
  /// (a change resets the slot's slope: a coil reached or left the span).
  std::array<int, kLoaded> range_begin{}, range_end{};
  /// Inside a girder step: the predicted midspan deflection and acceleration of each loaded
  /// slot at the current loop step (t_now), and on demand (Spans::current) the predicted slice
  /// there followed by its derivative (q', q'').
  double t_now = 0.0;
  /// The records' predicted midspan values after k loop steps of the girder step: lanes 0-3 the
  /// deflection of each loaded slot [m], 4-7 its acceleration [m/s^2]; rows k < kMidTable are
  /// filled at the girder step's start (startMidspans), later ones (a girder step of more
  /// than kMidTable loop steps: sim.dt below 1/16 ms) in mid_now at each loop step.
  static constexpr int kMidTable = 16;
  alignas(64) std::array<std::array<double, 2 * kLoaded>, kMidTable> mid_table{};
  alignas(64) std::array<double, 2 * kLoaded> mid_now{};
  /// The records' midspan prediction over the girder step, set at its start: by mode n, the 4
  /// slots' midspan-weighted homogeneous parts y = q - q_p and y' = q' - q_p' at t0 (lanes 0-3,
  /// repeated in lanes 4-7 for the acceleration); by slot, the particular solution's midspan
  /// value at t0 and its rate (the midspan is sum_n sin(n pi / 2) q_n).
  alignas(64) std::array<std::array<double, 2 * kLoaded>, kMaxModes> mid_y{}, mid_yd{};
  std::array<double, kLoaded> mid_p{}, mid_pr{};
  bool now_valid = false;
  alignas(64) std::array<double, 2 * kStatesOfSpans> now{};
};

/// The guideway's run-time data (STYLE: model vs data): which span is in which loaded slot,
/// the free spans, each span's record, and the last step boundary's outputs.
struct SpansData {
  std::int64_t entered_hi = std::numeric_limits<std::int64_t>::min();  ///< highest span entered
  std::array<SpanRecord, kLoaded> live{};  ///< index -1: the slot is empty
  std::array<FreeSpan, kFree> free{};      ///< the first n_free are in use, oldest first
  int n_free = 0;
  std::vector<SpanRecord> done;            ///< dropped spans (after finish(): every span)
  double released_energy = 0.0;  ///< modal energy of the spans that left the state [J]
  // The last step boundary's outputs (time-series columns).
  std::int64_t centre_span = -1;  ///< span under the reference point (-1: none)
  double centre_midspan = 0.0;    ///< its midspan deflection [m], z down
  double centre_accel = 0.0;      ///< its midspan acceleration [m/s^2], z down
  std::array<std::int64_t, kSlots> slot_span{};  ///< loaded slots, then free spans (-1: none)
  std::array<double, kSlots> slot_midspan{};     ///< their midspan deflections [m]
  std::array<double, kStatesOfSpans> final_state{};  ///< the guideway's slice at the end
  SpanStep step;  ///< the step being integrated
};

/// The elastic guideway component of the chain loop (see the file comment).
class Spans {
 public:
  static constexpr int kModal = kLoaded * kMaxModes;
  static constexpr int kStates = kStatesOfSpans;
  static constexpr int kWork = 2 * kModal, kDissipated = 2 * kModal + 1;
  static_assert(kStates == 2 * kModal + 2);
  using Data = SpansData;

  /// The model of the scenario's guideway keys for `plant` (its coil offsets and its static
  /// load per coil; the track's motion and the step from the scenario).
  template <class Plant>
  Spans(const Scenario& sc, const Plant& plant) : Spans(sc) {
    static_assert(Plant::kCoils <= kMaxCoils);
    std::array<double, Plant::kCoils> off{}, loads{};
    for (int c = 0; c < Plant::kCoils; ++c) off[c] = plant.coilOffset(c);
    loads.fill(plant.staticLoadPerCoil());
    setCoils(off.data(), loads.data(), Plant::kCoils);
  }

  const SpanModel& model() const { return model_; }
  /// The static reference of the DAF (staticMidspan under the plant's nominal load) [m], and
  /// the same position's deflection from the exact beam formula.
  double staticMidspanReference() const { return static_midspan_; }
  double staticMidspanBeam() const { return static_midspan_beam_; }
  /// Distinct coil positions along the track (left and right share one), front first.
  int positions() const { return positions_; }
  double positionOffset(int p) const { return offset_[p]; }
  int positionOfCoil(int c) const { return position_of_coil_[c]; }
  /// State index (inside the guideway slice) of mode n (0-based) of loaded slot j: its
  /// coordinate q; its rate q' is at + kModal.
  static constexpr int index(int slot, int n) { return slot * kMaxModes + n; }
  static int slotOf(std::int64_t span) { return static_cast<int>(span % kLoaded); }
  // The accessors the linear analysis names the guideway's states by (stable; prefer them to
  // the layout constants): the slice holds kLoaded slots x kMaxModes modes of q, then as many
  // of q', then the two integrals; only the first modesInUse() modes of each slot can move
  // (the others have no load and stay exactly 0).
  /// Index inside the guideway slice of q (rate = false) or q' (rate = true) of mode n
  /// (0-based) of loaded slot `slot`.
  static constexpr int stateIndex(int slot, int n, bool rate) { return index(slot, n) + (rate ? kModal : 0); }
  /// Modes per slot that can be nonzero (guideway.modes).
  int modesInUse() const { return model_.modes; }
  /// Modal states that can be nonzero: 2 x kLoaded x modesInUse() (q and q' of each).
  int modalStatesInUse() const { return 2 * kLoaded * model_.modes; }
  /// The span loaded slot `slot` holds at the last step boundary (-1: none).
  static std::int64_t spanInSlot(const Data& d, int slot) { return d.live[slot].index; }
  /// Reference-point track position x(t) = x_0 + v (t - t_track) [m].
  double position(double t) const { return x0_ + speed_ * (t - t0_); }

  /// After the plant's kinematics at time t: the deflection w under every coil is subtracted
  /// from its gap and added to its rail position, dw/dt = w_t + v w_x from its gap rate.
  template <class Workspace>
  void deflect(double t, const double* g, Workspace& ws) const {
    std::array<double, kMaxPositions> w, wd;
    deflectionAt(t, g, w.data(), wd.data(), nullptr);
    constexpr int n = static_cast<int>(std::tuple_size_v<decltype(ws.gap)>);
    std::array<double, n> wc, wdc;
    for (int c = 0; c < n; ++c) wc[c] = w[position_of_coil_[c]], wdc[c] = wd[position_of_coil_[c]];
    applyDeflection(wc.data(), wdc.data(), ws);
  }

  /// The guideway's slice of dx/dt at time t from the coil forces in `ws` (after the plant's
  /// dynamics): each position's girder load P = levitation force - contact force on the magnet.
  template <class Workspace>
  void derivative(double t, const double* g, const Workspace& ws, double* dg) const {
    alignas(64) std::array<double, kMaxPositions> load;
    loadsOf(ws, load.data());
    derivativeFromLoads(t, g, load.data(), dg);
  }

  /// Each position's girder load P = levitation force - contact force on the magnet [N, down],
  /// from the forces in `ws`; 0 at the unused positions.
  template <class Workspace>
  void loadsOf(const Workspace& ws, double* load) const {
    constexpr int n = static_cast<int>(std::tuple_size_v<decltype(ws.force)>);
    alignas(64) std::array<double, kMaxCoils> coil{};
    for (int c = 0; c < n; ++c) coil[c] = ws.force[c] - ws.contact_force[c];
    toPositions(coil.data(), 1.0, load);
  }
  /// Each position's sum of its coils' values `coil[c]`, times `scale` (0 at the unused
  /// positions): with two coils at every position (the plants of this project) a gather.
  void toPositions(const double* coil, double scale, double* pos) const {
    std::fill(pos, pos + kMaxPositions, 0.0);
    if (pairs_) {
      for (int p = 0; p < positions_; ++p) pos[p] = (coil[coils_at_[p][0]] + coil[coils_at_[p][1]]) * scale;
    } else {
      for (int c = 0; c < coils_; ++c) pos[position_of_coil_[c]] += coil[c] * scale;
    }
  }
  /// Subtracts the deflection w and its rate wd (by coil) from the gaps in `ws` and adds w to
  /// the rails.
  template <class Workspace>
  static void applyDeflection(const double* w, const double* wd, Workspace& ws) {
    constexpr int n = static_cast<int>(std::tuple_size_v<decltype(ws.gap)>);
    for (int c = 0; c < n; ++c) {
      ws.gap[c] -= w[c];
      ws.gap_rate[c] -= wd[c];
      ws.rail[c] += w[c];
    }
  }

  // ---- The chain loop's step (docs/guideway.md "Integration") ----------------------------
  // The plant and the actuator are integrated by RK4 at every loop step dt; the girder's modal
  // equations, linear, by their exact solution over a *girder step* of up to girderStride()
  // loop steps (1 ms) under a load that varies linearly in time, fitted to the girder step's
  // loads: each RK4 stage's coil loads, weighted as Simpson's rule over the loop step, give
  // the moments int tau^k P dtau (k = 0..3), and those with the mode shapes at the start to
  // second order in tau (phi(t0 + tau) = phi + tau v phi' - tau^2 (v k_n)^2 phi / 2) the mean
  // and first moment of each modal load. A girder step ends early before any coil reaches a
  // pier (so each coil stays on one span through it; entries happen at its start) and at the
  // run's last step. Inside it the stages read the deflection under each coil from its value
  // and first three total time derivatives at the start t0 (w'' from the modal accelerations,
  // w''' with the modal load's rate from the previous girder step's fit), and the records read
  // the modal state from the exact solution under the start's load and that rate. Order in a
  // loop step from t: enter(t, t + dt) -> beginStep(t) -> the first stage (stageSample(t),
  // firstStage from its forces) -> record -> the three RK4 stages (stageSample(ts),
  // stageLoads) -> endStep.

  /// Loop steps per girder step: 1 ms (at least one step), fewer when the highest mode turns
  /// by more than 1 rad in that time.
  int girderStride() const { return girder_stride_; }

  /// Starts loop step t: at a girder step's start the mode shapes at t and the deflection with
  /// its rate under every coil; inside one the predicted modal state at t (for record).
  void beginStep(double t, const double* g, Data& d) const {
    SpanStep& st = d.step;
    st.stage = 0;
    if (st.sub == 0) {
      startGirderStep(t, g, d);
      return;
    }
    // Inside a girder step the records read the midspan values of the modal state at t by the
    // exact transition from t0 under the start's load with its assumed rate, f0 + f' tau
    // (startMidspans' table; the coils read their Taylor predictor); current() computes the
    // whole state on demand.
    st.now_valid = false;
    st.t_now = t;
    if (st.sub >= SpanStep::kMidTable) midspansAfter(st.sub, st, st.mid_now.data());
  }

  /// The plant's track sample at a stage time ts of the current girder step (from the loop's
  /// cache `track`, a plant::TrackCache) with the deflection added to every coil's rail and its
  /// total rate to the rail's rate, so that the plant's gaps lose w and their rates dw/dt (as
  /// deflect() does after the kinematics): at the girder step's start exactly w and dw/dt,
  /// inside it the cubic predictor. Added in place once per (ts, girder step): RK4's middle
  /// stages share one, and inside a girder step a loop step's end is the next one's start.
  template <class Plant, class Cache>
  const auto& stageSample(double ts, const Plant& plant, Cache& track, Data& d) const {
    const SpanStep& st = d.step;
    bool fresh = false;
    auto& out = track.atTagged(plant, ts, st.t, fresh);
    if (!fresh) return out;
    constexpr int n = static_cast<int>(std::tuple_size_v<decltype(out.rail)>);
    static_assert(n <= kMaxCoils);
    const double tau = ts - st.t;
    if (tau == 0.0) {
      for (int c = 0; c < n; ++c) {
        out.rail[c] += st.w0[c];
        out.rail_rate[c] += st.wd0[c];
      }
    } else {
      // Horner: w = w0 + tau (w' + tau/2 (w'' + tau/3 w''')), its rate alike.
      const double t2 = 0.5 * tau, t3 = tau / 3.0;
      for (int c = 0; c < n; ++c) {
        out.rail[c] += st.w0[c] + tau * (st.wd0[c] + t2 * (st.wdd0[c] + t3 * st.wddd0[c]));
        out.rail_rate[c] += st.wd0[c] + tau * (st.wdd0[c] + t2 * st.wddd0[c]);
      }
    }
    return out;
  }

  /// The loop step's first stage (at its start t, forces in `ws`): the modal derivative `dg`
  /// at t (at a girder step's start as derivative(), with the predictor's w''; inside one the
  /// predicted one) and the stage's share of the girder step's load.
  template <class Workspace>
  void firstStage(double t, const double* g, const Workspace& ws, double* dg, Data& d) const {
    constexpr int n = static_cast<int>(std::tuple_size_v<decltype(ws.force)>);
    SpanStep& st = d.step;
    if (st.sub > 0) {  // inside a girder step: the load only (endStep folds it in)
      for (int c = 0; c < n; ++c) st.stage_load[0][c] = ws.force[c] - ws.contact_force[c];
      return;
    }
    alignas(64) std::array<double, kMaxCoils> load;
    for (int c = 0; c < n; ++c) load[c] = ws.force[c] - ws.contact_force[c];
    firstStageFrom(t, g, load.data(), dg, d);
  }
  /// The same from every coil's girder load `load[c]` (N, down; coils as the plant's).
  void firstStageFrom(double t, const double* g, const double* load, double* dg, Data& d) const;

  /// One of the three later RK4 stages of the loop step (at ts, forces in `ws`), in order.
  template <class Workspace>
  void stageLoads(double ts, const Workspace& ws, Data& d) const {
    constexpr int n = static_cast<int>(std::tuple_size_v<decltype(ws.force)>);
    (void)ts;  // the stages' times are t + dt/2, t + dt/2, t + dt (endStep's fold)
    SpanStep& st = d.step;
    const int k = ++st.stage;
    auto& to = st.stage_load[k < 3 ? 1 : 2];
    if (k == 2)
      for (int c = 0; c < n; ++c) to[c] += ws.force[c] - ws.contact_force[c];
    else
      for (int c = 0; c < n; ++c) to[c] = ws.force[c] - ws.contact_force[c];
  }
  /// The same from every coil's girder load `load[c]`.
  void stageLoadsFrom(double ts, const double* load, Data& d) const {
    (void)ts;
    SpanStep& st = d.step;
    const int k = ++st.stage;
    auto& to = st.stage_load[k < 3 ? 1 : 2];
    for (int c = 0; c < coils_; ++c) to[c] = (k == 2 ? to[c] : 0.0) + load[c];
  }

  /// Ends the loop step from t (its end t + dt; `last`: the run's last step): its stage loads
  /// folded into the moments; at a girder step's end every loaded slot's modes advanced by
  /// their exact solution under the fitted straight-line modal load, the work of that load
  /// (closed form) and the damping's dissipation (the work the modal energy did not keep,
  /// exact for the same load) added to the two integrals. `dt` must be the scenario's sim.dt.
  void endStep(double t, double dt, bool last, double* g, Data& d) const {
    {
      // Fold the loop step's stage loads into the girder step's moments: Simpson's weights
      // dt/6, dt/3 (the two middle stages' sum), dt/6 at tau_s, tau_s + dt/2, tau_s + dt.
      SpanStep& st = d.step;
      const double ta = t - st.t, tb = ta + 0.5 * dt, tc = ta + dt;
      const double wa = dt / 6.0, wb = dt / 3.0, wc = dt / 6.0;
      const double a1 = wa * ta, b1 = wb * tb, c1 = wc * tc, a2 = a1 * ta, b2 = b1 * tb, c2 = c1 * tc;
      const double a3 = a2 * ta, b3 = b2 * tb, c3 = c2 * tc;
      const auto& pa = st.stage_load[0];
      const auto& pb = st.stage_load[1];
      const auto& pc = st.stage_load[2];
      for (int c = 0; c < kMaxCoils; ++c) {
        st.impulse[c] += wa * pa[c] + wb * pb[c] + wc * pc[c];
        st.moment[c] += a1 * pa[c] + b1 * pb[c] + c1 * pc[c];
        st.moment2[c] += a2 * pa[c] + b2 * pb[c] + c2 * pc[c];
        st.moment3[c] += a3 * pa[c] + b3 * pb[c] + c3 * pc[c];
      }
    }
    // The girder step goes on while no coil reaches a pier before the next loop step's end
    // (so no span enters either) and it is not the run's last step.
    if (++d.step.sub < girder_stride_ && !last && t + 2.5 * dt < d.step.t_cross && dt == step_dt_) return;
    endGirderStep(t, dt, last, g, d);
  }
  /// The modal state at the current loop step (at a girder step's start `g` itself, inside one
  /// the predicted state) [the guideway slice's layout].
  const double* current(const double* g, Data& d) const;
  /// True at a girder step's start: the slice and its derivative (firstStage's dg) are new.
  bool sliceChanged(const Data& d) const { return d.step.sub == 0; }

  /// The same from the girder load at each position (`load[p]`, N, down).
  void derivativeFromLoads(double t, const double* g, const double* load, double* dg) const {
    derivativeWith(sample(t), g, load, dg);
  }
  /// Deflection w, its total rate dw/dt = w_t + v w_x and (when `wt` is not null) its local
  /// rate w_t at every coil position at time t [m, m/s].
  void deflectionAt(double t, const double* g, double* w, double* wd, double* wt) const;

  /// Step boundary before the step from t to t_next: enters every span that a coil reaches by
  /// t_next (its loaded slot zeroed; the span that held it, which no coil is on, goes on
  /// vibrating outside the state).
  void enter(double t, double t_next, double* g, Data& d) const;
  /// Step boundary after the derivative `dg` at t: the outputs, each span's record, and at a
  /// girder step's start the free spans' propagation.
  void record(double t, const double* g, const double* dg, bool in_window, Data& d) const;
  /// End of the run: every span's record joins the dropped ones, sorted by span index.
  void finish(const double* g, Data& d) const;

  /// Modal energy of the loaded spans, sum (mu L / 4) (q'^2 + omega_n^2 q^2) [J].
  double modalEnergy(const double* g) const;
  /// Midspan value sum_n v_n sin(n pi / 2) of a span's modal vector `v` (q, q' or q'').
  double midspan(const double* v) const;

 private:
  explicit Spans(const Scenario& sc);
  void setCoils(const double* offsets, const double* loads, int n);
  const SpanSample& sample(double t) const {
    if (cache_[0].t == t) return cache_[0];
    if (cache_[1].t == t) return cache_[1];
    SpanSample& s = cache_[next_];
    next_ ^= 1;
    fill(t, s);
    return s;
  }
  void fill(double t, SpanSample& s) const;
  double energyOf(const double* q, const double* qd) const;
  double boundOf(const double* q, const double* qd) const;
  void release(int j, double t, double* g, Data& d) const;
  void drop(FreeSpan& f, Data& d) const;

  SpanModel model_;
  double speed_, x0_, t0_;
  int positions_ = 0;
  int coils_ = 0;
  std::array<double, kMaxPositions> offset_{};
  /// sin(n pi offset_p / L), cos(...) by mode n (0-based: n + 1) and position p.
  alignas(64) std::array<std::array<double, kMaxPositions>, kMaxModes> sin_nb_{}, cos_nb_{};
  std::array<int, kMaxCoils> position_of_coil_{};
  bool pairs_ = false;  ///< every position has exactly two coils, coils_at_[p]
  std::array<std::array<int, 2>, kMaxPositions> coils_at_{};
  double static_midspan_ = 0.0, static_midspan_beam_ = 0.0;
  std::array<double, kMaxModes> damping2_{}, stiffness2_{};  ///< 2 zeta omega_n, omega_n^2
  int girder_stride_ = 1;  ///< loop steps per girder step (girderStride())
  /// The transition over k loop steps, k = 0..girder_stride_ (the records' state inside a girder
  /// step), [k][entry a00, a01, a10, a11][mode].
  std::vector<std::array<std::array<double, kMaxModes>, 4>> sub_transition_;
  /// The same for the records' midspan prediction, [k][n] and [k][kMaxModes + n]: the weights of
  /// y and y' in the homogeneous part's value (lanes 0-3: a00, a01) and acceleration (lanes 4-7:
  /// -(2 zeta omega a10 + omega^2 a00), -(2 zeta omega a11 + omega^2 a01)) after k loop steps.
  std::vector<std::array<std::array<double, 2 * kLoaded>, 2 * kMaxModes>> sub_midspan_;
  // The loaded spans' exact transition over a whole girder step (girder_stride_ loop steps), by
  // entry of the 2x2 matrix, one lane per mode; 1 / omega_n^2; (v n pi / L)^2 (the convective part of w'').
  alignas(64) std::array<double, kMaxModes> step_a00_{}, step_a01_{}, step_a10_{}, step_a11_{};
  alignas(64) std::array<double, kMaxModes> inv_stiffness2_{}, convective2_{};
  alignas(64) std::array<double, kMaxModes> mid_weight_{};  ///< sin(n pi / 2) for n <= N, else 0
  double step_dt_ = 0.0;  ///< the loop step (sim.dt)
  /// The highest span that would enter at a step boundary from t to t_next (enter()'s test).
  std::int64_t enteringHi(double t, double t_next, std::int64_t& lo) const;
  void derivativeWith(const SpanSample& s, const double* g, const double* load, double* dg) const;
  /// The predicted state at t inside the girder step: the slice and its derivative into `out`
  /// (2 kStates numbers).
  void predict(double t, const double* g, Data& d, double* out) const;
  /// At a girder step's start (after the modal derivative): the records' midspan prediction's
  /// initial values (SpanStep::mid_y ..) and its table (SpanStep::mid_table).
  void startMidspans(const double* g, Data& d) const;
  /// The records' midspan prediction after k loop steps into `row` (SpanStep::mid_table's lanes).
  void midspansAfter(int k, const SpanStep& st, double* row) const;
  void endGirderStep(double t, double dt, bool last, double* g, Data& d) const;
  /// beginStep at a girder step's start: the mode shapes at t, the next pier crossing, the
  /// deflection and its rate under every coil.
  void startGirderStep(double t, const double* g, Data& d) const;
  /// The midspan values of the 4 loaded slots' modal vectors at v + index(j, 0).
  std::array<double, kLoaded> midspans(const double* v) const;
  /// True when some span enters at the step boundary from t to t_next.
  bool entryDue(double t, double t_next, const Data& d) const;
  /// The exact transition of every mode over h, entries [q, q'] <- [a00 a01; a10 a11] [q, q'].
  void transitionOver(double h, double* a00, double* a01, double* a10, double* a11) const;
  // The two most recent samples, keyed by the exact time (as plant::TrackCache); so a Spans
  // object is not to be shared between threads (each run builds its own).
  mutable std::array<SpanSample, 2> cache_{};
  mutable int next_ = 0;
};

}  // namespace maglev::guideway
