#include "maglev/sim/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <utility>

#include "maglev/analysis/beta1_rule.h"
#include "maglev/control/pidsat.h"
#include "maglev/control/robust_pi.h"
#include "maglev/guideway/spans.h"
#include "maglev/io/config.h"
#include "maglev/io/csv_writer.h"
#include "maglev/io/files.h"
#include "maglev/io/series_writer.h"
#include "maglev/io/text.h"
#include "maglev/magnet/force.h"
#include "maglev/metrics/comfort.h"
#include "maglev/metrics/sperling.h"
#include "maglev/plant/single_point.h"
#include "maglev/plant/vehicle.h"
#include "maglev/track/track.h"
#include "maglev/sim/chain.h"

namespace maglev::sim {

const char* statusName(RunStatus s) {
  switch (s) {
    case RunStatus::ok: return "ok";
    case RunStatus::diverged: return "diverged";
    case RunStatus::interrupted: return "interrupted";
  }
  return "unknown";
}

namespace {

bool isRobust(const Scenario& sc) { return sc.controller.type == "robustpi"; }

/// RobustPi, alone or behind UnitController (a run with user laws on some units).
template <class Ctrl>
constexpr bool kRobustCtrl = std::is_same_v<Ctrl, control::RobustPi> ||
                             std::is_same_v<Ctrl, control::UnitController<control::RobustPi>>;

/// Force law, track and plant built together (the plant refers to the other two).
template <class Plant>
struct Rig {
  magnet::LevitationForce force;
  track::Track track;
  Plant plant;
  Rig(const Scenario& sc, const std::atomic<bool>* stop)
      : force(sc.force),
        track(sc.track,
              sc.track.start_position + sc.track.speed * (0.0 - sc.track.start_time) - Plant::reach(sc),
              sc.track.start_position + sc.track.speed * (sc.sim.duration - sc.track.start_time) +
                  Plant::reach(sc),
              track::Track::kWholeProfileNodes, stop),
        plant(sc, force, track) {}
};

/// Controller columns recorded per unit for RobustPI.
constexpr const char* kControllerSignals[] = {"b_hat", "adaptive_gain", "adaptive_share"};

/// Chain columns per unit (docs/formats.md): with the coil or voltage actuator the chopper
/// voltage and the current command; in every chain run what the controllers saw.
constexpr const char* kActuatorSignals[] = {"voltage", "current_cmd"};
constexpr const char* kMeasurementSignals[] = {"gap_meas", "gap_rate_meas", "accel_meas",
                                               "current_meas"};
bool hasActuatorColumns(const Scenario& sc) { return sc.actuator.type != "ideal"; }

/// The elastic guideway's columns (docs/formats.md): the midspan deflection and acceleration
/// of the span under the reference point and its index, then each state slot's span index and
/// midspan deflection (what `maglev plot` draws the deflection along the track from).
std::vector<std::string> girderColumns() {
  std::vector<std::string> c = {"girder_deflection", "girder_accel", "girder_span"};
  for (int j = 0; j < guideway::kSlots; ++j) {
    c.push_back("girder_slot" + std::to_string(j) + "_span");
    c.push_back("girder_slot" + std::to_string(j) + "_midspan");
  }
  return c;
}

template <class Plant>
std::vector<std::string> allColumnsOf(const Scenario& sc) {
  std::vector<std::string> cols{"t"};
  for (auto& n : Plant::signalNames()) cols.push_back(n);
  if (isRobust(sc)) {
    for (const char* sig : kControllerSignals)
      for (int u = 0; u < Plant::kUnits; ++u) cols.push_back(sig + Plant::unitSuffix(u));
  }
  if (hasActuatorColumns(sc)) {
    for (const char* sig : kActuatorSignals)
      for (int u = 0; u < Plant::kUnits; ++u) cols.push_back(sig + Plant::unitSuffix(u));
  }
  if (usesChain(sc)) {
    for (const char* sig : kMeasurementSignals)
      for (int u = 0; u < Plant::kUnits; ++u) cols.push_back(sig + Plant::unitSuffix(u));
  }
  if (usesSpans(sc))
    for (auto& c : girderColumns()) cols.push_back(c);
  return cols;
}

template <class Plant>
std::vector<std::string> defaultColumnsOf(const Scenario& sc) {
  std::vector<std::string> cols{"t"};
  for (auto& n : Plant::defaultColumns()) cols.push_back(n);
  if (isRobust(sc)) {
    for (int u : Plant::defaultControllerUnits()) {
      cols.push_back("b_hat" + Plant::unitSuffix(u));
      cols.push_back("adaptive_gain" + Plant::unitSuffix(u));
    }
  }
  if (hasActuatorColumns(sc)) {
    for (int u : Plant::defaultControllerUnits())
      for (const char* sig : kActuatorSignals) cols.push_back(sig + Plant::unitSuffix(u));
  }
  if (sc.sensor.type != "ideal" || sc.sensor.rate != "true") {
    for (int u : Plant::defaultControllerUnits())
      for (const char* sig : {"gap_meas", "gap_rate_meas"}) cols.push_back(sig + Plant::unitSuffix(u));
  }
  if (usesSpans(sc)) {
    cols.push_back("girder_deflection");
    cols.push_back("girder_accel");
  }
  return cols;
}

/// '*' matches any run of characters (also none), '?' any one. Iterative, backtracking only to
/// the last '*': O(|pat| |s|) at worst (a recursive matcher is exponential in the number of
/// stars, and `--set output.columns=` with a few dozen of them hung the run before it started).
bool globMatch(std::string_view pat, std::string_view s) {
  constexpr std::size_t kNone = std::string_view::npos;
  std::size_t p = 0, i = 0, star = kNone, resume = 0;
  while (i < s.size()) {
    if (p < pat.size() && pat[p] == '*') {
      star = p++;
      resume = i;
    } else if (p < pat.size() && (pat[p] == '?' || pat[p] == s[i])) {
      ++p;
      ++i;
    } else if (star != kNone) {
      p = star + 1;
      i = ++resume;
    } else {
      return false;
    }
  }
  while (p < pat.size() && pat[p] == '*') ++p;
  return p == pat.size();
}

template <class Plant>
std::vector<std::string> resolveColumnsOf(const Scenario& sc) {
  const auto all = allColumnsOf<Plant>(sc);
  const auto def = defaultColumnsOf<Plant>(sc);
  std::vector<bool> chosen(all.size(), false);
  chosen[0] = true;  // t is always recorded
  for (const auto& req : sc.output.columns) {
    bool hit = false;
    for (std::size_t i = 0; i < all.size(); ++i) {
      const bool m = req == "all" ||
                     (req == "default" && std::find(def.begin(), def.end(), all[i]) != def.end()) ||
                     globMatch(req, all[i]);
      if (m) chosen[i] = true, hit = true;
    }
    if (!hit) {
      std::string best;
      std::size_t best_d = 1000;
      for (const auto& a : all) {
        const std::size_t d = io::editDistance(req, a);
        if (d < best_d) best_d = d, best = a;
      }
      std::string msg = "unknown column '" + req + "'";
      bool controller_column = false;  // a RobustPI column asked for under another controller
      if (!isRobust(sc)) {
        for (const char* sig : kControllerSignals)
          for (int u = 0; u < Plant::kUnits; ++u)
            controller_column |= globMatch(req, sig + Plant::unitSuffix(u));
      }
      if (controller_column) {
        msg += "; the b_hat, adaptive_gain and adaptive_share columns exist only with "
               "controller.type = \"robustpi\"";
      } else if (best_d <= std::max<std::size_t>(2, req.size() / 3)) {
        msg += "; did you mean '" + best + "'?";
      }
      msg += " (valid: default, all, a glob such as 'gap_*', or a column listed in docs/formats.md)";
      throw ColumnError(msg);
    }
  }
  std::vector<std::string> out;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (chosen[i]) out.push_back(all[i]);
  return out;
}

template <class Plant, class Ctrl, std::size_t... I, class Make>
std::array<Ctrl, Plant::kUnits> makeControllers(std::index_sequence<I...>, Make&& make) {
  return {(static_cast<void>(I), make(static_cast<int>(I)))...};
}

/// The Sperling index of a window's record, or null with the reason under `name` in
/// `not_computed` (metrics.not_computed): fewer than 4 rows, or no spectral bin in the band.
nlohmann::json sperlingOrNull(const std::vector<double>& a, double fs, const char* name,
                              nlohmann::json& not_computed) {
  if (a.size() < 4) {
    not_computed[name] = "fewer than 4 rows in the metrics window (" + std::to_string(a.size()) + ")";
    return nullptr;
  }
  try {
    const double w = metrics::sperlingIndex(a, fs);
    if (std::isfinite(w)) return w;  // never rate (or write) an index that is not a number
    not_computed[name] = "the index is not a finite number";
  } catch (const metrics::SperlingUndefined& e) {
    not_computed[name] = e.what();
  }
  return nullptr;
}

/// Safety net of metrics.json (docs/reliability.md): every number in `j` that is not finite
/// becomes null and its dotted path is appended to `paths`, so that no NaN or Inf is ever written
/// as a silent null. The divergence bound of the loop (sim/simulation.h) keeps `paths` empty.
void nullNonFinite(nlohmann::json& j, const std::string& path, nlohmann::json& paths) {
  if (j.is_number_float()) {
    if (!std::isfinite(j.get<double>())) {
      j = nullptr;
      paths.push_back(path);
    }
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) nullNonFinite(it.value(), path + "." + it.key(), paths);
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) nullNonFinite(j[i], path + "[" + std::to_string(i) + "]", paths);
  }
}

