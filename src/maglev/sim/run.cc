#include "maglev/sim/run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <utility>

#include "maglev/control/design.h"
#include "maglev/control/pidsat.h"
#include "maglev/control/robust_pi.h"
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
              sc.track.speed * (0.0 - sc.track.start_time) - Plant::reach(sc),
              sc.track.speed * (sc.sim.duration - sc.track.start_time) + Plant::reach(sc),
              track::Track::kWholeProfileNodes, stop),
        plant(sc, force, track) {}
};

/// Controller columns recorded per unit for RobustPI.
constexpr const char* kControllerSignals[] = {"b_hat", "adaptive_gain", "adaptive_share"};

template <class Plant>
std::vector<std::string> allColumnsOf(const Scenario& sc) {
  std::vector<std::string> cols{"t"};
  for (auto& n : Plant::signalNames()) cols.push_back(n);
  if (isRobust(sc)) {
    for (const char* sig : kControllerSignals)
      for (int u = 0; u < Plant::kUnits; ++u) cols.push_back(sig + Plant::unitSuffix(u));
  }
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

template <class Plant, class Ctrl>
RunResult runWith(const Scenario& sc, const Rig<Plant>& rig, std::array<Ctrl, Plant::kUnits>& ctrls,
                  const RunOptions& opt, double beta1) {
  const auto t0 = std::chrono::steady_clock::now();
  RunResult res;
  const auto all = allColumnsOf<Plant>(sc);
  res.columns = resolveColumnsOf<Plant>(sc);
  std::vector<int> pick;
  for (const auto& c : res.columns)
    pick.push_back(static_cast<int>(std::find(all.begin(), all.end(), c) - all.begin()));

  std::unique_ptr<io::SeriesWriter> csv;  // timeseries.csv or .h5 (output.format)
  if (!opt.out_dir.empty()) {
    io::createFolder(opt.out_dir);
    csv = io::openSeriesWriter(sc.output.format, opt.out_dir, res.columns);
  }
  if (opt.keep_series) res.series.assign(res.columns.size(), {});

  const Plant& plant = rig.plant;
  const int n_plant = static_cast<int>(Plant::signalNames().size());
  std::vector<double> values(all.size()), row(pick.size());
  WindowAccumulator<Plant::kUnits> acc;
  const int places = std::max(Plant::kCoils, Plant::kUnits);
  EventLog events(places, sc.sim.dt, sc.sim.metrics_from);

  auto on_row = [&](double t, const typename Plant::State& x, const typename Plant::State& dx,
                    const typename Plant::Currents& cur, const typename Plant::Workspace& ws,
                    const plant::MetricSignals&) {
    values[0] = t;
    plant.signals(t, x, dx, cur, ws, values.data() + 1);
    if constexpr (kRobustCtrl<Ctrl>) {
      int k = 1 + n_plant;
      for (int u = 0; u < Plant::kUnits; ++u) values[k++] = ctrls[u].telemetry().b_hat;
      for (int u = 0; u < Plant::kUnits; ++u) values[k++] = ctrls[u].telemetry().adaptive_gain;
      for (int u = 0; u < Plant::kUnits; ++u) values[k++] = ctrls[u].telemetry().adaptive_share;
    }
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

  const LoopInfo info = simulate(sc, plant, ctrls, acc, events, on_row, opt.stop, opt.progress);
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
    ctrl["feedforward_current"] = sc.controller.pidsat.feedforward ? plant.feedforwardCurrent() : 0.0;
  }
  if constexpr (control::kIsUnitController<Ctrl>) {
    json custom = json::array();
    for (int u = 0; u < Plant::kUnits; ++u)
      if (ctrls[u].isCustom()) custom.push_back(units[u]);
    ctrl["custom_units"] = custom;
  }
  m["controller"] = ctrl;
  m["eddy_factor_lead"] = plant.leadEddyFactor();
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
/// with UnitControllers: the user law there, the built-in controller elsewhere.
template <class Plant, class Builtin, class Make>
RunResult runControllers(const Scenario& sc, const Rig<Plant>& rig, const RunOptions& opt,
                         double beta1, std::vector<control::ControlLaw>& laws, Make&& make) {
  constexpr auto seq = std::make_index_sequence<Plant::kUnits>{};
  if (std::none_of(laws.begin(), laws.end(), [](const control::ControlLaw& l) { return bool(l); })) {
    auto ctrls = makeControllers<Plant, Builtin>(seq, make);
    return runWith(sc, rig, ctrls, opt, beta1);
  }
  using Unit = control::UnitController<Builtin>;
  auto ctrls = makeControllers<Plant, Unit>(seq, [&](int u) {
    return laws[u] ? Unit(control::CustomController(std::move(laws[u]), sc.controller.current_max))
                   : Unit(make(u));
  });
  return runWith(sc, rig, ctrls, opt, beta1);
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
    const double beta1 = sc.controller.robustpi.beta1 > 0.0 ? sc.controller.robustpi.beta1
                                                          : control::designBeta1(sc);
    return runControllers<Plant, control::RobustPi>(sc, *rig, opt, beta1, laws, [&](int) {
      return control::RobustPi(sc.controller.robustpi, beta1, sc.controller.current_max,
                               sc.sim.target_gap, ts);
    });
  }
  const double ff = sc.controller.pidsat.feedforward ? plant.feedforwardCurrent() : 0.0;
  return runControllers<Plant, control::PidSat>(sc, *rig, opt, 0.0, laws, [&](int) {
    return control::PidSat(sc.controller.pidsat, sc.controller.current_max, sc.sim.target_gap,
                           ff, ts);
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

double resolvedBeta1(const Scenario& sc) {
  return sc.controller.robustpi.beta1 > 0.0 ? sc.controller.robustpi.beta1
                                            : control::designBeta1(sc);
}

}  // namespace maglev::sim
