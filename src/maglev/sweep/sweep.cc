#include "maglev/sweep/sweep.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <toml++/toml.h>

#include "maglev/io/config.h"
#include "maglev/io/csv_writer.h"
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

std::string specHash(const SweepSpec& spec) {
  std::string text = "base=" + spec.base + "\nmode=" + spec.mode + "\n";
  for (const auto& a : spec.axes) {
    text += "axis " + a.key + ":";
    for (const auto& v : a.values) text += v + ";";
    text += "\n";
  }
  for (const auto& s : spec.sets) text += "set " + s + "\n";
  return hex16(fnv1a(text));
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
          get(ctrl.value("beta1", json()))};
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
      "peak_current_front", "rms_current_front", "time_at_limit_front", "beta1"};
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
  toml::table t;
  try {
    t = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw SweepError(path + ":" + std::to_string(e.source().begin.line) + ": " +
                     std::string(e.description()));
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
  // Type-check every value of every axis on the base scenario now, not at run time.
  Scenario base = spec.base.empty() ? Scenario{} : loadScenario(spec.base, spec.sets);
  spec.guideway = !spec.base.empty() && usesSpans(base);
  for (const auto& a : spec.axes) {
    if (a.key == "scenario") {
      for (const auto& v : a.values) {
        if (!fs::exists(unquote(v)))
          throw SweepError(path + ": key 'vary.scenario': no such file " + unquote(v));
        try {
          spec.guideway = spec.guideway || usesSpans(loadScenario(unquote(v), spec.sets));
        } catch (const ConfigError&) {
          // Reported when the run is set up (status error), as before.
        }
      }
      continue;
    }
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
  return spec;
}

std::vector<RunSpec> expandRuns(const SweepSpec& spec) {
  std::vector<RunSpec> runs;
  if (spec.axes.empty()) {
    runs.push_back({0, "", {}});
  } else if (spec.mode == "zip") {
    for (std::size_t i = 0; i < spec.axes.front().values.size(); ++i) {
      RunSpec r;
      for (const auto& a : spec.axes) r.params.emplace_back(a.key, a.values[i]);
      runs.push_back(r);
    }
  } else {
    std::size_t total = 1;
    for (const auto& a : spec.axes) total *= a.values.size();
    if (total > 10000000) throw SweepError(spec.file + ": more than 1e7 runs in the grid");
    for (std::size_t i = 0; i < total; ++i) {
      // Mixed-radix digits of i, the last axis varying fastest.
      RunSpec r;
      r.params.resize(spec.axes.size());
      std::size_t rest = i;
      for (std::size_t a = spec.axes.size(); a-- > 0;) {
        const std::size_t n = spec.axes[a].values.size();
        r.params[a] = {spec.axes[a].key, spec.axes[a].values[rest % n]};
        rest /= n;
      }
      runs.push_back(std::move(r));
    }
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i].index = static_cast<std::int64_t>(i);
    std::string text = "base=" + spec.base + "\n";
    for (const auto& s : spec.sets) text += "set " + s + "\n";
    for (const auto& [k, v] : runs[i].params) text += k + "=" + v + "\n";
    runs[i].id = hex16(fnv1a(text));
  }
  return runs;
}

Scenario scenarioOf(const SweepSpec& spec, const RunSpec& run) {
  std::string base = spec.base;
  std::vector<std::string> sets = spec.sets;
  for (const auto& [k, v] : run.params) {
    if (k == "scenario") base = unquote(v);
    else sets.push_back(k + "=" + v);
  }
  return loadScenario(base, sets);
}

std::pair<int, int> parseShard(const std::string& text) {
  int k = 0, n = 0;
  char extra = 0;
  if (std::sscanf(text.c_str(), "%d/%d%c", &k, &n, &extra) != 2 || n < 1 || k < 1 || k > n)
    throw SweepError("--shard '" + text + "': expected K/N with 1 <= K <= N, e.g. 3/10");
  return {k, n};
}