/// The chain's additions to metrics.json (docs/formats.md 3.6): per unit the voltage and
/// power figures, the run's energy balance and energy per km, and the components' derived
/// parameters.
template <class Plant, class Guideway>
void chainMetrics(const Scenario& sc, const Chain<Plant, Guideway>& chain,
                  const ChainAccumulator<Plant::kUnits>& cacc, const WindowAccumulator<Plant::kUnits>& acc,
                  const std::vector<std::string>& units, nlohmann::json& m) {
  using nlohmann::json;
  const auto& ld = chain.loopDesign();
  json act = {{"type", sc.actuator.type}};
  if (chain.currentIsState()) {
    const double steps = static_cast<double>(std::max<long long>(acc.steps, 1));
    for (int u = 0; u < Plant::kUnits; ++u) {
      json& uj = m["units"][units[u]];
      uj["peak_voltage"] = cacc.volt_max[u];
      uj["rms_voltage"] = std::sqrt(cacc.volt_sq[u] / steps);
      uj["time_at_voltage_limit"] = static_cast<double>(cacc.at_volt_limit[u]) * sc.sim.dt;
      uj["power_mean"] = cacc.power_sum[u] / steps;
      uj["power_peak"] = cacc.power_max[u];
    }
    const double window_energy = cacc.energy_last - cacc.energy_first;
    const double balance = cacc.e_in - cacc.e_resistive - cacc.e_mech - (cacc.w_end - cacc.w_start);
    m["energy"] = {
        {"electrical_J", cacc.e_in},
        {"resistive_J", cacc.e_resistive},
        {"mechanical_J", cacc.e_mech},
        {"magnetic_start_J", cacc.w_start},
        {"magnetic_end_J", cacc.w_end},
        {"balance_residual_J", balance},
        {"balance_residual_relative", cacc.e_in != 0.0 ? balance / std::abs(cacc.e_in) : 0.0},
        {"window_electrical_J", window_energy},
        {"per_km_kWh", cacc.window_distance > 0.0
                           ? json(window_energy / cacc.window_distance * 1000.0 / 3.6e6)
                           : json(nullptr)}};
    act["current_loop"] = sc.actuator.current_loop;
    act["kp"] = ld.kp;
    act["ki"] = ld.ki;
    act["unit_inductance_target_H"] = ld.inductance;
    act["loop_pole"] = ld.pole;
    act["loop_time_constant_s"] = ld.time_constant;
    act["loop_static_gain"] = ld.static_gain;
  }
  const auto& sd = chain.sensorDesign();
  json sens = {{"type", sc.sensor.type}, {"rate", sc.sensor.rate}};
  if (sd.real) {
    sens["gap_filter_pole"] = sd.gap_a;
    sens["gap_delay_periods"] = sd.gap_delay;
    sens["accel_filter_pole"] = sd.accel_a;
  }
  if (sd.rate == sensor::RateKind::difference) sens["rate_filter_pole"] = sd.rate_a;
  if (sd.rate == sensor::RateKind::observer) {
    sens["observer_l1"] = sd.l1;
    sens["observer_l2"] = sd.l2;
    sens["observer_phi"] = {{sd.phi[0][0], sd.phi[0][1]}, {sd.phi[1][0], sd.phi[1][1]}};
    sens["observer_gamma"] = {{sd.gamma[0][0], sd.gamma[0][1]}, {sd.gamma[1][0], sd.gamma[1][1]}};
  }
  json loads = {{"payload_mass", sc.load.payload_mass},
                {"feedforward_payload", sc.load.feedforward_payload},
                {"force", sc.load.force.type}};
  if (Plant::kHasBody) {
    loads["payload_x"] = sc.load.payload_x;
    loads["payload_y"] = sc.load.payload_y;
    loads["pitch_moment"] = sc.load.pitch_moment.type;
    loads["roll_moment"] = sc.load.roll_moment.type;
  }
  m["chain"] = {{"actuator", act}, {"sensors", sens}, {"loads", loads}};
}

