#include "maglev/tune/tune.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <nlopt.hpp>
#include <toml++/toml.h>

#include "maglev/analysis/beta1_rule.h"
#include "maglev/analysis/design.h"
#include "maglev/analysis/linear_system.h"
#include "maglev/io/config.h"
#include "maglev/io/csv_writer.h"
#include "maglev/io/files.h"
#include "maglev/sim/run.h"

namespace maglev::tune {

namespace fs = std::filesystem;
using nlohmann::json;

int Constraints::count() const {
  int n = 0;
  for (double v : {min_damping, max_sensitivity, min_gain_margin_db, min_gain_reduction_db, min_phase_margin_deg,
                   min_delay_margin_ms, max_crossover_hz, max_peak_current, max_peak_voltage})
    n += std::isnan(v) ? 0 : 1;
  return n + (no_contact ? 1 : 0) + static_cast<int>(metrics.size());
}

std::vector<std::string> tuneMetrics() {
  return {"max_e_front_mm", "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm", "a_m_rms",   "a_m_rms_raw",
          "W",              "W_front_end",   "W_rear_end",     "W_raw",         "contacts", "max_peak_current",
          "max_time_at_limit"};
}

namespace {

const std::vector<std::string> kUnitFields = {"max_e_mm", "e_rms_mm", "peak_current", "rms_current", "time_at_limit",
                                              "share_at_limit"};

bool knownMetric(const std::string& m) {
  const auto top = tuneMetrics();
  if (std::find(top.begin(), top.end(), m) != top.end()) return true;
  if (m.rfind("units.", 0) != 0) return false;
  const auto dot = m.rfind('.');
  if (dot <= 6) return false;
  return std::find(kUnitFields.begin(), kUnitFields.end(), m.substr(dot + 1)) != kUnitFields.end();
}

const std::map<std::string, nlopt::algorithm>& algorithms() {
  static const std::map<std::string, nlopt::algorithm> m = {
      {"GN_DIRECT", nlopt::GN_DIRECT},   {"GN_DIRECT_L", nlopt::GN_DIRECT_L}, {"GN_CRS2_LM", nlopt::GN_CRS2_LM},
      {"GN_ISRES", nlopt::GN_ISRES},     {"GN_ESCH", nlopt::GN_ESCH},         {"LN_COBYLA", nlopt::LN_COBYLA},
      {"LN_BOBYQA", nlopt::LN_BOBYQA},   {"LN_NELDERMEAD", nlopt::LN_NELDERMEAD}, {"LN_SBPLX", nlopt::LN_SBPLX}};
  return m;
}

/// "FILE:LINE: key 'KEY'" for messages.
std::string at(const std::string& file, const toml::source_region& src, const std::string& key) {
  return file + ":" + std::to_string(src.begin.line) + ": key '" + key + "'";
}

double number(const toml::node& n, const std::string& where) {
  if (auto v = n.value<double>()) return *v;
  throw TuneError(where + ": expected a number");
}

std::vector<std::string> strings(const toml::node& n, const std::string& where) {
  std::vector<std::string> out;
  const auto* arr = n.as_array();
  if (!arr) throw TuneError(where + ": expected a list of strings");
  for (auto&& e : *arr) {
    if (!e.is_string()) throw TuneError(where + ": expected a list of strings");
    out.push_back(e.as_string()->get());
  }
  return out;
}

/// Checks the keys of a table against the valid ones.
void onlyKeys(const toml::table& t, const std::string& file, const std::string& prefix,
              const std::vector<std::string>& valid) {
  for (auto&& [k, v] : t) {
    const std::string key(k.str());
    if (std::find(valid.begin(), valid.end(), key) == valid.end()) {
      std::string list;
      for (const auto& s : valid) list += (list.empty() ? "" : ", ") + s;
      throw TuneError(at(file, v.source(), prefix + key) + ": unknown key (valid: " + list + ")");
    }
  }
}

Stage readStage(const toml::node& n, const std::string& file, const std::string& name, bool global) {
  const auto* t = n.as_table();
  if (!t) throw TuneError(at(file, n.source(), name) + ": expected a table");
  onlyKeys(*t, file, name + ".", {"algorithm", "evaluations", "xtol"});
  Stage s;
  if (const auto a = (*t)["algorithm"]) {
    if (!a.is_string()) throw TuneError(at(file, a.node()->source(), name + ".algorithm") + ": expected a string");
    s.algorithm = a.as_string()->get();
    const auto it = algorithms().find(s.algorithm);
    const bool ok = it != algorithms().end() && (s.algorithm.rfind(global ? "GN_" : "LN_", 0) == 0);
    if (!ok) {
      std::string list;
      for (const auto& [k, _] : algorithms())
        if (k.rfind(global ? "GN_" : "LN_", 0) == 0) list += (list.empty() ? "" : ", ") + k;
      throw TuneError(at(file, a.node()->source(), name + ".algorithm") + ": unknown algorithm '" + s.algorithm +
                      "' (valid: " + list + ")");
    }
  }
  if (const auto e = (*t)["evaluations"]) {
    const auto v = e.value<std::int64_t>();
    if (!v || *v < 0 || *v > 100000)
      throw TuneError(at(file, e.node()->source(), name + ".evaluations") + ": expected an integer in [0, 100000]");
    s.evaluations = static_cast<int>(*v);
  }
  if (const auto x = (*t)["xtol"]) {
    s.xtol = number(*x.node(), at(file, x.node()->source(), name + ".xtol"));
    if (!(s.xtol >= 0.0 && s.xtol < 1.0)) throw TuneError(at(file, x.node()->source(), name + ".xtol") + ": expected a number in [0, 1)");
  }
  return s;
}

/// "%.17g": reads back to the same double.
std::string exact(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string hexBits(double v) {
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(std::bit_cast<std::uint64_t>(v)));
  return b;
}

std::uint64_t fnv1a(const std::string& s, std::uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

/// The file's bytes through io/files.h's checked reader (a regular file, read errors named).
std::string slurp(const std::string& path) {
  try {
    return io::readRegularFile(path);
  } catch (const io::InputError& e) {
    throw TuneError(e.what());
  }
}

}  // namespace

TuneSpec loadTune(const std::string& path) {
  TuneSpec spec;
  spec.file = path;
  spec.name = fs::path(path).stem().string();
  spec.text = slurp(path);
  toml::table t;
  try {
    t = toml::parse(spec.text, path);
  } catch (const toml::parse_error& e) {
    throw TuneError(path + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description()));
  }
  const fs::path dir = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) { return fs::path(p).is_absolute() ? p : (dir / p).lexically_normal().string(); };
  onlyKeys(t, path, "", {"name", "seed", "jobs", "penalty", "objective", "constraints", "global", "local", "candidate"});
  if (const auto n = t["name"]) {
    if (!n.is_string()) throw TuneError(at(path, n.node()->source(), "name") + ": expected a string");
    spec.name = n.as_string()->get();
  }
  if (const auto s = t["seed"]) {
    const auto v = s.value<std::int64_t>();
    if (!v || *v < 0) throw TuneError(at(path, s.node()->source(), "seed") + ": expected a non-negative integer");
    spec.seed = static_cast<std::uint64_t>(*v);
  }
  if (const auto j = t["jobs"]) {
    const auto v = j.value<std::int64_t>();
    if (!v || *v < 0 || *v > 256) throw TuneError(at(path, j.node()->source(), "jobs") + ": expected an integer in [0, 256]");
    spec.jobs = static_cast<int>(*v);
  }
  if (const auto p = t["penalty"]) {
    spec.penalty = number(*p.node(), at(path, p.node()->source(), "penalty"));
    if (!(spec.penalty > 0.0)) throw TuneError(at(path, p.node()->source(), "penalty") + ": expected a positive number");
  }
  // [objective]
  const auto* obj = t["objective"].as_table();
  if (!obj) throw TuneError(path + ": key 'objective': a tune needs an [objective] table with scenarios and terms");
  onlyKeys(*obj, path, "objective.", {"scenarios", "seeds", "set", "term"});
  if (const auto s = (*obj)["scenarios"]) {
    for (const auto& f : strings(*s.node(), at(path, s.node()->source(), "objective.scenarios"))) spec.scenarios.push_back(resolve(f));
  }
  if (spec.scenarios.empty()) throw TuneError(path + ": key 'objective.scenarios': at least one scenario file is needed");
  if (const auto s = (*obj)["seeds"]) {
    const auto* arr = s.as_array();
    if (!arr) throw TuneError(at(path, s.node()->source(), "objective.seeds") + ": expected a list of integers");
    for (auto&& e : *arr) {
      const auto v = e.value<std::int64_t>();
      if (!v || *v < 0) throw TuneError(at(path, s.node()->source(), "objective.seeds") + ": expected non-negative integers");
      spec.seeds.push_back(*v);
    }
  }
  if (const auto s = (*obj)["set"]) spec.sets = strings(*s.node(), at(path, s.node()->source(), "objective.set"));
  if (const auto* terms = (*obj)["term"].as_array()) {
    for (std::size_t i = 0; i < terms->size(); ++i) {
      const auto* tt = (*terms)[i].as_table();
      const std::string name = "objective.term[" + std::to_string(i) + "]";
      if (!tt) throw TuneError(at(path, (*terms)[i].source(), name) + ": expected a table");
      onlyKeys(*tt, path, name + ".", {"metric", "weight"});
      Term term;
      const auto m = (*tt)["metric"];
      if (!m || !m.is_string()) throw TuneError(at(path, tt->source(), name + ".metric") + ": expected a metric name");
      term.metric = m.as_string()->get();
      if (!knownMetric(term.metric)) {
        std::string list;
        for (const auto& s : tuneMetrics()) list += (list.empty() ? "" : ", ") + s;
        throw TuneError(at(path, m.node()->source(), name + ".metric") + ": unknown metric '" + term.metric +
                        "' (valid: " + list + ", or units.UNIT.FIELD with FIELD one of max_e_mm, e_rms_mm, "
                        "peak_current, rms_current, time_at_limit, share_at_limit)");
      }
      if (const auto w = (*tt)["weight"]) term.weight = number(*w.node(), at(path, w.node()->source(), name + ".weight"));
      spec.terms.push_back(term);
    }
  }
  if (spec.terms.empty()) throw TuneError(path + ": key 'objective.term': at least one [[objective.term]] is needed");
  // [constraints]
  if (const auto cn = t["constraints"]) {
    const auto* ct = cn.as_table();
    if (!ct) throw TuneError(at(path, cn.node()->source(), "constraints") + ": expected a table");
    onlyKeys(*ct, path, "constraints.",
             {"min_damping", "max_sensitivity", "min_gain_margin_db", "min_gain_reduction_db", "min_phase_margin_deg",
              "min_delay_margin_ms", "max_crossover_hz", "no_contact", "max_peak_current", "max_peak_voltage", "metric"});
    Constraints& c = spec.constraints;
    auto read = [&](const char* key, double& dst) {
      if (const auto v = (*ct)[key]) dst = number(*v.node(), at(path, v.node()->source(), std::string("constraints.") + key));
    };
    read("min_damping", c.min_damping);
    read("max_sensitivity", c.max_sensitivity);
    read("min_gain_margin_db", c.min_gain_margin_db);
    read("min_gain_reduction_db", c.min_gain_reduction_db);
    read("min_phase_margin_deg", c.min_phase_margin_deg);
    read("min_delay_margin_ms", c.min_delay_margin_ms);
    read("max_crossover_hz", c.max_crossover_hz);
    read("max_peak_current", c.max_peak_current);
    read("max_peak_voltage", c.max_peak_voltage);
    if (!std::isnan(c.max_peak_voltage))
      throw TuneError(at(path, (*ct)["max_peak_voltage"].node()->source(), "constraints.max_peak_voltage") +
                      ": needs the coil actuator model (actuator.type = \"coil\"), which this build does not have yet");
    if (const auto v = (*ct)["no_contact"]) {
      if (!v.is_boolean()) throw TuneError(at(path, v.node()->source(), "constraints.no_contact") + ": expected true or false");
      c.no_contact = v.as_boolean()->get();
    }
    if (const auto* arr = (*ct)["metric"].as_array()) {
      for (std::size_t i = 0; i < arr->size(); ++i) {
        const auto* mt = (*arr)[i].as_table();
        const std::string name = "constraints.metric[" + std::to_string(i) + "]";
        if (!mt) throw TuneError(at(path, (*arr)[i].source(), name) + ": expected a table");
        onlyKeys(*mt, path, name + ".", {"metric", "max"});
        MetricBound b;
        const auto m = (*mt)["metric"];
        if (!m || !m.is_string() || !knownMetric(m.as_string()->get()))
          throw TuneError(at(path, mt->source(), name + ".metric") + ": expected a known metric name");
        b.metric = m.as_string()->get();
        const auto mx = (*mt)["max"];
        if (!mx) throw TuneError(at(path, mt->source(), name + ".max") + ": expected a number");
        b.max = number(*mx.node(), at(path, mx.node()->source(), name + ".max"));
        c.metrics.push_back(b);
      }
    }
  }
  if (const auto g = t["global"]) spec.global = readStage(*g.node(), path, "global", true);
  if (const auto l = t["local"]) spec.local = readStage(*l.node(), path, "local", false);
  // [[candidate]]
  const auto* cands = t["candidate"].as_array();
  if (!cands || cands->empty()) throw TuneError(path + ": key 'candidate': at least one [[candidate]] with variables is needed");
  std::set<std::string> names;
  for (std::size_t i = 0; i < cands->size(); ++i) {
    const auto* ct = (*cands)[i].as_table();
    const std::string cname = "candidate[" + std::to_string(i) + "]";
    if (!ct) throw TuneError(at(path, (*cands)[i].source(), cname) + ": expected a table");
    onlyKeys(*ct, path, cname + ".", {"name", "set", "variable"});
    Candidate c;
    c.name = (*ct)["name"].value_or(std::string("candidate") + std::to_string(i + 1));
    if (!names.insert(c.name).second) throw TuneError(at(path, ct->source(), cname + ".name") + ": two candidates named '" + c.name + "'");
    for (char ch : c.name)
      if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-'))
        throw TuneError(at(path, ct->source(), cname + ".name") + ": use letters, digits, '_' and '-' only");
    if (const auto s = (*ct)["set"]) c.sets = strings(*s.node(), at(path, s.node()->source(), cname + ".set"));
    // The candidate's base scenario: the first file with every fixed override (checks them).
    Scenario probe;
    try {
      std::vector<std::string> all = spec.sets;
      all.insert(all.end(), c.sets.begin(), c.sets.end());
      probe = loadScenario(spec.scenarios.front(), all);
      for (std::size_t k = 1; k < spec.scenarios.size(); ++k) (void)loadScenario(spec.scenarios[k], all);
    } catch (const ConfigError& e) {
      throw TuneError(std::string(path) + ": " + cname + " (or objective.set): " + e.what());
    }
    const auto* vars = (*ct)["variable"].as_array();
    if (!vars || vars->empty()) throw TuneError(at(path, ct->source(), cname + ".variable") + ": at least one [[candidate.variable]] is needed");
    for (std::size_t k = 0; k < vars->size(); ++k) {
      const auto* vt = (*vars)[k].as_table();
      const std::string vname = cname + ".variable[" + std::to_string(k) + "]";
      if (!vt) throw TuneError(at(path, (*vars)[k].source(), vname) + ": expected a table");
      onlyKeys(*vt, path, vname + ".", {"key", "lower", "upper", "scale"});
      Variable v;
      const auto key = (*vt)["key"];
      if (!key || !key.is_string()) throw TuneError(at(path, vt->source(), vname + ".key") + ": expected a scenario key");
      v.key = key.as_string()->get();
      const std::string kat = at(path, key.node()->source(), vname + ".key");
      json value;
      try {
        value = getValue(probe, v.key);
      } catch (const ConfigError& e) {
        throw TuneError(kat + ": " + e.message);
      }
      if (!value.is_number()) throw TuneError(kat + ": '" + v.key + "' is not a numeric key");
      const auto lo = (*vt)["lower"], hi = (*vt)["upper"];
      if (!lo || !hi) throw TuneError(at(path, vt->source(), vname) + ": 'lower' and 'upper' bounds are needed");
      v.lower = number(*lo.node(), at(path, lo.node()->source(), vname + ".lower"));
      v.upper = number(*hi.node(), at(path, hi.node()->source(), vname + ".upper"));
      if (!(v.lower < v.upper))
        throw TuneError(at(path, lo.node()->source(), vname + ".lower") + ": empty bounds: lower = " + exact(v.lower) +
                        " must be below upper = " + exact(v.upper));
      for (double b : {v.lower, v.upper}) {
        Scenario s = probe;
        try {
          applyOverride(s, v.key + "=" + exact(b));
        } catch (const ConfigError& e) {
          throw TuneError(at(path, lo.node()->source(), vname) + ": bound " + exact(b) + ": " + e.message);
        }
      }
      if (const auto sc = (*vt)["scale"]) {
        const std::string s = sc.value_or(std::string());
        if (s != "linear" && s != "log") throw TuneError(at(path, sc.node()->source(), vname + ".scale") + ": expected \"linear\" or \"log\"");
        v.log = s == "log";
        if (v.log && !(v.lower > 0.0)) throw TuneError(at(path, sc.node()->source(), vname + ".scale") + ": a log scale needs lower > 0");
      }
      c.variables.push_back(v);
    }
    spec.candidates.push_back(c);
  }
  return spec;
}

