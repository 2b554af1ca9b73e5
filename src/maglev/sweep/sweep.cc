#include "maglev/sweep/sweep.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <toml++/toml.h>

#include "maglev/io/config.h"
#include "maglev/io/csv_writer.h"
#include "maglev/io/files.h"
#include "maglev/io/text.h"
#include "maglev/sim/run.h"

namespace maglev::sweep {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string literalOf(const toml::node& n, const std::string& where) {
  if (auto v = n.as_integer()) return std::to_string(v->get());
  if (auto v = n.as_floating_point()) {
    std::string s;
    io::appendNumber(s, v->get());
    if (s.find_first_of(".eE") == std::string::npos && s.find("inf") == std::string::npos &&
        s.find("nan") == std::string::npos)
      s += ".0";  // keep it a TOML float
    return s;
  }
  if (auto v = n.as_boolean()) return v->get() ? "true" : "false";
  if (auto v = n.as_string()) {
    std::string out = "\"";
    for (char c : v->get()) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    return out + "\"";
  }
  throw SweepError(where + ": values must be numbers, booleans or strings");
}

std::string unquote(const std::string& lit) {
  if (lit.size() >= 2 && lit.front() == '"' && lit.back() == '"') {
    std::string out;
    for (std::size_t i = 1; i + 1 < lit.size(); ++i) {
      if (lit[i] == '\\' && i + 2 < lit.size()) ++i;
      out += lit[i];
    }
    return out;
  }
  return lit;
}

std::string where(const SweepSpec& s, const toml::source_region& r, const std::string& key) {
  return s.file + ":" + std::to_string(r.begin.line) + ": key '" + key + "'";
}

std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ULL;
  return h;
}

std::string hex16(std::uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

std::string csvCell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out + "\"";
}

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') cur += '"', ++i;
      else if (c == '"') quoted = false;
      else cur += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cells.push_back(cur), cur.clear();
    } else {
      cur += c;
    }
  }
  cells.push_back(cur);
  return cells;
}

std::string joinCsv(const std::vector<std::string>& cells) {
  std::string s;
  for (std::size_t i = 0; i < cells.size(); ++i) s += (i ? "," : "") + csvCell(cells[i]);
  return s;
}

/// What identifies a sweep, as stored in sweep.json's "spec": the mode, the axes with their
/// values, the fixed sets, and every base scenario by its resolved content (path -> hash), so
/// that an edited base is another sweep.
json specJson(const SweepSpec& spec) {
  json axes = json::array();
  for (const auto& a : spec.axes) axes.push_back({{"key", a.key}, {"values", a.values}});
  json bases = json::object();
  for (const auto& b : spec.bases) bases[b.path] = b.hash;
  return {{"mode", spec.mode}, {"axes", axes}, {"sets", spec.sets}, {"bases", bases}};
}

std::string specHash(const json& spec_json) { return hex16(fnv1a(spec_json.dump())); }

/// The digest of the ids of all runs in index order (sweep.json's ids_digest; merge checks it).
std::string idsDigest(const std::vector<std::string>& ids_in_order) {
  io::Digest d;
  for (const auto& id : ids_in_order) d.add(id + "\n");
  return d.hex();
}

/// The content hash of a resolved scenario: FNV-1a 64 of its JSON (every key's value).
std::string contentHash(const Scenario& sc) {
  std::string text = scenarioToJson(sc).dump();
  // A load table's rows are part of the run's content (an edited table is another run); without
  // tables the text, and so every id, is what it was before tables existed.
  for (const std::string& f : inputFiles(sc)) text += "\n" + f + " " + io::fileDigest(f).hex();
  return hex16(fnv1a(text));
}

/// A run index cell: a whole decimal number, or SweepError "WHERE: ..." naming it.
std::int64_t parseIndex(const std::string& cell, const std::string& where_text) {
  std::int64_t v = 0;
  const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (cell.empty() || r.ec != std::errc() || r.ptr != cell.data() + cell.size())
    throw SweepError(where_text + ": run index '" + cell + "' is not a whole number");
  return v;
}

/// The whole regular file `path`, or SweepError "PATH: cannot read WHAT: reason".
std::string readInput(const std::string& path, const std::string& what) {
  try {
    return io::readRegularFile(path);
  } catch (const io::InputError& e) {
    throw SweepError(path + ": cannot read " + what + ": " + e.reason);
  }
}

/// A JSON file read whole: SweepError naming the file on any problem (missing, not a regular
/// file, not JSON).
json readJsonFile(const std::string& path) {
  const std::string text = readInput(path, "the manifest");
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw SweepError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
}

/// A key of a sweep.json, with the type the sweep writes; SweepError naming file and key.
const json& manifestField(const json& m, const std::string& path, const char* key, json::value_t type) {
  if (!m.is_object() || !m.contains(key))
    throw SweepError(path + ": no \"" + std::string(key) + "\" (not a sweep.json written by maglev sweep?)");
  const json& v = m.at(key);
  const bool ok = v.type() == type || (type == json::value_t::number_integer && v.is_number_unsigned());
  if (!ok) throw SweepError(path + ": \"" + std::string(key) + "\" has the wrong type (" + v.type_name() + ")");
  return v;
}

/// The base a run starts from: spec.bases[0] is `base` (if any), then the scenario axis' files.
const BaseScenario& baseOf(const SweepSpec& spec, const std::vector<std::pair<std::string, std::string>>& params) {
  std::string path = spec.base;
  for (const auto& [k, v] : params)
    if (k == "scenario") path = unquote(v);
  for (const auto& b : spec.bases)
    if (b.path == path) return b;
  throw SweepError(spec.file + ": base scenario " + path + " was not loaded");
}

/// The run's scenario from its base and params (type, range and cross-field checks).
Scenario resolveRun(const SweepSpec& spec, const std::vector<std::pair<std::string, std::string>>& params) {
  Scenario sc = baseOf(spec, params).scenario;
  for (const auto& [k, v] : params)
    if (k != "scenario") applyOverride(sc, k + "=" + v);
  validateScenario(sc, spec.file);
  return sc;
}

/// "vary.a = 1, vary.b = 2" of a run, for messages.
std::string paramsText(const std::vector<std::pair<std::string, std::string>>& params) {
  std::string t;
  for (const auto& [k, v] : params) t += (t.empty() ? "" : ", ") + k + " = " + v;
  return t.empty() ? std::string("(no varied keys)") : t;
}