/// The elastic guideway's metrics (docs/formats.md 3.7): the model's modal parameters, the
/// static reference, each span's largest midspan deflection and its DAF, the energy balance.
void guidewayMetrics(const Scenario& sc, const guideway::Spans& gw, const guideway::SpansData& d,
                     const double* g, nlohmann::json& m) {
  using nlohmann::json;
  const auto& md = gw.model();
  json freq = json::array();
  for (int n = 1; n <= md.modes; ++n) freq.push_back(md.frequencyHz(n));
  const double ref = gw.staticMidspanReference();
  json spans = json::array();
  double worst = 0.0, worst_accel = 0.0, residual_ratio = 0.0;
  std::int64_t worst_span = -1;
  for (const auto& r : d.done) {
    spans.push_back({{"index", r.index},
                     {"start_m", md.spanStart(r.index)},
                     {"max_midspan_mm", r.max_midspan * 1e3},
                     {"time_of_max", r.time_of_max},
                     {"daf", ref > 0.0 ? r.max_midspan / ref : 0.0},
                     {"peak_accel", r.peak_accel},
                     {"residual_mm", r.residual * 1e3},
                     {"live_at_end", r.live_at_end}});
    if (r.max_midspan > worst) worst = r.max_midspan, worst_span = r.index;
    worst_accel = std::max(worst_accel, r.peak_accel);
    if (!r.live_at_end && r.max_midspan > 0.0) residual_ratio = std::max(residual_ratio, r.residual / r.max_midspan);
  }
  const double work = g[guideway::Spans::kWork], dissipated = g[guideway::Spans::kDissipated];
  const double energy = gw.modalEnergy(g);
  m["guideway"] = {
      {"type", sc.guideway.type},
      {"span_length", md.length},
      {"modes", md.modes},
      {"frequencies_hz", freq},
      {"modal_mass_kg", md.modalMass()},
      {"damping_ratio", md.damping_ratio},
      {"loaded_slots", guideway::kLoaded},
      {"free_spans", guideway::kFree},
      {"static_midspan_mm", ref * 1e3},
      {"static_midspan_beam_mm", gw.staticMidspanBeam() * 1e3},
      {"max_midspan_mm", worst * 1e3},
      {"daf", ref > 0.0 ? worst / ref : 0.0},
      {"daf_span", worst_span},
      {"peak_midspan_accel", worst_accel},
      {"dropped_residual_ratio", residual_ratio},
      {"spans", spans},
      {"energy", {{"work_J", work},
                  {"dissipated_J", dissipated},
                  {"modal_J", energy},
                  {"released_J", d.released_energy},
                  {"balance_residual_J", work - dissipated - energy - d.released_energy}}}};
}