Scenario candidateScenario(const TuneSpec& spec, const Candidate& c, const std::vector<double>& x,
                           const std::string& scenario_file, std::int64_t seed) {
  std::vector<std::string> sets = spec.sets;
  sets.insert(sets.end(), c.sets.begin(), c.sets.end());
  // Without values (x empty): the candidate's base scenario, its variables as the file has them.
  for (std::size_t i = 0; i < std::min(x.size(), c.variables.size()); ++i)
    sets.push_back(c.variables[i].key + "=" + exact(x[i]));
  if (seed >= 0) sets.push_back("track.irregularity.seed=" + std::to_string(seed));
  return loadScenario(scenario_file, sets);
}

namespace {

/// A figure of one run's metrics.json "metrics" object.
double metricOf(const json& m, const std::string& name) {
  auto num = [](const json& v) { return v.is_number() ? v.get<double>() : NAN; };
  if (name == "max_peak_current" || name == "max_time_at_limit") {
    double worst = 0.0;
    for (auto it = m["units"].begin(); it != m["units"].end(); ++it)
      worst = std::max(worst, num((*it)[name == "max_peak_current" ? "peak_current" : "time_at_limit"]));
    return worst;
  }
  if (name.rfind("units.", 0) == 0) {
    const auto dot = name.rfind('.');
    const std::string unit = name.substr(6, dot - 6), field = name.substr(dot + 1);
    if (!m["units"].contains(unit)) throw TuneError("metric '" + name + "': no unit '" + unit + "' in this plant");
    return num(m["units"][unit][field]);
  }
  if (!m.contains(name)) throw TuneError("metric '" + name + "' is not in this plant's metrics");
  return num(m[name]);
}

/// A scenario file's case name: its stem without a controller suffix (`straight_sine`), since a
/// tune sets the controller itself.
std::string caseName(const std::string& file) {
  std::string stem = fs::path(file).stem().string();
  for (const std::string suffix : {"_pidsat", "_robustpi"})
    if (stem.size() > suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0)
      stem.erase(stem.size() - suffix.size());
  return stem;
}

/// Normalised constraint value: (required - actual) / |required| (<= 0 satisfied).
double below(double actual, double required) { return (required - actual) / std::max(std::abs(required), 1e-9); }
double above(double actual, double limit) { return (actual - limit) / std::max(std::abs(limit), 1e-9); }

/// The evaluation of one candidate point by simulation and linear analysis.
Evaluation simulate(const TuneSpec& spec, const Candidate& c, const std::vector<double>& x, int jobs,
                    const std::atomic<bool>* stop) {
  struct Run {
    std::string file;
    std::int64_t seed;
    Scenario sc;
    json metrics;
    std::string status;
    bool failure = false;
  };
  std::vector<Run> runs;
  struct Linear {
    Scenario sc;
    std::string key;
    analysis::DesignSummary d;
    std::string error;
  };
  std::vector<Linear> lin;
  for (const auto& f : spec.scenarios) {
    const Scenario first = candidateScenario(spec, c, x, f, -1);
    const bool random = first.track.irregularity.type == "random";
    if (random && !spec.seeds.empty()) {
      for (std::int64_t s : spec.seeds) runs.push_back({f, s, candidateScenario(spec, c, x, f, s), {}, "", false});
    } else {
      runs.push_back({f, -1, first, {}, "", false});
    }
    // One linear analysis per distinct flat-track scenario (the irregularity, curve and seeds
    // do not enter it).
    Scenario flat = withFlatTrack(first);
    flat.track.irregularity = IrregularityParams{};
    flat.track.curve = CurveParams{};
    flat.name.clear();
    const std::string key = scenarioToJson(flat).dump();
    if (std::none_of(lin.begin(), lin.end(), [&](const Linear& l) { return l.key == key; })) lin.push_back({first, key, {}, ""});
  }
  // The linear analyses first (their verdict decides whether the runs are worth simulating),
  // then the runs, each on all cores.
  auto parallel = [&](std::size_t n, auto&& work) {
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    std::mutex mu;
    std::exception_ptr err;
    const int threads = std::max(1, std::min<int>(jobs, static_cast<int>(n)));
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&] {
        for (std::size_t i; (i = next.fetch_add(1)) < n;) {
          try {
            work(i);
          } catch (...) {
            std::lock_guard<std::mutex> lock(mu);
            if (!err) err = std::current_exception();
          }
        }
      });
    for (auto& th : pool) th.join();
    if (err) std::rethrow_exception(err);
  };
  parallel(lin.size(), [&](std::size_t i) {
    try {
      const analysis::LinearSystem ls = analysis::linearize(lin[i].sc);
      analysis::DesignOptions o;
      o.margins_continuous = false;
      o.wave = false;
      lin[i].d = analysis::summarize(ls, o);
    } catch (const std::exception& e) {
      lin[i].error = e.what();
    }
  });
  bool linear_ok = true;
  for (const Linear& l : lin) linear_ok = linear_ok && l.error.empty() && l.d.stable;
  Evaluation ev;
  const Constraints& k = spec.constraints;
  json details = {{"linear", json::array()}, {"runs", json::array()}};
  // Linear constraints: the worst over the distinct scenarios.
  double damping = INFINITY, ms = 0.0, gm = INFINITY, grm = 0.0, pm = INFINITY, dm = INFINITY, fc = 0.0;
  for (const Linear& l : lin) {
    json lj = {{"scenario", l.sc.name}, {"speed", l.sc.track.speed}};
    if (!l.error.empty()) {
      lj["error"] = l.error;
    } else {
      damping = std::min(damping, l.d.levitation_damping);
      ms = std::max(ms, l.d.peak_sensitivity);
      gm = std::min(gm, l.d.gain_margin);
      grm = std::max(grm, l.d.gain_reduction);
      pm = std::min(pm, l.d.phase_margin_deg);
      dm = std::min(dm, l.d.delay_margin_s);
      fc = std::max(fc, l.d.max_crossover_hz);
      lj.update({{"stable", l.d.stable},
                 {"max_crossover_hz", l.d.max_crossover_hz},
                 {"levitation_damping", l.d.levitation_damping},
                 {"peak_sensitivity", l.d.peak_sensitivity},
                 {"gain_margin_db", std::isfinite(l.d.gain_margin) ? json(analysis::decibels(l.d.gain_margin)) : json(nullptr)},
                 {"gain_reduction_db", l.d.gain_reduction > 0 ? json(analysis::decibels(l.d.gain_reduction)) : json(nullptr)},
                 {"phase_margin_deg", std::isfinite(l.d.phase_margin_deg) ? json(l.d.phase_margin_deg) : json(nullptr)},
                 {"delay_margin_ms", std::isfinite(l.d.delay_margin_s) ? json(l.d.delay_margin_s * 1e3) : json(nullptr)}});
    }
    details["linear"].push_back(lj);
  }
  const double gm_db = std::isfinite(gm) ? analysis::decibels(gm) : 100.0;
  const double grm_db = grm > 0.0 ? -analysis::decibels(grm) : 100.0;  // how far below nominal it stays stable
  auto linear = [&](double value) { return linear_ok ? value : std::max(value, 1.0); };
  if (!std::isnan(k.min_damping)) ev.constraints.push_back(linear(below(damping, k.min_damping)));
  if (!std::isnan(k.max_sensitivity)) ev.constraints.push_back(linear(above(ms, k.max_sensitivity)));
  if (!std::isnan(k.min_gain_margin_db)) ev.constraints.push_back(linear(below(gm_db, k.min_gain_margin_db)));
  if (!std::isnan(k.min_gain_reduction_db)) ev.constraints.push_back(linear(below(grm_db, k.min_gain_reduction_db)));
  if (!std::isnan(k.min_phase_margin_deg)) ev.constraints.push_back(linear(below(std::min(pm, 180.0), k.min_phase_margin_deg)));
  if (!std::isnan(k.min_delay_margin_ms)) ev.constraints.push_back(linear(below(std::min(dm * 1e3, 1e3), k.min_delay_margin_ms)));
  if (!std::isnan(k.max_crossover_hz)) ev.constraints.push_back(linear(above(fc, k.max_crossover_hz)));
  details["linear_stable"] = linear_ok;
  if (!linear_ok) {
    // An unstable linear closed loop: its runs would diverge or touch; not simulated.
    ev.objective = spec.penalty;
    if (k.no_contact) ev.constraints.push_back(1.0);
    if (!std::isnan(k.max_peak_current)) ev.constraints.push_back(1.0);
    for (std::size_t i = 0; i < k.metrics.size(); ++i) ev.constraints.push_back(1.0);
    details["note"] = "the linear closed loop is unstable: runs skipped, objective = penalty";
    ev.details = details;
    return ev;
  }
  parallel(runs.size(), [&](std::size_t i) {
    sim::RunOptions o;
    o.stop = stop;
    const sim::RunResult r = sim::runScenario(runs[i].sc, o);
    runs[i].metrics = r.report["metrics"];
    runs[i].status = sim::statusName(r.status);
    runs[i].failure = r.report["failure"].get<bool>();
  });
  double objective = 0.0, contacts = 0.0, peak = 0.0;
  std::vector<double> worst(k.metrics.size(), -INFINITY);
  for (const Run& r : runs) {
    if (r.status == "interrupted") ev.interrupted = true;
    double sum = 0.0;
    json terms = json::object();
    for (const Term& t : spec.terms) {
      const double v = metricOf(r.metrics, t.metric);
      sum += t.weight * v;
      terms[t.metric] = v;
    }
    objective += sum;
    contacts += r.metrics["contacts"].get<double>() + (r.status == "diverged" ? 10.0 : 0.0);
    peak = std::max(peak, metricOf(r.metrics, "max_peak_current"));
    for (std::size_t i = 0; i < k.metrics.size(); ++i) worst[i] = std::max(worst[i], metricOf(r.metrics, k.metrics[i].metric));
    details["runs"].push_back({{"scenario", caseName(r.file)},
                               {"seed", r.seed >= 0 ? json(r.seed) : json(nullptr)},
                               {"status", r.status},
                               {"contacts", r.metrics["contacts"]},
                               {"objective", sum},
                               {"terms", terms},
                               {"peak_current", metricOf(r.metrics, "max_peak_current")},
                               {"W", r.metrics["W"]},
                               {"a_m_rms", r.metrics["a_m_rms"]}});
  }
  ev.objective = std::isfinite(objective) ? objective / static_cast<double>(runs.size()) : spec.penalty;
  if (k.no_contact) ev.constraints.push_back(contacts);
  if (!std::isnan(k.max_peak_current)) ev.constraints.push_back(above(peak, k.max_peak_current));
  for (std::size_t i = 0; i < k.metrics.size(); ++i) ev.constraints.push_back(above(worst[i], k.metrics[i].max));
  ev.details = details;
  return ev;
}