std::vector<std::string> headerOf(const SweepSpec& spec) {
  std::vector<std::string> h = {"index", "id", "status", "error"};
  for (const auto& a : spec.axes) h.push_back(a.key);
  for (const auto& m : metricColumns()) h.push_back(m);
  if (spec.guideway)
    for (const auto& m : guidewayMetricColumns()) h.push_back(m);
  return h;
}

std::string num(double v) {
  std::string s;
  io::appendNumber(s, v);
  return s;
}

/// metrics.comfort.<point>.<key>, or null when absent (the single point has no ends).
json comfort(const json& m, const char* point, const char* key) {
  const json none;
  const auto c = m.find("comfort");
  if (c == m.end() || !c->contains(point)) return none;
  return (*c)[point].value(key, none);
}

std::vector<std::string> metricCells(const json& report, bool guideway) {
  const auto& m = report.at("metrics");
  auto get = [&](const json& j) { return j.is_number() ? num(j.get<double>()) : std::string(); };
  const auto& fu = m.at("units").at(m.at("front_unit").get<std::string>());
  const json& ctrl = m.at("controller");
  std::vector<std::string> cells = {get(m.value("W", json())),
          get(m.value("W_front_end", json())),
          get(m.value("W_rear_end", json())),
          get(m.at("a_m_rms")),
          get(m.at("a_m_rms_raw")),
          get(m.at("max_e_front_mm")),
          get(m.at("max_e_rear_mm")),
          get(m.at("e_rms_front_mm")),
          get(m.at("e_rms_rear_mm")),
          get(m.at("contacts")),
          get(m.at("contacts_total")),
          get(fu.at("peak_current")),
          get(fu.at("rms_current")),
          get(fu.at("time_at_limit")),
          get(ctrl.value("beta1", json())),
          // Ride comfort (SPEC 13) of the body's centre, and N_z at its ends (vehicle).
          get(comfort(m, "center", "a_wk")),
          get(comfort(m, "center", "a_wb")),
          get(comfort(m, "center", "mtvv_wk")),
          get(comfort(m, "center", "mtvv_wb")),
          get(comfort(m, "center", "vdv_wk")),
          get(comfort(m, "center", "vdv_wb")),
          get(comfort(m, "center", "crest_wk")),
          get(comfort(m, "center", "n_z")),
          get(comfort(m, "front_end", "n_z")),
          get(comfort(m, "rear_end", "n_z"))};
  if (guideway) {
    const json gw = m.value("guideway", json::object());
    for (const auto& k : guidewayMetricColumns()) cells.push_back(get(gw.value(k, json())));
  }
  return cells;
}

}  // namespace

const std::vector<std::string>& metricColumns() {
  static const std::vector<std::string> cols = {
      "W", "W_front_end", "W_rear_end", "a_m_rms", "a_m_rms_raw", "max_e_front_mm",
      "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm", "contacts", "contacts_total",
      "peak_current_front", "rms_current_front", "time_at_limit_front", "beta1",
      "a_wk", "a_wb", "mtvv_wk", "mtvv_wb", "vdv_wk", "vdv_wb", "crest_wk", "n_z",
      "n_z_front_end", "n_z_rear_end"};
  return cols;
}

const std::vector<std::string>& guidewayMetricColumns() {
  static const std::vector<std::string> cols = {"daf", "max_midspan_mm", "static_midspan_mm",
                                                "peak_midspan_accel"};
  return cols;
}