SweepResult runSweep(const SweepSpec& spec, const SweepOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(opt.out_dir);
  const auto all = expandRuns(spec);
  std::vector<RunSpec> mine;
  for (const auto& r : all)
    if (r.index % opt.shard_n == opt.shard_k - 1) mine.push_back(r);
  const auto header = headerOf(spec);
  const std::string header_line = joinCsv(header);

  // The journal: one complete line per finished run. A line cut short by a kill is dropped.
  const std::string journal = opt.out_dir + "/results.journal.csv";
  std::map<std::int64_t, std::vector<std::string>> done;
  if (fs::exists(journal)) {
    std::ifstream in(journal, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t complete = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
    if (complete < text.size()) fs::resize_file(journal, complete);
    std::istringstream lines(text.substr(0, complete));
    std::string line;
    bool first = true;
    while (std::getline(lines, line)) {
      if (first) {
        if (line != header_line)
          throw SweepError(journal + ": belongs to a different sweep (header differs); use another --out");
        first = false;
        continue;
      }
      auto cells = splitCsvLine(line);
      if (cells.size() != header.size()) continue;
      const std::int64_t index = std::stoll(cells[0]);
      if (index < 0 || index >= static_cast<std::int64_t>(all.size()) || all[index].id != cells[1])
        throw SweepError(journal + ": run " + cells[0] + " does not match this sweep; use another --out");
      done[index] = std::move(cells);
    }
  }
  std::FILE* jf = std::fopen(journal.c_str(), "ab");
  if (!jf) throw SweepError("cannot write " + journal);
  if (std::ftell(jf) == 0) {
    const std::string h = header_line + "\n";
    std::fwrite(h.data(), 1, h.size(), jf);
    std::fflush(jf);
  }

  SweepResult res;
  res.total = static_cast<std::int64_t>(mine.size());
  std::vector<const RunSpec*> todo;
  for (const auto& r : mine) {
    if (done.count(r.index)) ++res.skipped;
    else todo.push_back(&r);
  }
  std::mutex mu;
  std::atomic<std::size_t> next{0};
  const bool tty = !opt.quiet && ::isatty(STDERR_FILENO);
  auto worker = [&] {
    for (;;) {
      if (opt.stop && opt.stop->load()) return;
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
        if (spec.keep_runs) ro.out_dir = opt.out_dir + "/runs/" + r.id;
        const auto out = sim::runScenario(sc, ro);
        if (out.status == sim::RunStatus::interrupted) return;  // not recorded: redone on resume
        cells[2] = out.status == sim::RunStatus::diverged ? "diverged"
                   : out.report.at("failure").get<bool>() ? "failed"
                                                          : "ok";
        metrics = metricCells(out.report, spec.guideway);
      } catch (const std::exception& e) {
        cells[2] = "error";
        cells[3] = e.what();
      }
      cells.insert(cells.end(), metrics.begin(), metrics.end());
      const std::string line = joinCsv(cells) + "\n";
      std::lock_guard<std::mutex> lock(mu);
      std::fwrite(line.data(), 1, line.size(), jf);
      std::fflush(jf);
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
  std::fclose(jf);
  if (tty) std::fprintf(stderr, "\n");
  res.interrupted = static_cast<std::int64_t>(done.size()) < res.total;

  // results.csv: every finished run of the shard, sorted by index, written atomically.
  std::string csv = header_line + "\n";
  for (const auto& [idx, cells] : done) csv += joinCsv(cells) + "\n";
  io::writeFileAtomic(opt.out_dir + "/results.csv", csv);
  json manifest = {{"name", spec.name},
                   {"sweep_file", spec.file},
                   {"spec_hash", specHash(spec)},
                   {"total_runs", all.size()},
                   {"shard", {opt.shard_k, opt.shard_n}},
                   {"runs_in_shard", res.total},
                   {"runs_done", done.size()},
                   {"complete", !res.interrupted},
                   {"columns", header}};
  io::writeFileAtomic(opt.out_dir + "/sweep.json", manifest.dump(2) + "\n");
  res.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

Table readResults(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SweepError(path + ": cannot open results");
  Table t;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    auto cells = splitCsvLine(line);
    if (t.header.empty()) {
      t.header = std::move(cells);
    } else {
      if (cells.size() != t.header.size())
        throw SweepError(path + ":" + std::to_string(n) + ": expected " +
                         std::to_string(t.header.size()) + " cells, got " + std::to_string(cells.size()));
      t.rows.push_back(std::move(cells));
    }
  }
  if (t.header.empty()) throw SweepError(path + ": empty results file");
  return t;
}

void mergeShards(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw SweepError("merge: no shard folders given");
  json first;
  std::map<std::int64_t, std::vector<std::string>> rows;
  std::vector<std::string> header;
  std::set<int> shards_seen;
  for (const auto& d : dirs) {
    std::ifstream in(d + "/sweep.json");
    if (!in) throw SweepError(d + ": no sweep.json (not a sweep output folder)");
    const json m = json::parse(in);
    if (first.is_null()) first = m;
    if (m.at("spec_hash") != first.at("spec_hash") || m.at("total_runs") != first.at("total_runs"))
      throw SweepError(d + ": belongs to a different sweep than " + dirs.front());
    const Table t = readResults(d + "/results.csv");
    if (header.empty()) header = t.header;
    if (t.header != header) throw SweepError(d + "/results.csv: columns differ from " + dirs.front());
    for (const auto& r : t.rows) {
      const std::int64_t idx = std::stoll(r.at(0));
      if (!rows.emplace(idx, r).second)
        throw SweepError("merge: run " + r.at(0) + " (id " + r.at(1) + ") appears twice (again in " + d + ")");
    }
  }
  const std::int64_t total = first.at("total_runs").get<std::int64_t>();
  std::vector<std::int64_t> missing;
  for (std::int64_t i = 0; i < total; ++i)
    if (!rows.count(i)) missing.push_back(i);
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < std::min<std::size_t>(missing.size(), 10); ++i)
      list += (i ? ", " : "") + std::to_string(missing[i]);
    throw SweepError("merge: " + std::to_string(missing.size()) + " of " + std::to_string(total) +
                     " runs are missing (indices " + list + (missing.size() > 10 ? ", ..." : "") + ")");
  }
  fs::create_directories(out_dir);
  std::string csv = joinCsv(header) + "\n";
  for (const auto& [idx, r] : rows) csv += joinCsv(r) + "\n";
  io::writeFileAtomic(out_dir + "/results.csv", csv);
  json m = first;
  m["shard"] = {1, 1};
  m["runs_in_shard"] = total;
  m["runs_done"] = total;
  m["complete"] = true;
  m["merged_from"] = dirs;
  io::writeFileAtomic(out_dir + "/sweep.json", m.dump(2) + "\n");
}

json summarize(const Table& results, const std::vector<std::string>& by) {
  std::vector<int> by_col;
  for (const auto& k : by) {
    const auto it = std::find(results.header.begin(), results.header.end(), k);
    if (it == results.header.end()) {
      std::string cols;
      for (const auto& h : results.header) cols += " " + h;
      throw SweepError("summarize --by '" + k + "': no such column (columns:" + cols + ")");
    }
    by_col.push_back(static_cast<int>(it - results.header.begin()));
  }
  const int status_col = 2;
  std::map<std::vector<std::string>, std::vector<const std::vector<std::string>*>> groups;
  for (const auto& r : results.rows) {
    std::vector<std::string> key;
    for (int c : by_col) key.push_back(r[c]);
    groups[key].push_back(&r);
  }
  json out = {{"by", by}, {"groups", json::array()}};
  for (const auto& [key, rows] : groups) {
    json g = {{"key", json::object()}, {"runs", rows.size()}, {"metrics", json::object()}};
    for (std::size_t i = 0; i < by.size(); ++i) g["key"][by[i]] = key[i];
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
      o << " " << it.key() << "=" << it->get<std::string>();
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

}  // namespace maglev::sweep