std::vector<std::string> constraintNames(const Constraints& k) {
  std::vector<std::string> n;
  if (!std::isnan(k.min_damping)) n.push_back("min_damping");
  if (!std::isnan(k.max_sensitivity)) n.push_back("max_sensitivity");
  if (!std::isnan(k.min_gain_margin_db)) n.push_back("min_gain_margin_db");
  if (!std::isnan(k.min_gain_reduction_db)) n.push_back("min_gain_reduction_db");
  if (!std::isnan(k.min_phase_margin_deg)) n.push_back("min_phase_margin_deg");
  if (!std::isnan(k.min_delay_margin_ms)) n.push_back("min_delay_margin_ms");
  if (!std::isnan(k.max_crossover_hz)) n.push_back("max_crossover_hz");
  if (k.no_contact) n.push_back("no_contact");
  if (!std::isnan(k.max_peak_current)) n.push_back("max_peak_current");
  for (const auto& m : k.metrics) n.push_back("max_" + m.metric);
  return n;
}

/// One traced call of the objective.
struct TraceEntry {
  std::string candidate, stage;
  long long index;
  std::vector<double> x;  ///< the values
  std::vector<double> y;  ///< the scaled variables NLopt passed (the cache key)
  double objective, violation;
  bool feasible, cached;
};