SweepSpec loadSweep(const std::string& path) {
  SweepSpec spec;
  spec.file = path;
  spec.name = fs::path(path).stem().string();
  const std::string text = readInput(path, "the sweep file");  // never a directory or a FIFO
  toml::table t;
  try {
    t = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    throw SweepError(path + ":" + std::to_string(e.source().begin.line) + ": " + tomlErrorMessage(e, text));
  }
  const fs::path dir = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) {
    return fs::path(p).is_absolute() ? p : (dir / p).lexically_normal().string();
  };
  for (auto&& [k, v] : t) {
    const std::string key(k.str());
    const std::string at = where(spec, v.source(), key);
    if (key == "name") {
      if (!v.is_string()) throw SweepError(at + ": expected a string");
      spec.name = v.as_string()->get();
    } else if (key == "base") {
      if (!v.is_string()) throw SweepError(at + ": expected a scenario file path");
      spec.base = resolve(v.as_string()->get());
    } else if (key == "mode") {
      if (!v.is_string() || (v.as_string()->get() != "grid" && v.as_string()->get() != "zip"))
        throw SweepError(at + ": expected \"grid\" or \"zip\"");
      spec.mode = v.as_string()->get();
    } else if (key == "keep_runs") {
      if (!v.is_boolean()) throw SweepError(at + ": expected true or false");
      spec.keep_runs = v.as_boolean()->get();
    } else if (key == "set") {
      const auto* arr = v.as_array();
      if (!arr) throw SweepError(at + ": expected a list of \"KEY=VALUE\" strings");
      for (auto&& e : *arr) {
        if (!e.is_string()) throw SweepError(at + ": expected \"KEY=VALUE\" strings");
        spec.sets.push_back(e.as_string()->get());
      }
    } else if (key == "vary") {
      const auto* vt = v.as_table();
      if (!vt) throw SweepError(at + ": expected a table of keys to vary");
      for (auto&& [vk, vv] : *vt) {
        Axis axis{std::string(vk.str()), {}};
        const std::string vat = where(spec, vv.source(), "vary." + axis.key);
        if (const auto* arr = vv.as_array()) {
          for (auto&& e : *arr) axis.values.push_back(literalOf(e, vat));
        } else if (const auto* rt = vv.as_table()) {
          const auto from = (*rt)["from"], to = (*rt)["to"];
          if (!from || !to) throw SweepError(vat + ": a range needs 'from' and 'to'");
          if (from.is_integer() && to.is_integer() && !(*rt)["steps"]) {
            const std::int64_t a = from.as_integer()->get(), b = to.as_integer()->get();
            const std::int64_t step = (*rt)["step"].value_or<std::int64_t>(1);
            if (step <= 0 || b < a) throw SweepError(vat + ": need from <= to and step >= 1");
            if ((b - a) / step > 1000000) throw SweepError(vat + ": more than 1e6 values");
            for (std::int64_t x = a; x <= b; x += step) axis.values.push_back(std::to_string(x));
          } else {
            const auto steps = (*rt)["steps"].value<std::int64_t>();
            const auto fa = from.value<double>(), fb = to.value<double>();
            if (!steps || *steps < 2 || *steps > 1000000 || !fa || !fb)
              throw SweepError(vat + ": a real range needs numbers 'from', 'to' and 'steps' in [2, 1e6]");
            for (std::int64_t i = 0; i < *steps; ++i) {
              const double x = *fa + (*fb - *fa) * static_cast<double>(i) / static_cast<double>(*steps - 1);
              axis.values.push_back(literalOf(toml::value<double>(x), vat));
            }
          }
        } else {
          axis.values.push_back(literalOf(vv, vat));
        }
        if (axis.values.empty()) throw SweepError(vat + ": no values");
        if (axis.key == "scenario")
          for (auto& val : axis.values) val = "\"" + resolve(unquote(val)) + "\"";
        spec.axes.push_back(std::move(axis));
      }
    } else {
      throw SweepError(at + ": unknown key (valid: name, base, mode, keep_runs, set, vary)");
    }
  }
  const bool has_scenario_axis = std::any_of(spec.axes.begin(), spec.axes.end(),
                                             [](const Axis& a) { return a.key == "scenario"; });
  if (spec.base.empty() && !has_scenario_axis)
    throw SweepError(path + ": key 'base': a sweep needs a base scenario (or vary.scenario)");
  if (spec.mode == "zip")
    for (const auto& a : spec.axes)
      if (a.values.size() != spec.axes.front().values.size())
        throw SweepError(path + ": key 'vary." + a.key + "': mode zip needs lists of equal length");
  runCount(spec);  // a grid past 1e7 runs is refused before its values are checked one by one
  // Every base file is read once, now (with the fixed sets): the runs start from this content.
  auto addBase = [&](const std::string& file, const std::string& key) {
    for (const auto& b : spec.bases)
      if (b.path == file) return;
    BaseScenario b;
    b.path = file;
    try {
      b.scenario = loadScenario(file, spec.sets);
    } catch (const ConfigError& e) {
      throw SweepError(path + ": key '" + key + "': " + e.what());
    }
    b.hash = contentHash(b.scenario);
    spec.bases.push_back(std::move(b));
  };
  if (!spec.base.empty()) addBase(spec.base, "base");
  for (const auto& a : spec.axes)
    if (a.key == "scenario")
      for (const auto& v : a.values) addBase(unquote(v), "vary.scenario");
  // On the elastic guideway if a base is, or a guideway key varies (below): results.csv then
  // has the guideway's columns.
  for (const auto& b : spec.bases) spec.guideway = spec.guideway || usesSpans(b.scenario);
  // Type- and range-check every value of every axis on the base scenario now, not at run time
  // (the first bad value is named with its key).
  const Scenario& base = spec.bases.front().scenario;
  for (const auto& a : spec.axes) {
    if (a.key == "scenario") continue;
    if (a.key.rfind("guideway.", 0) == 0) spec.guideway = true;
    for (const auto& v : a.values) {
      Scenario probe = base;
      try {
        applyOverride(probe, a.key + "=" + v);
      } catch (const ConfigError& e) {
        throw SweepError(path + ": key 'vary." + a.key + "': " + e.message);
      }
    }
  }
  // Then every run, resolved: cross-field checks, columns, ids, and no run twice.
  spec.runs = expandRuns(spec);
  return spec;
}

std::int64_t runCount(const SweepSpec& spec) {
  if (spec.axes.empty()) return 1;
  if (spec.mode == "zip") return static_cast<std::int64_t>(spec.axes.front().values.size());
  std::int64_t total = 1;
  for (const auto& a : spec.axes) {
    const auto n = static_cast<std::int64_t>(a.values.size());
    // total * n > kMaxRuns, without forming the product (four axes of 65,536 overflow 64 bits).
    if (n > kMaxRuns / total)
      throw SweepError(spec.file + ": the grid has more than 1e7 runs (the product of the axes' lengths); "
                       "split it into several sweeps or use mode = \"zip\"");
    total *= n;
  }
  return total;
}

std::vector<std::pair<std::string, std::string>> paramsAt(const SweepSpec& spec, std::int64_t index) {
  std::vector<std::pair<std::string, std::string>> params(spec.axes.size());
  if (spec.mode == "zip") {
    for (std::size_t a = 0; a < spec.axes.size(); ++a)
      params[a] = {spec.axes[a].key, spec.axes[a].values[static_cast<std::size_t>(index)]};
    return params;
  }
  // Mixed-radix digits of the index, the last axis varying fastest.
  auto rest = static_cast<std::size_t>(index);
  for (std::size_t a = spec.axes.size(); a-- > 0;) {
    const std::size_t n = spec.axes[a].values.size();
    params[a] = {spec.axes[a].key, spec.axes[a].values[rest % n]};
    rest /= n;
  }
  return params;
}

std::vector<RunSpec> expandRuns(const SweepSpec& spec) {
  const std::int64_t total = runCount(spec);
  std::vector<RunSpec> runs(static_cast<std::size_t>(total));
  std::map<std::string, std::int64_t> seen;  // id -> first run with it
  for (std::int64_t i = 0; i < total; ++i) {
    RunSpec& r = runs[static_cast<std::size_t>(i)];
    r.index = i;
    r.params = paramsAt(spec, i);
    Scenario sc;
    try {
      sc = resolveRun(spec, r.params);
      sim::resolveColumns(sc);
    } catch (const ConfigError& e) {
      throw SweepError(spec.file + ": run " + std::to_string(i) + " (" + paramsText(r.params) + "): " +
                       e.message + (e.key.empty() ? "" : " (key '" + e.key + "')"));
    } catch (const std::invalid_argument& e) {  // a column the run's controller does not record
      throw SweepError(spec.file + ": run " + std::to_string(i) + " (" + paramsText(r.params) + "): " + e.what());
    }
    // The id is the run's resolved content: equal ids are equal scenarios, the same results.
    r.id = contentHash(sc);
    const auto [it, fresh] = seen.emplace(r.id, i);
    if (!fresh) {
      const RunSpec& other = runs[static_cast<std::size_t>(it->second)];
      std::string keys;
      for (const auto& [k, v] : r.params) keys += (keys.empty() ? "" : ", ") + std::string("'vary.") + k + "'";
      throw SweepError(spec.file + ": runs " + std::to_string(it->second) + " (" + paramsText(other.params) +
                       ") and " + std::to_string(i) + " (" + paramsText(r.params) +
                       ") resolve to the same scenario: they would share one id, one row and one folder; "
                       "remove the repeated value from " + (keys.empty() ? std::string("the sweep") : keys));
    }
  }
  return runs;
}