/// Which loop runs: sim/simulation.h (every Part II model off), or the chain of sim/chain.h
/// on the rigid guideway or on the elastic one.
enum class Loop { ideal, chain, spans };

/// Runs `ctrls` on the rig's plant in the loop `kLoop` and builds the report.
template <Loop kLoop, class Plant, class Ctrl>
RunResult runWith(const Scenario& sc, const Rig<Plant>& rig, std::array<Ctrl, Plant::kUnits>& ctrls,
                  const RunOptions& opt, double beta1) {
  constexpr bool kChain = kLoop != Loop::ideal;
  using Guideway = std::conditional_t<kLoop == Loop::spans, guideway::Spans, RigidGuideway>;
  const auto t0 = std::chrono::steady_clock::now();
  RunResult res;
  const auto all = allColumnsOf<Plant>(sc);
  res.columns = resolveColumnsOf<Plant>(sc);
  std::vector<int> pick;
  for (const auto& c : res.columns)
    pick.push_back(static_cast<int>(std::find(all.begin(), all.end(), c) - all.begin()));

  const Plant& plant = rig.plant;
  // The chain's model (built before any file is created: a bad setup throws here).
  std::unique_ptr<Chain<Plant, Guideway>> chain;
  std::unique_ptr<ChainData<Plant, Guideway>> data;
  if constexpr (kChain) {
    chain = std::make_unique<Chain<Plant, Guideway>>(sc, plant);
    data = std::make_unique<ChainData<Plant, Guideway>>(*chain, sc, plant.unitNames());
    if constexpr (kLoop == Loop::spans) {
      // One record per span the run passes, allocated once.
      const double travel = std::abs(sc.track.speed) * sc.sim.duration + 2.0 * Plant::reach(sc);
      data->guideway.done.reserve(static_cast<std::size_t>(travel / sc.guideway.span_length) + 2 * guideway::kSlots);
    }
    // The accelerometer and the current sensor are sampled only when read: by the observer or
    // the coil's current loop, a user law, or a recorded column (the other sensors' bits do not
    // depend on it: each sensor's noise is its own stream).
    auto recorded = [&](const char* prefix) {
      return std::any_of(res.columns.begin(), res.columns.end(),
                         [&](const std::string& c) { return c.rfind(prefix, 0) == 0; });
    };
    data->need_accel = control::kIsUnitController<Ctrl> || sc.sensor.rate == "observer" ||
                       recorded("accel_meas");
    data->sensors.setReaders(data->need_accel, control::kIsUnitController<Ctrl> || chain->currentIsState() ||
                                                   recorded("current_meas"));
    if constexpr (control::kIsUnitController<Ctrl>) {
      for (int u = 0; u < Plant::kUnits; ++u) data->voltage_out[u] = ctrls[u].outputsVoltage() ? 1 : 0;
    }
  }

  std::unique_ptr<io::SeriesWriter> csv;  // timeseries.csv or .h5 (output.format)
  if (!opt.out_dir.empty()) {
    io::createFolder(opt.out_dir);
    csv = io::openSeriesWriter(sc.output.format, opt.out_dir, res.columns);
  }
  if (opt.keep_series) res.series.assign(res.columns.size(), {});

  const int n_plant = static_cast<int>(Plant::signalNames().size());
  std::vector<double> values(all.size()), row(pick.size());
  WindowAccumulator<Plant::kUnits> acc;
  ChainAccumulator<Plant::kUnits> cacc;
  const int places = std::max(Plant::kCoils, Plant::kUnits);
  EventLog events(places, sc.sim.dt, sc.sim.metrics_from);
  const bool actuator_columns = hasActuatorColumns(sc);
  const bool measurement_columns = usesChain(sc);

  // Fills the plant's and the controllers' columns; returns the index after them.
  auto fill = [&](double t, const typename Plant::State& x, const typename Plant::State& dx,
                  const typename Plant::Currents& cur, const typename Plant::Workspace& ws) {
    values[0] = t;
    plant.signals(t, x, dx, cur, ws, values.data() + 1);
    int k = 1 + n_plant;
    if constexpr (kRobustCtrl<Ctrl>) {
      for (int u = 0; u < Plant::kUnits; ++u) values[k++] = ctrls[u].telemetry().b_hat;
      for (int u = 0; u < Plant::kUnits; ++u) values[k++] = ctrls[u].telemetry().adaptive_gain;
      for (int u = 0; u < Plant::kUnits; ++u) values[k++] = ctrls[u].telemetry().adaptive_share;
    }
    return k;
  };
  auto emit = [&]() {
    bool finite = true;
    for (std::size_t i = 0; i < pick.size(); ++i) {
      row[i] = values[pick[i]];
      finite = finite && std::isfinite(row[i]);
    }
    if (!finite) return false;  // never written: the loop stops with status diverged
    if (csv) csv->row(row.data(), row.size());
    if (opt.keep_series)
      for (std::size_t i = 0; i < pick.size(); ++i) res.series[i].push_back(row[i]);
    return true;
  };

  LoopInfo info;
  if constexpr (kChain) {
    auto on_row = [&](double t, const typename Plant::State& x, const typename Plant::State& dx,
                      const typename Plant::Currents& cur, const typename Plant::Workspace& ws,
                      const plant::MetricSignals&, const ChainData<Plant, Guideway>& d) {
      int k = fill(t, x, dx, cur, ws);
      if (actuator_columns) {
        for (int u = 0; u < Plant::kUnits; ++u) values[k++] = d.held.voltage[u];
        for (int u = 0; u < Plant::kUnits; ++u) values[k++] = d.commanded[u];
      }
      if (measurement_columns) {
        for (int u = 0; u < Plant::kUnits; ++u) values[k++] = d.meas[u].gap;
        for (int u = 0; u < Plant::kUnits; ++u) values[k++] = d.meas[u].gap_rate;
        for (int u = 0; u < Plant::kUnits; ++u) values[k++] = d.meas[u].accel;
        for (int u = 0; u < Plant::kUnits; ++u) values[k++] = d.meas[u].current;
      }
      if constexpr (kLoop == Loop::spans) {
        const auto& g = d.guideway;
        values[k++] = g.centre_midspan;
        values[k++] = g.centre_accel;
        values[k++] = static_cast<double>(g.centre_span);
        for (int j = 0; j < guideway::kSlots; ++j) {
          values[k++] = static_cast<double>(g.slot_span[j]);
          values[k++] = g.slot_midspan[j];
        }
      }
      return emit();
    };
    info = simulateChain(sc, *chain, ctrls, *data, acc, cacc, events, on_row, opt.stop, opt.progress);
    if (data->error) std::rethrow_exception(data->error);
  } else {
    auto on_row = [&](double t, const typename Plant::State& x, const typename Plant::State& dx,
                      const typename Plant::Currents& cur, const typename Plant::Workspace& ws,
                      const plant::MetricSignals&) {
      fill(t, x, dx, cur, ws);
      return emit();
    };
    info = simulate(sc, plant, ctrls, acc, events, on_row, opt.stop, opt.progress);
  }
  res.status = info.status;

  // ---- metrics.json ----
  using nlohmann::json;
  const double fs = 1.0 / sc.output.every;
  const auto units = plant.unitNames();
  json unit_json = json::object();
  for (int u = 0; u < Plant::kUnits; ++u) {
    const metrics::UnitStats us = acc.unit(u);
    const double steps = static_cast<double>(std::max<long long>(acc.steps, 1));
    unit_json[units[u]] = {{"max_e_mm", us.error.max_abs * 1e3},
                           {"e_rms_mm", us.error.rms() * 1e3},
                           {"peak_current", us.current.max_abs},
                           {"rms_current", us.current.rms()},
                           {"time_at_limit", static_cast<double>(us.steps_at_limit) * sc.sim.dt},
                           {"share_at_limit", static_cast<double>(us.steps_at_limit) / steps}};
  }
  json m = json::object();
  m["window"] = {{"from", sc.sim.metrics_from}, {"to", info.t_end}, {"steps", acc.steps},
                 {"rows", acc.body[0].size()}};
  const metrics::UnitStats fr = acc.unit(Plant::kFrontUnit);
  const metrics::UnitStats rr = acc.unit(Plant::kRearUnit);
  m["front_unit"] = units[Plant::kFrontUnit];
  m["rear_unit"] = units[Plant::kRearUnit];
  m["max_e_front_mm"] = fr.error.max_abs * 1e3;
  m["max_e_rear_mm"] = rr.error.max_abs * 1e3;
  m["e_rms_front_mm"] = fr.error.rms() * 1e3;
  m["e_rms_rear_mm"] = rr.error.rms() * 1e3;
  m["a_m_rms"] = acc.magnet_accel.rms();
  m["a_m_rms_raw"] = acc.magnet_accel_raw.rms();
  m["W_signal"] = Plant::kSperlingSignal;
  json not_computed = json::object();
  m["W"] = sperlingOrNull(acc.body[0], fs, "W", not_computed);
  m["W_rating"] = m["W"].is_number() ? json(metrics::sperlingRating(m["W"].get<double>())) : json(nullptr);
  if (Plant::kHasBody) {
    m["W_front_end"] = sperlingOrNull(acc.body[1], fs, "W_front_end", not_computed);
    m["W_rear_end"] = sperlingOrNull(acc.body[2], fs, "W_rear_end", not_computed);
  }
  if (plant.hasCurve()) {
    m["W_raw"] = sperlingOrNull(acc.body_raw[0], fs, "W_raw", not_computed);
  } else {
    m["W_raw"] = m["W"];
    if (not_computed.contains("W")) not_computed["W_raw"] = not_computed["W"];
  }
  m["not_computed"] = not_computed;  // {} unless an index could not be computed, with why
  // Ride comfort (SPEC 13) of the same rows as W: ISO 2631 / EN 12299 weighted figures.
  m["comfort"] = metrics::comfortJson(acc.body[0], acc.body[1], acc.body[2], fs, Plant::kHasBody);
  const std::int64_t contacts_window = events.countInWindow(EventKind::skid_contact) +
                                       events.countInWindow(EventKind::rail_contact);
  m["contacts"] = contacts_window;
  m["contacts_total"] = events.count(EventKind::skid_contact) + events.count(EventKind::rail_contact);
  m["units"] = unit_json;
  json ctrl = {{"type", sc.controller.type}};
  if constexpr (kRobustCtrl<Ctrl>) {
    ctrl["beta1"] = beta1;
    ctrl["b_hat_front_final"] = ctrls[Plant::kFrontUnit].bHat();
    ctrl["adaptive_share_front_final"] = ctrls[Plant::kFrontUnit].telemetry().adaptive_share;
  } else {
    ctrl["feedforward_current"] = !sc.controller.pidsat.feedforward ? 0.0
                                  : sc.controller.pidsat.feedforward_current > 0.0
                                      ? sc.controller.pidsat.feedforward_current
                                      : plant.feedforwardCurrent();
  }
  if constexpr (control::kIsUnitController<Ctrl>) {
    json custom = json::array();
    for (int u = 0; u < Plant::kUnits; ++u)
      if (ctrls[u].isCustom()) custom.push_back(units[u]);
    ctrl["custom_units"] = custom;
  }
  m["controller"] = ctrl;
  m["eddy_factor_lead"] = plant.leadEddyFactor();
  // The chain's metrics when a Part II model is on (a run in the chain only for its user laws
  // reports what the ideal loop reports).
  if constexpr (kChain) {
    if (usesChain(sc)) chainMetrics(sc, *chain, cacc, acc, units, m);
  }
  if constexpr (kLoop == Loop::spans)
    guidewayMetrics(sc, chain->guideway(), data->guideway, data->guideway.final_state.data(), m);
  json non_finite = json::array();
  nullNonFinite(m, "metrics", non_finite);
  m["not_finite"] = non_finite;  // [] unless a metric could not be computed as a number

  const bool failed = info.status != RunStatus::ok || contacts_window > 0;
  res.report = {{"status", statusName(info.status)},
                {"failure", failed},
                {"metrics", m},
                {"events", events.toJson(plant.coilNames(), units)},
                {"scenario", scenarioToJson(sc)},
                {"run", {{"steps", info.steps_done},
                         {"t_end", info.t_end},
                         {"version", MAGLEV_VERSION}}}};
  if constexpr (kChain) {
    res.report["run"]["loop"] = "chain";
    if (usesChain(sc)) res.report["events"]["faults"] = data->faults.toJson(units, sc.sim.control_period);
  }
  res.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.report["run"]["wall_time_s"] = res.wall_time;
  if (csv) {
    // The pair is one result (io/files.h): both files are complete under their temporary names
    // before either is renamed, metrics.json records the series' size and digest (so a reader can
    // tell the pair belongs together), and the two are committed as a set, metrics.json last.
    csv->finish();
    const std::string series_name = io::seriesFileName(sc.output.format);
    res.report["run"]["timeseries"] = io::seriesRecord(series_name, csv->file().digest());
    // error_handler_t::replace: a text key set to bytes that are not UTF-8 (`--set name=...`)
    // becomes U+FFFD instead of an exception that would lose metrics.json after the run.
    io::PendingFile metrics_file(opt.out_dir + "/metrics.json");
    metrics_file.write(res.report.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
    // A series file of the other format in the folder is a previous run's: it goes with the old
    // metrics.json (removed under the same lock), so the folder never holds two runs' series.
    const std::string other = opt.out_dir + "/" + io::seriesFileName(sc.output.format == "hdf5" ? "csv" : "hdf5");
    io::commitTogether({&csv->file(), &metrics_file}, {other});
  }
  return res;
}

/// Runs with the built-in controllers `make(u)`, or, when `laws` holds a user law for some unit,
/// with UnitControllers: the user law there, the built-in controller elsewhere. Runs with user
/// laws, or with some Part II model on, go through the chain loop (sim/chain.h: it measures
/// every field of control::Measurement); the others through the loop of sim/simulation.h.
template <class Plant, class Builtin, class Make>
RunResult runControllers(const Scenario& sc, const Rig<Plant>& rig, const RunOptions& opt,
                         double beta1, std::vector<control::ControlLaw>& laws, Make&& make) {
  constexpr auto seq = std::make_index_sequence<Plant::kUnits>{};
  const bool voltage = sc.actuator.type == "voltage";
  if (std::none_of(laws.begin(), laws.end(), [](const control::ControlLaw& l) { return bool(l); })) {
    if (voltage)
      throw std::invalid_argument(
          "key 'actuator.type': \"voltage\" takes the chopper voltage from a user controller "
          "(Python, or a C++ control::ControlLaw) and this run has none; \"coil\" puts the "
          "built-in controllers behind the current loop");
    auto ctrls = makeControllers<Plant, Builtin>(seq, make);
    if (usesSpans(sc)) return runWith<Loop::spans>(sc, rig, ctrls, opt, beta1);
    if (opt.force_chain || usesChain(sc)) return runWith<Loop::chain>(sc, rig, ctrls, opt, beta1);
    return runWith<Loop::ideal>(sc, rig, ctrls, opt, beta1);
  }
  using Unit = control::UnitController<Builtin>;
  auto ctrls = makeControllers<Plant, Unit>(seq, [&](int u) {
    if (!laws[u]) return Unit(make(u));
    return voltage ? Unit(control::CustomController::voltageLaw(std::move(laws[u])))
                   : Unit(control::CustomController(std::move(laws[u]), sc.controller.current_max));
  });
  if (usesSpans(sc)) return runWith<Loop::spans>(sc, rig, ctrls, opt, beta1);
  return runWith<Loop::chain>(sc, rig, ctrls, opt, beta1);
}

/// PIDSAT's feedforward per unit told the payload (load.feedforward_payload): each unit's
/// static-equilibrium current at the target gap for its share of the loaded weight. The
/// vehicle's body, rigid on 20 equal springs, shares the payload's weight as
/// Loads::springShares; a module carries its two springs and itself on its two units, which at
/// +-0.7 m balance the springs' moment about its centre (+-1.3 m).
template <class Plant>
std::vector<double> payloadFeedforward(const Scenario& sc, const Plant& plant,
                                       const magnet::LevitationForce& force) {
  const double g = sc.sim.gravity, gap = sc.sim.target_gap, mp = sc.load.payload_mass;
  std::vector<double> out(Plant::kUnits);
  if constexpr (Plant::kHasBody) {
    const auto shares = load::Loads<Plant>::springShares(plant, mp, sc.load.payload_x, sc.load.payload_y, g);
    const double preload = sc.vehicle.body_mass * g / Plant::kSprings;
    const double ratio = plant.springX(0) / (0.5 * (plant.coilX(0) + plant.coilX(1)));
    for (int m = 0; m < Plant::kModules; ++m) {
      const double sa = preload + shares[2 * m], sb = preload + shares[2 * m + 1];
      const double total = sa + sb + sc.vehicle.module_mass * g, diff = ratio * (sa - sb);
      out[2 * m] = force.equilibriumCurrent(gap, 0.25 * (total + diff), 1.0);
      out[2 * m + 1] = force.equilibriumCurrent(gap, 0.25 * (total - diff), 1.0);
    }
  } else {
    out[0] = force.equilibriumCurrent(gap, (sc.single_point.mass + mp) * g / Plant::kCoils, 1.0);
  }
  return out;
}

template <class Plant>
RunResult runPlant(const Scenario& sc, const RunOptions& opt) {
  resolveColumnsOf<Plant>(sc);  // fail on bad columns before building anything
  // An output that cannot be written (metrics.json a directory) fails now, not after the run.
  if (!opt.out_dir.empty())
    io::checkOutputTargets({opt.out_dir + "/" + io::seriesFileName(sc.output.format), opt.out_dir + "/metrics.json"});
  std::unique_ptr<Rig<Plant>> rig;
  try {
    rig = std::make_unique<Rig<Plant>>(sc, opt.stop);
  } catch (const track::SynthesisStopped&) {
    throw SetupInterrupted();
  }
  const Plant& plant = rig->plant;
  try {
    (void)plant.feedforwardCurrent();  // the static load must be carriable at the target gap
  } catch (const std::domain_error& e) {
    throw std::invalid_argument(std::string("the static load cannot be levitated at sim.target_gap: ") +
                                e.what());
  }
  const double ts = sc.sim.control_period;
  std::vector<control::ControlLaw> laws;  // user laws per unit (empty: none)
  if (opt.custom_controller)
    for (int u = 0; u < Plant::kUnits; ++u) laws.push_back(opt.custom_controller(u));
  if (isRobust(sc)) {
    const double beta1 = analysis::resolvedBeta1(sc);
    return runControllers<Plant, control::RobustPi>(sc, *rig, opt, beta1, laws, [&](int) {
      return control::RobustPi(sc.controller.robustpi, beta1, sc.controller.current_max,
                               sc.sim.target_gap, ts);
    });
  }
  const double ff = !sc.controller.pidsat.feedforward             ? 0.0
                    : sc.controller.pidsat.feedforward_current > 0.0 ? sc.controller.pidsat.feedforward_current
                                                                     : plant.feedforwardCurrent();
  std::vector<double> ffs(Plant::kUnits, ff);
  if (sc.controller.pidsat.feedforward && sc.controller.pidsat.feedforward_current == 0.0 &&
      sc.load.feedforward_payload && sc.load.payload_mass != 0.0) {
    try {
      ffs = payloadFeedforward(sc, plant, rig->force);
    } catch (const std::domain_error& e) {
      throw std::invalid_argument(std::string("key 'load.feedforward_payload': the payload's static "
                                              "load cannot be levitated at sim.target_gap: ") + e.what());
    }
  }
  return runControllers<Plant, control::PidSat>(sc, *rig, opt, 0.0, laws, [&](int u) {
    return control::PidSat(sc.controller.pidsat, sc.controller.current_max, sc.sim.target_gap,
                           ffs[u], ts);
  });
}

}  // namespace

RunResult runScenario(const Scenario& sc, const RunOptions& opt) {
  if (sc.sim.plant == "vehicle") return runPlant<plant::Vehicle>(sc, opt);
  return runPlant<plant::SinglePoint>(sc, opt);
}

std::vector<std::string> resolveColumns(const Scenario& sc) {
  if (sc.sim.plant == "vehicle") return resolveColumnsOf<plant::Vehicle>(sc);
  return resolveColumnsOf<plant::SinglePoint>(sc);
}

std::vector<std::string> availableColumns(const Scenario& sc) {
  if (sc.sim.plant == "vehicle") return allColumnsOf<plant::Vehicle>(sc);
  return allColumnsOf<plant::SinglePoint>(sc);
}

double resolvedBeta1(const Scenario& sc) { return analysis::resolvedBeta1(sc); }

}  // namespace maglev::sim