/// The optimisation of all candidates with the journal.
class Tuner {
 public:
  Tuner(const TuneSpec& spec, const TuneOptions& opt) : spec_(spec), opt_(opt) {
    jobs_ = opt.jobs > 0 ? opt.jobs : (spec.jobs > 0 ? spec.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
    // The journal belongs to these inputs: the tune file, its seed (which tests may change
    // without the text) and every scenario file.
    std::string inputs = spec.text + "\n--seed " + std::to_string(spec.seed);
    for (const auto& f : spec.scenarios) inputs += "\n--\n" + slurp(f);
    hash_ = hexBits(std::bit_cast<double>(fnv1a(inputs)));
  }

  TuneResult run() {
    const auto t0 = std::chrono::steady_clock::now();
    io::createFolder(opt_.out_dir);
    // The results of an earlier tune in this folder are not current from now on: their marker
    // goes (io::commitTogether writes the new set, tune.json last).
    if (std::error_code ec; !fs::remove(opt_.out_dir + "/tune.json", ec) && ec)
      throw io::IoError(io::ioMessage(opt_.out_dir + "/tune.json", "cannot remove", ec.value()));
    openJournal();
    TuneResult res;
    for (const Candidate& c : spec_.candidates) {
      CandidateResult cr;
      optimise(c, cr);
      res.candidates.push_back(cr);
      if (interrupted_) break;
    }
    res.interrupted = interrupted_;
    res.new_evaluations = new_evals_;
    res.cached_evaluations = cached_evals_;
    res.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    closeJournal();
    io::PendingFile trace(opt_.out_dir + "/trace.csv");
    trace.write(traceText());
    if (interrupted_) {
      trace.commit();
    } else {
      const auto [json_text, md] = resultsText(res);
      io::PendingFile comparison(opt_.out_dir + "/comparison.md"), tune_json(opt_.out_dir + "/tune.json");
      comparison.write(md);
      tune_json.write(json_text);
      io::commitTogether({&trace, &comparison, &tune_json});
    }
    return res;
  }

 private:
  struct Ctx {
    Tuner* self;
    const Candidate* c;
    std::string stage;
    std::exception_ptr error;
  };
  struct CCtx {
    Ctx* ctx;
    int index;
  };

  std::vector<double> toValues(const Candidate& c, const double* y) const {
    // The start point is the scenario's own values exactly (not their scaled round trip).
    if (const auto it = pinned_.find(cacheKey(c, y)); it != pinned_.end()) return it->second;
    std::vector<double> x(c.variables.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      const Variable& v = c.variables[i];
      const double t = std::clamp(y[i], 0.0, 1.0);
      const double xi = v.log ? std::exp(std::log(v.lower) + t * (std::log(v.upper) - std::log(v.lower)))
                              : v.lower + t * (v.upper - v.lower);
      // exp(log(upper)) may round past the bound (and the key's valid range): clamp.
      x[i] = std::clamp(xi, v.lower, v.upper);
    }
    return x;
  }

  std::string cacheKey(const Candidate& c, const double* y) const {
    std::string k = c.name;
    for (std::size_t i = 0; i < c.variables.size(); ++i) k += ":" + hexBits(y[i]);
    return k;
  }

  double violation(const Evaluation& e) const {
    double v = 0.0;
    for (double c : e.constraints) v += std::max(c, 0.0);
    return v;
  }

  /// The evaluation at y (cached: the journal, or this run's earlier calls).
  const Evaluation& evaluate(const Candidate& c, const double* y, const std::string& stage, bool trace) {
    const std::string key = cacheKey(c, y);
    auto it = cache_.find(key);
    const bool cached = it != cache_.end();
    if (!cached) {
      if (opt_.max_evaluations >= 0 && new_evals_ >= opt_.max_evaluations) {
        interrupted_ = true;
        throw nlopt::forced_stop();
      }
      if (opt_.stop && opt_.stop->load()) {
        interrupted_ = true;
        throw nlopt::forced_stop();
      }
      const std::vector<double> x = toValues(c, y);
      Evaluation e = opt_.evaluator ? opt_.evaluator(c, x) : simulate(spec_, c, x, jobs_, opt_.stop);
      if (e.interrupted || (opt_.stop && opt_.stop->load())) {
        interrupted_ = true;
        throw nlopt::forced_stop();
      }
      ++new_evals_;
      journal(c, y, x, e, stage);
      it = cache_.emplace(key, std::move(e)).first;
      if (trace) ++calls_[c.name];
      if (!opt_.quiet) {
        std::fprintf(stderr, "  %s %s #%lld: objective %.6g%s\n", c.name.c_str(), stage.c_str(), calls_[c.name],
                     it->second.objective, violation(it->second) > 0.0 ? " (infeasible)" : "");
      }
    } else if (trace) {
      ++cached_evals_;
      ++calls_[c.name];
    }
    if (trace) {
      const Evaluation& e = it->second;
      trace_.push_back({c.name, stage, static_cast<long long>(trace_.size()), toValues(c, y),
                        std::vector<double>(y, y + c.variables.size()), e.objective, violation(e), violation(e) <= 0.0,
                        cached});
    }
    return it->second;
  }

  /// Runs f inside an NLopt callback: any exception but NLopt's own forced stop is kept in ctx
  /// (rethrown after NLopt returns) and stops NLopt.
  template <class F>
  static double guarded(Ctx* ctx, F&& f) {
    try {
      return f();
    } catch (const nlopt::forced_stop&) {
      throw;
    } catch (...) {
      ctx->error = std::current_exception();
      throw nlopt::forced_stop();
    }
  }

  static double objectivePenalised(unsigned, const double* y, double*, void* data) {
    auto* ctx = static_cast<Ctx*>(data);
    return guarded(ctx, [&] {
      const Evaluation& e = ctx->self->evaluate(*ctx->c, y, ctx->stage, true);
      return e.objective + ctx->self->spec_.penalty * ctx->self->violation(e);
    });
  }

  static double objectivePlain(unsigned, const double* y, double*, void* data) {
    auto* ctx = static_cast<Ctx*>(data);
    return guarded(ctx, [&] { return ctx->self->evaluate(*ctx->c, y, ctx->stage, true).objective; });
  }

  static double constraintFn(unsigned, const double* y, double*, void* data) {
    auto* cc = static_cast<CCtx*>(data);
    return guarded(cc->ctx, [&] { return cc->ctx->self->evaluate(*cc->ctx->c, y, cc->ctx->stage, false).constraints[cc->index]; });
  }

  /// Runs one NLopt stage from y; false when it was stopped.
  bool stage(const Candidate& c, const Stage& st, const std::string& name, std::vector<double>& y) {
    if (st.evaluations <= 0) return true;
    const unsigned n = static_cast<unsigned>(c.variables.size());
    nlopt::opt o(algorithms().at(st.algorithm), n);
    o.set_lower_bounds(std::vector<double>(n, 0.0));
    o.set_upper_bounds(std::vector<double>(n, 1.0));
    o.set_maxeval(st.evaluations);
    if (st.xtol > 0.0) o.set_xtol_abs(st.xtol);
    Ctx ctx{this, &c, name, nullptr};
    const bool constrained = st.algorithm == "LN_COBYLA" || st.algorithm == "GN_ISRES";
    const bool global = name == "global";
    std::vector<CCtx> cctx;
    if (constrained && !global) {
      o.set_min_objective(&Tuner::objectivePlain, &ctx);
      const int nc = spec_.constraints.count();
      cctx.reserve(static_cast<std::size_t>(nc));
      for (int i = 0; i < nc; ++i) {
        cctx.push_back({&ctx, i});
        o.add_inequality_constraint(&Tuner::constraintFn, &cctx.back(), 0.0);
      }
    } else {
      o.set_min_objective(&Tuner::objectivePenalised, &ctx);
    }
    if (!global) o.set_initial_step(std::vector<double>(n, 0.1));
    nlopt::srand(spec_.seed);
    double f = 0.0;
    try {
      o.optimize(y, f);
    } catch (const nlopt::forced_stop&) {
      if (ctx.error) std::rethrow_exception(ctx.error);
      if (interrupted_) return false;
    } catch (const nlopt::roundoff_limited&) {
      // NLopt stops at its round-off limit: the evaluations so far stand.
    }
    if (ctx.error) std::rethrow_exception(ctx.error);
    return !interrupted_;
  }

  /// The best evaluation so far of candidate c (feasible first, then the least violation).
  const TraceEntry* best(const std::string& c) const {
    const TraceEntry* b = nullptr;
    for (const auto& t : trace_) {
      if (t.candidate != c) continue;
      if (!b || (t.feasible && !b->feasible) ||
          (t.feasible == b->feasible && (t.feasible ? t.objective < b->objective : t.violation < b->violation)))
        b = &t;
    }
    return b;
  }

  std::vector<double> toScaled(const Candidate& c, const std::vector<double>& x) const {
    std::vector<double> y(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      const Variable& v = c.variables[i];
      const double xi = std::clamp(x[i], v.lower, v.upper);
      y[i] = v.log ? (std::log(xi) - std::log(v.lower)) / (std::log(v.upper) - std::log(v.lower))
                   : (xi - v.lower) / (v.upper - v.lower);
    }
    return y;
  }

  void optimise(const Candidate& c, CandidateResult& cr) {
    cr.name = c.name;
    // The start: the scenario's own values (clamped into the bounds).
    const Scenario probe = candidateScenario(spec_, c, {}, spec_.scenarios.front(), -1);
    std::vector<double> x0;
    for (const Variable& v : c.variables) {
      double x = getValue(probe, v.key).get<double>();
      // RobustPI's beta1 = 0 means "the design rule": start from the rule's value.
      if (v.key == "controller.robustpi.beta1" && x == 0.0) x = analysis::resolvedBeta1(probe);
      x0.push_back(std::clamp(x, v.lower, v.upper));
    }
    std::vector<double> y = toScaled(c, x0);
    pinned_[cacheKey(c, y.data())] = x0;
    try {
      const Evaluation& start = evaluate(c, y.data(), "start", true);
      cr.start = toValues(c, y.data());
      cr.start_objective = start.objective;
      cr.start_details = start.details;
      cr.start_constraints = start.constraints;
      cr.start_feasible = violation(start) <= 0.0;
      if (!stage(c, spec_.global, "global", y)) return;
      y = best(c.name)->y;
      if (!stage(c, spec_.local, "local", y)) return;
    } catch (const nlopt::forced_stop&) {
      interrupted_ = true;
      return;
    }
    const TraceEntry* b = best(c.name);
    cr.best = b->x;
    const Evaluation& e = cache_.at(cacheKey(c, b->y.data()));
    cr.best_objective = e.objective;
    cr.best_feasible = violation(e) <= 0.0;
    cr.best_constraints = e.constraints;
    cr.best_details = e.details;
    cr.evaluations = calls_[c.name];
  }

  void openJournal() {
    const std::string path = opt_.out_dir + "/journal.jsonl";
    const json header = {{"tune", spec_.name}, {"inputs_hash", hash_}, {"version", MAGLEV_VERSION}};
    std::string keep;  // the journal's complete lines, rewritten before appending
    if (fs::exists(path) && !opt_.restart) {
      // Checked as every input is (a regular file, read errors named), and line by line: only the
      // last line may be cut (an interruption while it was written); it is dropped.
      const std::string text = slurp(path);
      std::size_t pos = 0;
      long long line_no = 0;
      auto bad = [&](const std::string& why) {
        return TuneError(path + ":" + std::to_string(line_no) + ": " + why + " (remove the journal or use --restart)");
      };
      while (pos < text.size()) {
        const std::size_t nl = text.find('\n', pos);
        if (nl == std::string::npos) break;  // a cut last line
        const std::string line = text.substr(pos, nl - pos);
        pos = nl + 1;
        ++line_no;
        json e;
        try {
          e = json::parse(line);
        } catch (const std::exception&) {
          throw bad(line_no == 1 ? "not a tune journal" : "damaged journal line (not JSON)");
        }
        if (line_no == 1) {
          if (!e.is_object() || !e.contains("inputs_hash")) throw bad("not a tune journal");
          if (e.value("inputs_hash", "") != hash_)
            throw bad("the journal belongs to another tune or to changed input files");
        } else {
          Evaluation ev;
          try {
            ev.objective = bitsOf(e.at("objective_bits"));
            for (const auto& c : e.at("constraint_bits")) ev.constraints.push_back(bitsOf(c));
            ev.details = e.at("details");
            cache_.emplace(e.at("key").get<std::string>(), std::move(ev));
          } catch (const std::exception& ex) {
            throw bad(std::string("damaged journal entry: ") + ex.what());
          }
        }
        keep.append(line).push_back('\n');
      }
      if (line_no == 0) throw bad("empty journal");
      if (!opt_.quiet) std::fprintf(stderr, "maglev tune: resuming: %zu evaluations in %s\n", cache_.size(), path.c_str());
    } else {
      keep = header.dump() + "\n";
    }
    // The complete lines (or the new header) replace the journal at once; new evaluations are
    // appended to it, one flushed line each.
    io::writeFileAtomic(path, keep);
    journal_ = std::fopen(path.c_str(), "a");
    if (!journal_) throw io::IoError(io::ioMessage(path, "cannot open for appending", errno));
  }

  /// A double from its 16 hex digits (the journal's exact bits).
  static double bitsOf(const json& j) {
    const std::string h = j.get<std::string>();
    if (h.size() != 16 || h.find_first_not_of("0123456789abcdef") != std::string::npos)
      throw std::invalid_argument("'" + h + "' is not 16 hex digits");
    return std::bit_cast<double>(static_cast<std::uint64_t>(std::stoull(h, nullptr, 16)));
  }

  void journal(const Candidate& c, const double* y, const std::vector<double>& x, const Evaluation& e, const std::string& stage) {
    json cb = json::array();
    for (double v : e.constraints) cb.push_back(hexBits(v));
    json xs = json::object();
    for (std::size_t i = 0; i < x.size(); ++i) xs[c.variables[i].key] = x[i];
    const json line = {{"key", cacheKey(c, y)}, {"candidate", c.name}, {"stage", stage}, {"values", xs},
                       {"objective", e.objective}, {"objective_bits", hexBits(e.objective)},
                       {"constraints", e.constraints}, {"constraint_bits", cb}, {"details", e.details}};
    const std::string text = line.dump() + "\n";
    if (std::fwrite(text.data(), 1, text.size(), journal_) != text.size() || std::fflush(journal_) != 0)
      throw io::IoError(io::ioMessage(opt_.out_dir + "/journal.jsonl", "cannot write", errno));
  }

  void closeJournal() {
    if (!journal_) return;
    const bool ok = std::fclose(journal_) == 0;
    journal_ = nullptr;
    if (!ok) throw io::IoError(io::ioMessage(opt_.out_dir + "/journal.jsonl", "cannot close", errno));
  }

  std::string traceText() const {
    std::string out = "candidate,stage,call,";
    std::size_t nv = 0;
    for (const auto& c : spec_.candidates) nv = std::max(nv, c.variables.size());
    for (std::size_t i = 0; i < nv; ++i) out += "x" + std::to_string(i + 1) + ",";
    out += "objective,violation,feasible,best_feasible_so_far\n";
    std::map<std::string, double> best;
    for (const auto& t : trace_) {
      out += t.candidate + "," + t.stage + "," + std::to_string(t.index) + ",";
      for (std::size_t i = 0; i < nv; ++i) {
        if (i < t.x.size()) io::appendNumber(out, t.x[i]);
        out += ",";
      }
      io::appendNumber(out, t.objective);
      out += ",";
      io::appendNumber(out, t.violation);
      out += t.feasible ? ",1," : ",0,";
      if (t.feasible) best[t.candidate] = best.count(t.candidate) ? std::min(best[t.candidate], t.objective) : t.objective;
      if (best.count(t.candidate)) io::appendNumber(out, best[t.candidate]);
      out += "\n";
    }
    return out;
  }

  /// tune.json's text and comparison.md's.
  std::pair<std::string, std::string> resultsText(const TuneResult& res) const {
    const auto names = constraintNames(spec_.constraints);
    json cands = json::array();
    std::string md = "# Tune " + spec_.name + "\n\n";
    md += "Objective: mean over the runs of";
    for (const Term& t : spec_.terms) md += " " + exact(t.weight) + " x " + t.metric + ",";
    md.back() = '.';
    md += "\n\n| candidate | point | ";
    std::size_t nv = 0;
    for (const auto& c : spec_.candidates) nv = std::max(nv, c.variables.size());
    md += "values | objective | feasible | binding constraints (within 1 %) |\n|---|---|---|---|---|---|\n";
    auto binding = [&](const std::vector<double>& c) {
      std::string b;
      for (std::size_t k = 0; k < names.size() && k < c.size(); ++k)
        // no_contact counts contacts: binding only when violated.
        if (names[k] == "no_contact" ? c[k] > 0.0 : c[k] > -0.01)
          b += (b.empty() ? "" : ", ") + names[k] + (c[k] > 0.0 ? " (violated)" : "");
      return b.empty() ? std::string("none") : b;
    };
    for (std::size_t i = 0; i < res.candidates.size(); ++i) {
      const CandidateResult& cr = res.candidates[i];
      const Candidate& c = spec_.candidates[i];
      json best = json::object(), start = json::object();
      std::string bv, sv, sets;
      for (std::size_t k = 0; k < c.variables.size(); ++k) {
        best[c.variables[k].key] = cr.best[k];
        start[c.variables[k].key] = cr.start[k];
        char b[96];
        std::snprintf(b, sizeof b, "%s%s = %.6g", k ? ", " : "", c.variables[k].key.c_str(), cr.best[k]);
        bv += b;
        std::snprintf(b, sizeof b, "%s%s = %.6g", k ? ", " : "", c.variables[k].key.c_str(), cr.start[k]);
        sv += b;
        sets += " --set " + c.variables[k].key + "=" + exact(cr.best[k]);
      }
      json cons = json::object(), start_cons = json::object();
      for (std::size_t k = 0; k < names.size() && k < cr.best_constraints.size(); ++k) cons[names[k]] = cr.best_constraints[k];
      for (std::size_t k = 0; k < names.size() && k < cr.start_constraints.size(); ++k)
        start_cons[names[k]] = cr.start_constraints[k];
      cands.push_back({{"name", cr.name},
                       {"best", best},
                       {"best_objective", cr.best_objective},
                       {"best_feasible", cr.best_feasible},
                       {"best_constraints", cons},
                       {"start", start},
                       {"start_objective", cr.start_objective},
                       {"start_feasible", cr.start_feasible},
                       {"start_constraints", start_cons},
                       {"evaluations", cr.evaluations},
                       {"set", sets},
                       {"best_details", cr.best_details},
                       {"start_details", cr.start_details}});
      char row[64];
      std::snprintf(row, sizeof row, " | %.6g | ", cr.start_objective);
      md += "| " + cr.name + " | start | " + sv + row + (cr.start_feasible ? "yes" : "no") + " | " +
            binding(cr.start_constraints) + " |\n";
      std::snprintf(row, sizeof row, " | %.6g | ", cr.best_objective);
      md += "| " + cr.name + " | best | " + bv + row + (cr.best_feasible ? "yes" : "no") + " | " +
            binding(cr.best_constraints) + " |\n";
    }
    md += "\nConstraints (normalised, <= 0 satisfied): ";
    for (std::size_t k = 0; k < names.size(); ++k) md += (k ? ", " : "") + names[k];
    md += ".\n\nPer run at the best point:\n\n| candidate | scenario | seed | objective |";
    for (const Term& t : spec_.terms) md += " " + t.metric + " |";
    md += " W | peak current [A] | contacts |\n|---|---|---|---|";
    for (std::size_t i = 0; i < spec_.terms.size() + 3; ++i) md += "---|";
    md += "\n";
    for (const auto& c : cands)
      for (const auto& r : c["best_details"].value("runs", json::array())) {
        char b[64];
        md += "| " + c["name"].get<std::string>() + " | " + r["scenario"].get<std::string>() + " | " +
              (r["seed"].is_null() ? std::string("-") : std::to_string(r["seed"].get<long long>())) + " | ";
        std::snprintf(b, sizeof b, "%.4f |", r["objective"].get<double>());
        md += b;
        for (const Term& t : spec_.terms) {
          std::snprintf(b, sizeof b, " %.4f |", r["terms"][t.metric].get<double>());
          md += b;
        }
        const std::string w = r["W"].is_number() ? [&] {
          char wb[16];
          std::snprintf(wb, sizeof wb, "%.3f", r["W"].get<double>());
          return std::string(wb);
        }() : std::string("n/a");
        std::snprintf(b, sizeof b, " %s | %.2f | %lld |\n", w.c_str(), r["peak_current"].get<double>(),
                      r["contacts"].get<long long>());
        md += b;
      }
    const json out = {{"tune", spec_.name},
                      {"file", spec_.file},
                      {"seed", spec_.seed},
                      {"global", {{"algorithm", spec_.global.algorithm}, {"evaluations", spec_.global.evaluations}}},
                      {"local", {{"algorithm", spec_.local.algorithm}, {"evaluations", spec_.local.evaluations}}},
                      {"constraints", names},
                      {"candidates", cands},
                      {"new_evaluations", res.new_evaluations},
                      {"cached_evaluations", res.cached_evaluations},
                      {"wall_time_s", res.wall_time},
                      {"jobs", jobs_}};
    return {out.dump(1) + "\n", md};
  }

  const TuneSpec& spec_;
  const TuneOptions& opt_;
  int jobs_ = 1;
  std::string hash_;
  std::map<std::string, Evaluation> cache_;
  std::map<std::string, std::vector<double>> pinned_;  ///< scaled point -> exact values (the starts)
  std::map<std::string, long long> calls_;
  std::vector<TraceEntry> trace_;
  std::FILE* journal_ = nullptr;
  long long new_evals_ = 0, cached_evals_ = 0;
  bool interrupted_ = false;
};

}  // namespace

TuneResult runTune(const TuneSpec& spec, const TuneOptions& opt) {
  Tuner t(spec, opt);
  return t.run();
}

}  // namespace maglev::tune