Scenario scenarioOf(const SweepSpec& spec, const RunSpec& run) { return resolveRun(spec, run.params); }

std::pair<int, int> parseShard(const std::string& text) {
  int k = 0, n = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%d/%d%c", &k, &n, &extra) != 2 || n < 1 || k < 1 || k > n)
    throw SweepError("--shard '" + text + "': expected K/N with 1 <= K <= N, e.g. 3/10");
  return {k, n};
}

namespace {

/// The sweep's append-only journal, DIR/results.journal.csv: one complete line per finished run,
/// each written with one checked write (io::IoError naming the file and errno's reason), held
/// under an exclusive flock for the sweep's life so that two sweeps never write one folder.
class Journal {
 public:
  explicit Journal(std::string path) : path_(std::move(path)) {
    fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0666);
    if (fd_ < 0) throw io::IoError(io::ioMessage(path_, "cannot open the journal", errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK) {
      ::close(fd_);
      throw SweepError(path_ + ": another maglev sweep is writing into this folder; wait for it or use another --out");
    }
  }
  ~Journal() { ::close(fd_); }
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;
  bool empty() const {
    struct stat st {};
    return ::fstat(fd_, &st) == 0 && st.st_size == 0;
  }
  void append(std::string_view line) {
    while (!line.empty()) {
      const ssize_t w = ::write(fd_, line.data(), line.size());
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) throw io::IoError(io::ioMessage(path_, "cannot write", w < 0 ? errno : EIO));
      line.remove_prefix(static_cast<std::size_t>(w));
    }
  }

 private:
  std::string path_;
  int fd_ = -1;
};

/// The rows of an existing journal: the complete lines (a line cut short by a kill is dropped and
/// cut off the file), each checked against this sweep and this shard.
std::map<std::int64_t, std::vector<std::string>> readJournal(const std::string& journal, const std::string& header_line,
                                                             std::size_t columns, const std::vector<RunSpec>& all,
                                                             const SweepOptions& opt) {
  std::map<std::int64_t, std::vector<std::string>> done;
  std::error_code ec;
  if (!fs::exists(journal, ec)) return done;
  const std::string text = readInput(journal, "the journal");
  const std::size_t complete = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
  if (complete < text.size()) {
    fs::resize_file(journal, complete, ec);
    if (ec) throw io::IoError(journal + ": cannot cut the incomplete last line: " + ec.message());
  }
  std::istringstream lines(text.substr(0, complete));
  std::string line;
  std::size_t n = 0;
  while (std::getline(lines, line)) {
    ++n;
    const std::string at = journal + ":" + std::to_string(n);
    if (n == 1) {
      if (line != header_line)
        throw SweepError(at + ": belongs to a different sweep (its header differs from this sweep's columns); use another --out");
      continue;
    }
    auto cells = splitCsvLine(line);
    if (cells.size() != columns)
      throw SweepError(at + ": " + std::to_string(cells.size()) + " cells, expected " + std::to_string(columns) +
                       " (the journal was edited or is not this sweep's); use another --out");
    const std::int64_t index = parseIndex(cells[0], at);
    const auto total = static_cast<std::int64_t>(all.size());
    if (index < 0 || index >= total)
      throw SweepError(at + ": run index " + cells[0] + " is outside this sweep's 0.." + std::to_string(total - 1) +
                       "; use another --out");
    if (all[index].id != cells[1])
      throw SweepError(at + ": run " + cells[0] + " has id " + cells[1] + ", but this sweep's run " + cells[0] +
                       " is " + all[index].id + ": the base scenario, its fixed sets or the values changed since "
                       "(its results would be stale); use another --out");
    if (index % opt.shard_n != opt.shard_k - 1)
      throw SweepError(at + ": run " + cells[0] + " is not in shard " + std::to_string(opt.shard_k) + "/" +
                       std::to_string(opt.shard_n) + ": this folder holds another shard's runs; give each shard its own --out");
    done[index] = std::move(cells);
  }
  return done;
}

}  // namespace

std::string runLabel(const RunSpec& run) {
  std::string out;
  for (const auto& [k, v] : run.params) {
    std::string value = unquote(v);
    if (k == "scenario") value = fs::path(value).stem().string();
    const auto dot = k.rfind('.');
    out += (out.empty() ? "" : ", ") + (k == "scenario" ? std::string() : k.substr(dot == std::string::npos ? 0 : dot + 1) + "=") + value;
  }
  return out;
}

std::string runFolder(const RunSpec& run) {
  std::string name;
  for (const char c : runLabel(run)) {
    if (c == ',') continue;
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '=' || c == '-' || c == '+' || c == '_';
    name += c == ' ' ? '_' : ok ? c : '-';
  }
  if (name.size() > 96) name.resize(96);
  return name.empty() ? run.id : name + "_" + run.id;
}

nlohmann::json runInfo(const RunSpec& run) {
  json params = json::object();
  for (const auto& [k, v] : run.params) params[k] = cellValue(unquote(v));
  return {{"index", run.index}, {"id", run.id}, {"label", runLabel(run)}, {"params", params}};
}

SweepResult runSweep(const SweepSpec& spec, const SweepOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<RunSpec> all = spec.runs.empty() ? expandRuns(spec) : spec.runs;
  const std::string journal = opt.out_dir + "/results.journal.csv";
  const std::string results = opt.out_dir + "/results.csv", manifest_path = opt.out_dir + "/sweep.json";
  // No input may be one of the outputs (a sweep file named results.csv in --out).
  const std::vector<std::string> outputs = {journal, results, manifest_path};
  try {
    io::refuseOutputAsInput(spec.file, outputs);
    for (const auto& b : spec.bases) io::refuseOutputAsInput(b.path, outputs);
  } catch (const io::InputError& e) {
    throw SweepError(e.what());
  }
  io::createFolder(opt.out_dir);
  io::checkOutputTargets({results, manifest_path});  // fails now, not after every run
  std::vector<RunSpec> mine;
  for (const auto& r : all)
    if (r.index % opt.shard_n == opt.shard_k - 1) mine.push_back(r);
  const auto header = headerOf(spec);
  const std::string header_line = joinCsv(header);

  Journal jf(journal);  // locked first: no other sweep reads or cuts it meanwhile
  std::map<std::int64_t, std::vector<std::string>> done = readJournal(journal, header_line, header.size(), all, opt);
  if (jf.empty()) jf.append(header_line + "\n");

  SweepResult res;
  res.total = static_cast<std::int64_t>(mine.size());
  std::vector<const RunSpec*> todo;
  for (const auto& r : mine) {
    if (done.count(r.index)) ++res.skipped;
    else todo.push_back(&r);
  }
  std::mutex mu;
  std::exception_ptr journal_error;  // a journal that cannot be written stops the sweep
  std::atomic<std::size_t> next{0};
  const bool tty = !opt.quiet && ::isatty(STDERR_FILENO);
  auto worker = [&] {
    for (;;) {
      if (opt.stop && opt.stop->load()) return;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (journal_error) return;
      }
      const std::size_t i = next.fetch_add(1);
      if (i >= todo.size()) return;
      const RunSpec& r = *todo[i];
      std::vector<std::string> cells = {std::to_string(r.index), r.id, "", ""};
      for (const auto& p : r.params) cells.push_back(unquote(p.second));
      std::vector<std::string> metrics(metricColumns().size() +
                                       (spec.guideway ? guidewayMetricColumns().size() : 0));
      try {
        const Scenario sc = scenarioOf(spec, r);
        sim::RunOptions ro;
        ro.stop = opt.stop;
        if (spec.keep_runs) {
          ro.out_dir = opt.out_dir + "/runs/" + runFolder(r);
          io::createFolder(ro.out_dir);
          io::writeFileAtomic(ro.out_dir + "/sweep_run.json", runInfo(r).dump(2) + "\n");
        }
        const auto out = sim::runScenario(sc, ro);
        if (out.status == sim::RunStatus::interrupted) return;  // not recorded: redone on resume
        cells[2] = out.status == sim::RunStatus::diverged ? "diverged"
                   : out.report.at("failure").get<bool>() ? "failed"
                                                          : "ok";
        metrics = metricCells(out.report, spec.guideway);
      } catch (const sim::SetupInterrupted&) {
        return;  // stopped before its first step: not recorded
      } catch (const std::invalid_argument& e) {
        // The run cannot be set up (an unliftable load): a result of its scenario, recorded.
        cells[2] = "error";
        cells[3] = e.what();
      } catch (const std::domain_error& e) {
        cells[2] = "error";
        cells[3] = e.what();
      } catch (const std::exception& e) {
        // Anything else (a full disk, no memory) says nothing about the scenario: not recorded,
        // so that the resumed sweep runs it again.
        std::lock_guard<std::mutex> lock(mu);
        if (res.unwritten++ == 0) res.first_write_error = e.what();
        continue;
      }
      cells.insert(cells.end(), metrics.begin(), metrics.end());
      const std::string line = joinCsv(cells) + "\n";
      std::lock_guard<std::mutex> lock(mu);
      try {
        jf.append(line);
      } catch (...) {
        journal_error = std::current_exception();
        return;
      }
      ++res.ran;
      if (cells[2] != "ok") ++res.failed;
      done[r.index] = std::move(cells);
      if (tty)
        std::fprintf(stderr, "\r  sweep %s: %lld/%lld runs", spec.name.c_str(),
                     static_cast<long long>(res.ran + res.skipped), static_cast<long long>(res.total));
    }
  };
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned jobs = opt.jobs > 0 ? static_cast<unsigned>(opt.jobs) : hw;
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < std::min<std::size_t>(jobs, std::max<std::size_t>(todo.size(), 1)); ++k)
    pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  if (tty) std::fprintf(stderr, "\n");
  if (journal_error) std::rethrow_exception(journal_error);
  // Complete: every run of this shard recorded (done holds this shard's runs only).
  res.complete = static_cast<std::int64_t>(done.size()) == res.total;
  res.interrupted = !res.complete && opt.stop && opt.stop->load();

  // results.csv and sweep.json: one set, sweep.json last, recording results.csv's digest.
  io::PendingFile csv(results);
  csv.write(header_line + "\n");
  for (const auto& [idx, cells] : done) csv.write(joinCsv(cells) + "\n");
  csv.finish();
  std::vector<std::string> ids;
  for (const auto& r : all) ids.push_back(r.id);
  const json sj = specJson(spec);
  json manifest = {{"name", spec.name},
                   {"sweep_file", spec.file},
                   {"spec_hash", specHash(sj)},
                   {"spec", sj},
                   {"ids_digest", idsDigest(ids)},
                   {"total_runs", all.size()},
                   {"shard", {opt.shard_k, opt.shard_n}},
                   {"runs_in_shard", res.total},
                   {"runs_done", done.size()},
                   {"complete", res.complete},
                   {"columns", header},
                   {"results", {{"file", "results.csv"}, {"bytes", csv.digest().bytes()}, {"digest", csv.digest().hex()}}}};
  io::PendingFile mf(manifest_path);
  mf.write(manifest.dump(2) + "\n");
  io::commitTogether({&csv, &mf});
  res.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

Table readResults(const std::string& path) {
  const std::string text = readInput(path, "the results");
  Table t;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  std::vector<int> metric_col;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    auto cells = splitCsvLine(line);
    const std::string at = path + ":" + std::to_string(n);
    if (t.header.empty()) {
      const std::vector<std::string> lead = {"index", "id", "status", "error"};
      if (cells.size() < lead.size() || !std::equal(lead.begin(), lead.end(), cells.begin()))
        throw SweepError(at + ": not a maglev results.csv: the header must begin with index,id,status,error "
                         "(it begins " + joinCsv(std::vector<std::string>(cells.begin(), cells.begin() +
                                                     static_cast<std::ptrdiff_t>(std::min<std::size_t>(cells.size(), 4)))) + ")");
      for (const auto& m : metricColumns()) {
        const auto it = std::find(cells.begin(), cells.end(), m);
        if (it == cells.end()) throw SweepError(at + ": not a maglev results.csv: no metric column '" + m + "'");
        metric_col.push_back(static_cast<int>(it - cells.begin()));
      }
      t.header = std::move(cells);
      continue;
    }
    if (cells.size() != t.header.size())
      throw SweepError(at + ": expected " + std::to_string(t.header.size()) + " cells, got " + std::to_string(cells.size()));
    parseIndex(cells[0], at);
    for (int c : metric_col) {
      const std::string& cell = cells[c];
      if (cell.empty()) continue;  // not computed (null in metrics.json)
      double x = 0.0;
      const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), x);
      if (r.ec != std::errc() || r.ptr != cell.data() + cell.size() || !std::isfinite(x))
        throw SweepError(at + ": column '" + t.header[c] + "': '" + cell +
                         "' is not a finite number (a metric cell is a number or empty)");
    }
    t.rows.push_back(std::move(cells));
  }
  if (t.header.empty()) throw SweepError(path + ": empty results file (no header)");
  return t;
}

namespace {

/// results.csv of `dir` checked against the size and digest its sweep.json records.
void checkResultsPair(const std::string& dir, const json& manifest) {
  if (!manifest.contains("results")) return;  // written before digests were recorded
  const json& rec = manifest.at("results");
  io::Digest d;
  try {
    d = io::fileDigest(dir + "/results.csv");
  } catch (const io::InputError& e) {
    throw SweepError(std::string(e.what()));
  }
  if (!rec.is_object() || rec.value("digest", "") != d.hex() || rec.value("bytes", std::uint64_t{0}) != d.bytes())
    throw SweepError(dir + "/results.csv does not belong to " + dir + "/sweep.json (its size or digest differs from "
                     "what sweep.json records): the folder mixes two writes; run the sweep again");
}

}  // namespace

Table readResultsDir(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(dir + "/sweep.json", ec)) checkResultsPair(dir, readJsonFile(dir + "/sweep.json"));
  return readResults(dir + "/results.csv");
}

void mergeShards(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw SweepError("no shard folders given");
  const std::string out_csv = out_dir + "/results.csv", out_json = out_dir + "/sweep.json";
  json first;
  std::string first_path;
  std::map<std::int64_t, std::vector<std::string>> rows;
  std::vector<std::string> header;
  SweepSpec spec;  // the axes, to check each row's parameters against its index
  std::int64_t total = 0;
  for (const auto& d : dirs) {
    const std::string mpath = d + "/sweep.json", rpath = d + "/results.csv";
    try {
      io::refuseOutputAsInput(mpath, {out_csv, out_json});
      io::refuseOutputAsInput(rpath, {out_csv, out_json});
    } catch (const io::InputError& e) {
      throw SweepError(std::string(e.what()) + " (merge into a new folder)");
    }
    std::error_code ec;
    if (!fs::exists(mpath, ec)) throw SweepError(d + ": no sweep.json (not a sweep output folder)");
    const json m = readJsonFile(mpath);
    const std::string hash = manifestField(m, mpath, "spec_hash", json::value_t::string).get<std::string>();
    const std::int64_t runs = manifestField(m, mpath, "total_runs", json::value_t::number_integer).get<std::int64_t>();
    const json& shard = manifestField(m, mpath, "shard", json::value_t::array);
    if (shard.size() != 2 || !shard[0].is_number_integer() || !shard[1].is_number_integer() ||
        shard[1].get<int>() < 1 || shard[0].get<int>() < 1 || shard[0].get<int>() > shard[1].get<int>())
      throw SweepError(mpath + ": \"shard\" must be [K, N] with 1 <= K <= N");
    const int k = shard[0].get<int>(), n = shard[1].get<int>();
    if (first.is_null()) {
      first = m, first_path = mpath;
      // The spec the manifest records must hash to its spec_hash and give its total_runs.
      if (m.contains("spec")) {
        const json& sj = m.at("spec");
        if (specHash(sj) != hash)
          throw SweepError(mpath + ": \"spec\" does not match \"spec_hash\" (the file was edited)");
        try {
          spec.file = mpath;
          spec.mode = sj.at("mode").get<std::string>();
          for (const auto& a : sj.at("axes")) spec.axes.push_back({a.at("key").get<std::string>(), a.at("values").get<std::vector<std::string>>()});
          total = runCount(spec);
        } catch (const json::exception& e) {
          throw SweepError(mpath + ": \"spec\" is not a sweep spec (" + std::string(e.what()) + ")");
        }
        if (total != runs)
          throw SweepError(mpath + ": \"total_runs\" is " + std::to_string(runs) + ", but its spec has " +
                           std::to_string(total) + " runs (the file was edited)");
      } else {
        total = runs;
      }
    }
    if (hash != first.at("spec_hash").get<std::string>() || runs != total)
      throw SweepError(d + ": belongs to a different sweep than " + dirs.front() +
                       " (spec hash or run count differ: another sweep file, or a base scenario edited between the shards)");
    checkResultsPair(d, m);
    const Table t = readResults(rpath);
    if (header.empty()) header = t.header;
    if (t.header != header) throw SweepError(rpath + ": columns differ from " + dirs.front());
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const auto& row = t.rows[r];
      const std::string at = rpath + ": row " + std::to_string(r + 1);
      const std::int64_t idx = parseIndex(row.at(0), at);
      if (idx < 0 || idx >= total)
        throw SweepError(at + ": run index " + row[0] + " is outside the sweep's 0.." + std::to_string(total - 1));
      if (idx % n != k - 1)
        throw SweepError(at + ": run " + row[0] + " is not in this folder's shard " + std::to_string(k) + "/" +
                         std::to_string(n));
      if (!spec.axes.empty()) {
        const auto params = paramsAt(spec, idx);
        for (std::size_t a = 0; a < params.size(); ++a)
          if (unquote(params[a].second) != row.at(4 + a))
            throw SweepError(at + ": run " + row[0] + " has " + params[a].first + " = " + row.at(4 + a) +
                             ", but the sweep's run " + row[0] + " has " + unquote(params[a].second));
      }
      if (!rows.emplace(idx, row).second)
        throw SweepError("run " + row[0] + " (id " + row.at(1) + ") appears twice (again in " + d + ")");
    }
  }
  std::vector<std::int64_t> missing;
  for (std::int64_t i = 0; i < total; ++i)
    if (!rows.count(i)) missing.push_back(i);
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < std::min<std::size_t>(missing.size(), 10); ++i)
      list += (i ? ", " : "") + std::to_string(missing[i]);
    throw SweepError(std::to_string(missing.size()) + " of " + std::to_string(total) +
                     " runs are missing (indices " + list + (missing.size() > 10 ? ", ..." : "") + ")");
  }
  if (first.contains("ids_digest")) {
    std::vector<std::string> ids;
    for (const auto& [idx, r] : rows) ids.push_back(r.at(1));
    if (idsDigest(ids) != first.at("ids_digest").get<std::string>())
      throw SweepError("the runs' ids do not match the sweep's (" + first_path +
                       " ids_digest): a row was edited or comes from another sweep");
  }
  io::createFolder(out_dir);
  io::PendingFile csv(out_csv);
  csv.write(joinCsv(header) + "\n");
  for (const auto& [idx, r] : rows) csv.write(joinCsv(r) + "\n");
  csv.finish();
  json m = first;
  m["shard"] = {1, 1};
  m["runs_in_shard"] = total;
  m["runs_done"] = total;
  m["complete"] = true;
  m["merged_from"] = dirs;
  m["results"] = {{"file", "results.csv"}, {"bytes", csv.digest().bytes()}, {"digest", csv.digest().hex()}};
  io::PendingFile mf(out_json);
  mf.write(m.dump(2) + "\n");
  io::commitTogether({&csv, &mf});
}

namespace {
/// The number a whole cell reads as, if it is one (strtod on the full text, finite).
std::optional<double> cellNumber(const std::string& cell) {
  if (cell.empty()) return std::nullopt;
  char* end = nullptr;
  const double x = std::strtod(cell.c_str(), &end);
  if (!end || *end != '\0' || !std::isfinite(x)) return std::nullopt;
  return x;
}

struct KeysLess {
  bool operator()(const std::vector<std::string>& a, const std::vector<std::string>& b) const {
    for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
      if (cellLess(a[i], b[i])) return true;
      if (cellLess(b[i], a[i])) return false;
    }
    return a.size() < b.size();
  }
};
}  // namespace

json cellValue(const std::string& cell) {
  if (cell.empty()) return nullptr;
  const auto x = cellNumber(cell);
  if (!x) return cell;
  if (cell.find_first_of(".eEnN") == std::string::npos && std::abs(*x) < 9.0e15)
    return static_cast<std::int64_t>(*x);
  return *x;
}

bool cellLess(const std::string& a, const std::string& b) {
  const auto x = cellNumber(a), y = cellNumber(b);
  if (x && y) return *x < *y || (*x == *y && a < b);
  if (x || y) return bool(x);  // numbers first
  return a < b;
}

std::size_t resultColumn(const Table& results, const std::string& name, const std::string& option) {
  const auto& h = results.header;
  const auto it = std::find(h.begin(), h.end(), name);
  if (it != h.end()) return static_cast<std::size_t>(it - h.begin());
  std::string best;
  for (const auto& c : h) {  // the key's last part: `kp` for controller.pidsat.kp
    const auto dot = c.rfind('.');
    if (dot != std::string::npos && c.substr(dot + 1) == name) {
      best = c;
      break;
    }
  }
  if (best.empty()) {
    std::size_t best_d = std::max<std::size_t>(2, name.size() / 3) + 1;
    for (const auto& c : h) {
      const std::size_t d = io::editDistance(name, c);
      if (d < best_d) best_d = d, best = c;
    }
  }
  std::string cols;
  for (const auto& c : h) cols += " " + c;
  throw SweepError(option + " '" + name + "': no such column" +
                   (best.empty() ? std::string() : "; did you mean '" + best + "'?") + " (columns:" + cols + ")");
}

json summarize(const Table& results, const std::vector<std::string>& by) {
  if (results.header.size() < 4 || results.header[2] != "status")
    throw SweepError("summarize: not a results table (its third column is not 'status')");
  for (const auto& r : results.rows)
    if (r.size() != results.header.size()) throw SweepError("summarize: a row has another length than the header");
  std::vector<int> by_col;
  for (const auto& k : by) by_col.push_back(static_cast<int>(resultColumn(results, k, "summarize --by")));
  const int status_col = 2;
  std::map<std::vector<std::string>, std::vector<const std::vector<std::string>*>, KeysLess> groups;
  for (const auto& r : results.rows) {
    std::vector<std::string> key;
    for (int c : by_col) key.push_back(r[c]);
    groups[key].push_back(&r);
  }
  json out = {{"by", by}, {"groups", json::array()}};
  for (const auto& [key, rows] : groups) {
    json g = {{"key", json::object()}, {"runs", rows.size()}, {"metrics", json::object()}};
    for (std::size_t i = 0; i < by.size(); ++i) g["key"][by[i]] = cellValue(key[i]);
    std::map<std::string, int> status;
    for (const auto* r : rows) ++status[(*r)[status_col]];
    g["status"] = status;
    std::vector<std::string> names = metricColumns();
    for (const auto& gc : guidewayMetricColumns()) names.push_back(gc);
    for (const auto& mname : names) {
      const int c = static_cast<int>(std::find(results.header.begin(), results.header.end(), mname) -
                                     results.header.begin());
      if (c >= static_cast<int>(results.header.size())) continue;
      std::vector<double> v;
      for (const auto* r : rows) {
        const std::string& cell = (*r)[c];
        if (cell.empty()) continue;
        char* end = nullptr;
        const double x = std::strtod(cell.c_str(), &end);
        if (end && *end == '\0' && std::isfinite(x)) v.push_back(x);
      }
      if (v.empty()) continue;
      std::sort(v.begin(), v.end());
      double mean = 0.0;
      for (double x : v) mean += x;
      mean /= static_cast<double>(v.size());
      double var = 0.0;
      for (double x : v) var += (x - mean) * (x - mean);
      const double sd = v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0.0;
      auto pct = [&](double p) {  // linear interpolation between order statistics
        const double pos = p * static_cast<double>(v.size() - 1);
        const auto lo = static_cast<std::size_t>(std::floor(pos));
        const std::size_t hi = std::min(lo + 1, v.size() - 1);
        return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
      };
      g["metrics"][mname] = {{"n", v.size()}, {"mean", mean}, {"std", sd},
                             {"p5", pct(0.05)}, {"p50", pct(0.5)}, {"p95", pct(0.95)}};
    }
    out["groups"].push_back(g);
  }
  return out;
}

std::string summaryText(const json& s) {
  std::ostringstream o;
  char b[256];
  for (const auto& g : s.at("groups")) {
    o << "group:";
    if (g.at("key").empty()) o << " (all runs)";
    for (auto it = g.at("key").begin(); it != g.at("key").end(); ++it)
      o << " " << it.key() << "=" << (it->is_string() ? it->get<std::string>() : it->dump());
    o << "  runs " << g.at("runs").get<long long>() << " (";
    bool first = true;
    for (auto it = g.at("status").begin(); it != g.at("status").end(); ++it) {
      o << (first ? "" : ", ") << it.key() << " " << it->get<long long>();
      first = false;
    }
    o << ")\n";
    std::snprintf(b, sizeof b, "  %-22s %6s %12s %12s %12s %12s %12s\n", "metric", "n", "mean", "std",
                  "p5", "p50", "p95");
    o << b;
    for (auto it = g.at("metrics").begin(); it != g.at("metrics").end(); ++it) {
      const auto& m = *it;
      std::snprintf(b, sizeof b, "  %-22s %6lld %12.5g %12.5g %12.5g %12.5g %12.5g\n", it.key().c_str(),
                    m.at("n").get<long long>(), m.at("mean").get<double>(), m.at("std").get<double>(),
                    m.at("p5").get<double>(), m.at("p50").get<double>(), m.at("p95").get<double>());
      o << b;
    }
  }
  return o.str();
}

Pivot pivot(const Table& results, const std::string& row, const std::string& col, const std::string& metric) {
  const std::size_t rc = resultColumn(results, row, "summarize --pivot");
  const bool has_col = !col.empty();
  const std::size_t cc = has_col ? resultColumn(results, col, "summarize --pivot") : 0;
  const std::size_t mc = resultColumn(results, metric, "summarize --metric");
  Pivot p{row, col, metric, {}, {}, {}, {}, {}};
  std::set<std::string, decltype(&cellLess)> rv(&cellLess), cv(&cellLess);
  for (const auto& r : results.rows) {
    rv.insert(r[rc]);
    cv.insert(has_col ? r[cc] : std::string());
  }
  p.rows.assign(rv.begin(), rv.end());
  p.cols.assign(cv.begin(), cv.end());
  std::vector<std::vector<std::vector<double>>> vals(p.rows.size(), std::vector<std::vector<double>>(p.cols.size()));
  for (const auto& r : results.rows) {
    const auto x = cellNumber(r[mc]);
    if (!x) continue;
    const auto i = static_cast<std::size_t>(std::lower_bound(p.rows.begin(), p.rows.end(), r[rc], cellLess) - p.rows.begin());
    const std::string cval = has_col ? r[cc] : std::string();
    const auto j = static_cast<std::size_t>(std::lower_bound(p.cols.begin(), p.cols.end(), cval, cellLess) - p.cols.begin());
    vals[i][j].push_back(*x);
  }
  p.mean.assign(p.rows.size(), std::vector<std::optional<double>>(p.cols.size()));
  p.sd = p.mean;
  p.n.assign(p.rows.size(), std::vector<std::int64_t>(p.cols.size(), 0));
  for (std::size_t i = 0; i < p.rows.size(); ++i)
    for (std::size_t j = 0; j < p.cols.size(); ++j) {
      const auto& v = vals[i][j];
      p.n[i][j] = static_cast<std::int64_t>(v.size());
      if (v.empty()) continue;
      double mean = 0.0;
      for (double x : v) mean += x;
      mean /= static_cast<double>(v.size());
      double var = 0.0;
      for (double x : v) var += (x - mean) * (x - mean);
      p.mean[i][j] = mean;
      p.sd[i][j] = v.size() > 1 ? std::sqrt(var / static_cast<double>(v.size() - 1)) : 0.0;
    }
  return p;
}

json pivotJson(const Pivot& p) {
  auto values = [](const std::vector<std::string>& v) {
    json a = json::array();
    for (const auto& x : v) a.push_back(cellValue(x));
    return a;
  };
  auto grid = [](const std::vector<std::vector<std::optional<double>>>& g) {
    json a = json::array();
    for (const auto& row : g) {
      json r = json::array();
      for (const auto& x : row) r.push_back(x ? json(*x) : json(nullptr));
      a.push_back(r);
    }
    return a;
  };
  return {{"row", p.row_key}, {"col", p.col_key.empty() ? json(nullptr) : json(p.col_key)},
          {"metric", p.metric}, {"stat", "mean"}, {"rows", values(p.rows)},
          {"cols", p.col_key.empty() ? json::array() : values(p.cols)}, {"mean", grid(p.mean)},
          {"std", grid(p.sd)}, {"n", p.n}};
}

std::string pivotText(const Pivot& p) {
  std::ostringstream o;
  o << p.metric << ", mean over the runs of each cell: " << p.row_key << " down"
    << (p.col_key.empty() ? "" : ", " + p.col_key + " across") << "\n";
  std::size_t w0 = p.row_key.size();
  for (const auto& r : p.rows) w0 = std::max(w0, r.size());
  std::vector<std::size_t> w;
  for (const auto& c : p.cols) w.push_back(std::max<std::size_t>(12, c.size() + 1));
  char b[64];
  o << "  " << std::string(w0 - std::min(w0, p.row_key.size()), ' ') << p.row_key;
  for (std::size_t j = 0; j < p.cols.size(); ++j)
    o << std::string(w[j] - std::min(w[j], (p.col_key.empty() ? p.metric : p.cols[j]).size()), ' ')
      << (p.col_key.empty() ? p.metric : p.cols[j]);
  o << "\n";
  for (std::size_t i = 0; i < p.rows.size(); ++i) {
    o << "  " << std::string(w0 - p.rows[i].size(), ' ') << p.rows[i];
    for (std::size_t j = 0; j < p.cols.size(); ++j) {
      if (p.mean[i][j]) std::snprintf(b, sizeof b, "%.6g", *p.mean[i][j]);
      else std::snprintf(b, sizeof b, "-");
      o << std::string(w[j] - std::min(w[j], std::strlen(b)), ' ') << b;
    }
    o << "\n";
  }
  return o.str();
}

}  // namespace maglev::sweep
