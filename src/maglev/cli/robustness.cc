/// `maglev robustness`: PIDSAT and RobustPI under the real levitation chain (issue 17): a study
/// file (scenarios/robustness/study.toml) names the cases (a scenario per controller) and the
/// conditions (overrides: the coil and chopper, real sensors with each rate estimator,
/// payloads, an amplifier failure, a stuck sensor, plant-model mismatch); every case x
/// condition x controller runs in parallel; the table (robustness.md, .json, .csv) and the
/// figures (scripts/robustness_plot.py) go to the output folder. docs/robustness.md reads them.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "maglev/cli/commands.h"
#include "maglev/cli/process.h"
#include "maglev/io/config.h"
#include "maglev/io/csv_writer.h"
#include "maglev/io/files.h"
#include "maglev/io/series_writer.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/single_point.h"
#include "maglev/plant/vehicle.h"
#include "maglev/report/figures.h"
#include "maglev/report/progress.h"
#include "maglev/sim/run.h"
#include "maglev/track/track.h"

namespace maglev::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct RobustnessArgs {
  std::string out = "out/robustness", study;
  int jobs = 0;
  std::vector<std::string> sets;
  std::vector<std::string> only;  ///< run only these conditions
  bool quiet = false, no_figures = false;
};

struct StudyCase {
  std::string name, label;
  std::vector<std::pair<std::string, std::string>> controllers;  ///< (controller, scenario file)
};
struct Condition {
  std::string name, label, group;
  std::vector<std::string> sets, cases;
  bool nominal_model = false;  ///< the controllers keep the unperturbed plant's model
};
struct Study {
  std::string file, name;
  std::vector<StudyCase> cases;
  std::vector<Condition> conditions;
};

/// A bad study file: what() names the file and the entry.
struct StudyError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

std::string findStudy(const std::string& given) {
  if (!given.empty()) return given;
  for (const fs::path& p : {fs::path("scenarios/robustness/study.toml"),
                            fs::path(MAGLEV_SOURCE_DIR) / "scenarios/robustness/study.toml"})
    if (fs::exists(p)) return p.string();
  return "scenarios/robustness/study.toml";
}

std::string text(const toml::table& t, const char* key, const std::string& where, bool required = true) {
  if (const auto* v = t.get(key)) {
    if (const auto* s = v->as_string()) return s->get();
    throw StudyError(where + ": '" + key + "' must be a string");
  }
  if (required) throw StudyError(where + ": missing '" + key + "'");
  return {};
}

std::vector<std::string> strings(const toml::table& t, const char* key, const std::string& where) {
  std::vector<std::string> out;
  if (const auto* v = t.get(key)) {
    const auto* a = v->as_array();
    if (!a) throw StudyError(where + ": '" + key + "' must be an array of strings");
    for (const auto& e : *a) {
      if (!e.is_string()) throw StudyError(where + ": '" + key + "' must be an array of strings");
      out.push_back(e.as_string()->get());
    }
  }
  return out;
}

Study loadStudy(const std::string& path) {
  std::string content;
  try {
    content = io::readRegularFile(path);  // a regular file only (io/files.h): never a FIFO or folder
  } catch (const io::InputError& e) {
    throw StudyError(path + ": cannot read the study file: " + e.reason);
  }
  toml::table t;
  try {
    t = toml::parse(content, path);
  } catch (const toml::parse_error& e) {
    throw StudyError(path + ":" + std::to_string(e.source().begin.line) + ": " + tomlErrorMessage(e, content));
  }
  Study s;
  s.file = path;
  s.name = text(t, "name", path, false);
  const fs::path folder = fs::path(path).parent_path();
  const auto* cases = t.get_as<toml::array>("case");
  const auto* conds = t.get_as<toml::array>("condition");
  if (!cases || cases->empty() || !conds || conds->empty())
    throw StudyError(path + ": needs [[case]] and [[condition]] entries");
  for (std::size_t i = 0; i < cases->size(); ++i) {
    const std::string where = path + ": case " + std::to_string(i + 1);
    const auto* c = (*cases)[i].as_table();
    if (!c) throw StudyError(where + ": not a table");
    StudyCase sc;
    sc.name = text(*c, "name", where);
    sc.label = text(*c, "label", where, false);
    for (const char* ctrl : {"pidsat", "robustpi"}) {
      const std::string f = text(*c, ctrl, where, false);
      if (!f.empty()) sc.controllers.emplace_back(ctrl, fs::path(f).is_relative() ? (folder / f).string() : f);
    }
    if (sc.controllers.empty()) throw StudyError(where + ": give 'pidsat' and/or 'robustpi' scenario files");
    s.cases.push_back(sc);
  }
  for (std::size_t i = 0; i < conds->size(); ++i) {
    const std::string where = path + ": condition " + std::to_string(i + 1);
    const auto* c = (*conds)[i].as_table();
    if (!c) throw StudyError(where + ": not a table");
    Condition cd;
    cd.name = text(*c, "name", where);
    cd.label = text(*c, "label", where, false);
    cd.group = text(*c, "group", where, false);
    cd.sets = strings(*c, "set", where);
    cd.cases = strings(*c, "cases", where);
    if (const auto* v = c->get("nominal_model")) cd.nominal_model = v->value_or(false);
    for (const auto& name : cd.cases)
      if (std::none_of(s.cases.begin(), s.cases.end(), [&](const StudyCase& k) { return k.name == name; }))
        throw StudyError(where + ": unknown case '" + name + "'");
    if (cd.cases.empty())
      for (const auto& k : s.cases) cd.cases.push_back(k.name);
    s.conditions.push_back(cd);
  }
  return s;
}

/// PIDSAT's feedforward of the scenario's own plant (the static current at the target gap).
double plantFeedforward(const Scenario& sc) {
  const Scenario flat = withFlatTrack(sc);
  const magnet::LevitationForce force(flat.force);
  const track::Track trk(flat.track, -1.0, 1.0);
  if (flat.sim.plant == "vehicle") return plant::Vehicle(flat, force, trk).feedforwardCurrent();
  return plant::SinglePoint(flat, force, trk).feedforwardCurrent();
}

struct Job {
  std::string case_name, condition, controller, file, dir;
  Scenario sc;
  sim::RunResult result;
  std::string error;
  bool stopped_in_setup = false;
};

double num(const json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

std::string fmt(double v, int prec) {
  if (!std::isfinite(v)) return "-";
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

/// One row of the table from a run's report.
json rowOf(const Job& j) {
  const json& r = j.result.report;
  const json& m = r["metrics"];
  double peak_i = 0.0, peak_u = -1.0;
  std::string peak_i_unit;
  for (auto it = m["units"].begin(); it != m["units"].end(); ++it) {
    const double i = num((*it)["peak_current"]);
    if (i > peak_i) peak_i = i, peak_i_unit = it.key();
    if (it->contains("peak_voltage")) peak_u = std::max(peak_u, num((*it)["peak_voltage"]));
  }
  json row = {{"case", j.case_name},
              {"condition", j.condition},
              {"controller", j.controller},
              {"status", r["status"]},
              {"failure", r["failure"]},
              {"max_e_front_mm", m["max_e_front_mm"]},
              {"max_e_rear_mm", m["max_e_rear_mm"]},
              {"e_rms_front_mm", m["e_rms_front_mm"]},
              {"e_rms_rear_mm", m["e_rms_rear_mm"]},
              {"peak_current_A", peak_i},
              {"peak_current_unit", peak_i_unit},
              {"peak_voltage_V", peak_u >= 0.0 ? json(peak_u) : json(nullptr)},
              {"contacts", m["contacts"]},
              {"contacts_total", m["contacts_total"]},
              {"W", m["W"]},
              {"run", j.dir}};
  if (m.contains("energy")) row["energy_per_km_kWh"] = m["energy"]["per_km_kWh"];
  return row;
}

/// The verdict of a row against its baseline (the same case and controller under the first
/// condition): fails = the run diverged or touched a skid or the rail in the metrics window, or
/// max|e| reached 8 mm (of the 8 mm to the skids); degrades = max|e| or e_RMS of the front or
/// rear unit more than 25 % above the baseline's, or peak current at the 100-A limit where the
/// baseline was not; holds otherwise.
std::string verdict(const json& row, const json* base) {
  const double front = num(row["max_e_front_mm"]), rear = num(row["max_e_rear_mm"]);
  if (row["status"] != "ok" || row["contacts"].get<long long>() > 0 || std::max(front, rear) >= 8.0)
    return "fails";
  if (!base) return "holds";
  for (const char* k : {"max_e_front_mm", "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm"})
    if (num(row[k]) > 1.25 * num((*base)[k])) return "degrades";
  if (num(row["peak_current_A"]) >= 99.999 && num((*base)["peak_current_A"]) < 99.999) return "degrades";
  return "holds";
}

std::string markdownTable(const Study& st, const json& rows, double wall, unsigned threads) {
  std::ostringstream md;
  md << "# Robustness study: PIDSAT and RobustPI under the real levitation chain\n\n"
     << "Study file `" << fs::path(st.file).filename().string() << "`; " << rows.size() << " runs in "
     << fmt(wall, 1) << " s wall on " << threads << " thread(s). Errors in mm over the metrics window "
     << "(front / rear unit of module 1L: for the amplifier and sensor faults, the failed unit / its "
     << "module neighbour). Peak current: the largest of any unit; peak voltage: of any unit (coil "
     << "and voltage actuators only). Contacts: skid or rail contacts inside the window. Verdict "
     << "against the same case and controller under the first condition: fails = diverged, a "
     << "contact, or max|e| >= 8 mm; degrades = a max|e| or e_RMS more than 25 % above it, or the "
     << "current at its limit where it was not; else holds.\n";
  for (const auto& c : st.cases) {
    md << "\n## " << c.name << (c.label.empty() ? "" : ": " + c.label) << "\n\n"
       << "| condition | controller | max\\|e\\| front | max\\|e\\| rear | e_RMS front | e_RMS rear | "
          "peak I [A] | peak U [V] | contacts | W | verdict |\n"
       << "|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& row : rows) {
      if (row["case"] != c.name) continue;
      md << "| " << row["condition"].get<std::string>() << " | " << row["controller"].get<std::string>()
         << " | " << fmt(num(row["max_e_front_mm"]), 3) << " | " << fmt(num(row["max_e_rear_mm"]), 3) << " | "
         << fmt(num(row["e_rms_front_mm"]), 3) << " | " << fmt(num(row["e_rms_rear_mm"]), 3) << " | "
         << fmt(num(row["peak_current_A"]), 1) << " | " << fmt(num(row["peak_voltage_V"]), 0) << " | "
         << row["contacts"].get<long long>() << " | " << fmt(num(row["W"]), 2) << " | "
         << row["verdict"].get<std::string>() << (row["status"] != "ok" ? " (" + row["status"].get<std::string>() + ")" : "")
         << " |\n";
    }
  }
  md << "\n## Conditions\n\n| condition | what | overrides |\n|---|---|---|\n";
  for (const auto& cd : st.conditions) {
    std::string sets;
    for (const auto& s : cd.sets) sets += (sets.empty() ? "" : "; ") + s;
    if (cd.nominal_model) sets += (sets.empty() ? "" : "; ") + std::string("controllers keep the nominal plant's model");
    std::string escaped;
    for (char ch : sets) escaped += ch == '|' ? std::string("\\|") : std::string(1, ch);
    md << "| " << cd.name << " | " << cd.label << " | `" << (escaped.empty() ? "-" : escaped) << "` |\n";
  }
  return md.str();
}

int runRobustness(const RobustnessArgs& a, const std::atomic<bool>* stop) {
  Study st;
  std::vector<Job> jobs;
  // The study's tables are one result, committed together with robustness.json last (io/files.h).
  const std::string md_path = a.out + "/robustness.md", csv_path = a.out + "/robustness.csv",
                    json_path = a.out + "/robustness.json";
  std::vector<std::string> targets = {md_path, csv_path, json_path};
  try {
    st = loadStudy(findStudy(a.study));
    std::map<std::string, std::pair<double, double>> nominal;  // file -> (ff, beta1)
    for (const auto& cd : st.conditions) {
      if (!a.only.empty() && std::find(a.only.begin(), a.only.end(), cd.name) == a.only.end()) continue;
      for (const auto& cname : cd.cases) {
        const StudyCase& c = *std::find_if(st.cases.begin(), st.cases.end(),
                                           [&](const StudyCase& k) { return k.name == cname; });
        for (const auto& [ctrl, file] : c.controllers) {
          std::vector<std::string> sets = a.sets;
          if (cd.nominal_model) {
            auto it = nominal.find(file);
            if (it == nominal.end()) {
              const Scenario base = loadScenario(file, a.sets);
              it = nominal.emplace(file, std::make_pair(plantFeedforward(base), sim::resolvedBeta1(base))).first;
            }
            char b[96];
            std::snprintf(b, sizeof b, "controller.pidsat.feedforward_current=%.17g", it->second.first);
            sets.push_back(b);
            std::snprintf(b, sizeof b, "controller.robustpi.beta1=%.17g", it->second.second);
            sets.push_back(b);
          }
          sets.insert(sets.end(), cd.sets.begin(), cd.sets.end());
          Job j;
          j.case_name = c.name, j.condition = cd.name, j.controller = ctrl, j.file = file;
          j.dir = a.out + "/runs/" + c.name + "__" + cd.name + "__" + ctrl;
          j.sc = loadScenario(file, sets);
          // The columns the figures read: what the controller saw, beside the truth.
          std::vector<std::string> cols = {"default"};
          if (j.sc.sim.plant == "vehicle") {
            cols.insert(cols.end(), {"gap_rate_1L_*", "current_1L_*"});
            if (usesChain(j.sc)) cols.insert(cols.end(), {"gap_meas_1L_*", "gap_rate_meas_1L_*"});
          } else if (usesChain(j.sc)) {
            cols.insert(cols.end(), {"gap_meas", "gap_rate_meas"});
          }
          j.sc.output.columns = cols;
          sim::resolveColumns(j.sc);
          jobs.push_back(std::move(j));
        }
      }
    }
    // An input that is one of the outputs is refused before anything runs (io::InputError).
    for (const auto& j : jobs)
      for (const std::string& f : {io::seriesFileName(j.sc.output.format), std::string("metrics.json")})
        targets.push_back(j.dir + "/" + f);
    io::refuseOutputAsInput(st.file, targets);
    for (const auto& j : jobs) {
      io::refuseOutputAsInput(j.file, targets);
      for (const std::string& f : inputFiles(j.sc)) io::refuseOutputAsInput(f, targets);  // load tables
    }
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "maglev robustness: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "maglev robustness: %s\n", e.what());
    return kExitBadInput;
  }
  if (jobs.empty()) {
    std::fprintf(stderr, "maglev robustness: no condition selected (--only names none of the study's)\n");
    return kExitBadInput;
  }
  // An output that cannot be written (a folder named robustness.json) fails now, not at the end.
  io::createFolder(a.out);
  io::checkOutputTargets(targets);
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned threads = std::min<unsigned>(a.jobs > 0 ? static_cast<unsigned>(a.jobs) : hw,
                                              static_cast<unsigned>(jobs.size()));
  report::StatusLine status(!a.quiet);
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex print_mu;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= jobs.size()) return;
      Job& j = jobs[i];
      try {
        sim::RunOptions opt;
        opt.out_dir = j.dir;
        opt.stop = stop;
        j.result = sim::runScenario(j.sc, opt);
      } catch (const sim::SetupInterrupted&) {
        j.stopped_in_setup = true;  // stopped before its first step: no files, as interrupted
      } catch (const std::exception& e) {
        j.error = e.what();
      }
      const std::size_t k = ++done;
      std::lock_guard<std::mutex> lock(print_mu);
      status.show("  [" + std::to_string(k) + "/" + std::to_string(jobs.size()) + "] " + j.case_name + " " +
                  j.condition + " " + j.controller);
    }
  };
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < threads; ++k) pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  status.clear();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const auto& j : jobs)
    if (!j.error.empty()) {
      std::fprintf(stderr, "maglev robustness: %s %s %s: %s\n", j.case_name.c_str(), j.condition.c_str(),
                   j.controller.c_str(), j.error.c_str());
      return kExitError;
    }
  for (const auto& j : jobs)
    if (j.stopped_in_setup || j.result.status == sim::RunStatus::interrupted) {
      std::fprintf(stderr, "maglev robustness: interrupted; the run folders hold complete files up to then, "
                           "no table written%s\n", stoppedBy().c_str());
      return kExitInterrupted;
    }

  json rows = json::array();
  for (const auto& j : jobs) rows.push_back(rowOf(j));
  const std::string first = jobs.front().condition;
  for (auto& row : rows) {
    const json* base = nullptr;
    for (const auto& b : rows)
      if (b["condition"] == first && b["case"] == row["case"] && b["controller"] == row["controller"]) base = &b;
    row["verdict"] = verdict(row, base == &row ? nullptr : base);
  }
  json conditions = json::array();
  for (const auto& cd : st.conditions)
    conditions.push_back({{"name", cd.name}, {"label", cd.label}, {"group", cd.group}, {"set", cd.sets},
                          {"cases", cd.cases}, {"nominal_model", cd.nominal_model}});
  json cases = json::array();
  for (const auto& c : st.cases) cases.push_back({{"name", c.name}, {"label", c.label}});
  const json out = {{"study", st.file}, {"name", st.name}, {"wall_time_s", wall}, {"threads", threads},
                    {"overrides", a.sets}, {"cases", cases}, {"conditions", conditions}, {"rows", rows}};
  std::string csv = "case,condition,controller,status,verdict,max_e_front_mm,max_e_rear_mm,e_rms_front_mm,"
                    "e_rms_rear_mm,peak_current_A,peak_voltage_V,contacts,W\n";
  for (const auto& row : rows) {
    csv += row["case"].get<std::string>() + "," + row["condition"].get<std::string>() + "," +
           row["controller"].get<std::string>() + "," + row["status"].get<std::string>() + "," +
           row["verdict"].get<std::string>();
    for (const char* k : {"max_e_front_mm", "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm",
                          "peak_current_A", "peak_voltage_V"})
      csv += "," + (row[k].is_number() ? fmt(row[k].get<double>(), 6) : std::string());
    csv += "," + std::to_string(row["contacts"].get<long long>()) + "," +
           (row["W"].is_number() ? fmt(row["W"].get<double>(), 4) : std::string()) + "\n";
  }
  const std::string md = markdownTable(st, rows, wall, threads);
  {
    io::PendingFile md_file(md_path), csv_file(csv_path), json_file(json_path);
    md_file.write(md);
    csv_file.write(csv);
    json_file.write(out.dump(2) + "\n");
    io::commitTogether({&md_file, &csv_file, &json_file});
  }

  int rc = kExitOk;
  if (!a.no_figures) {
    try {
      const report::Renderer r = report::findRenderer();
      const fs::path script = fs::path(r.script).parent_path() / "robustness_plot.py";
      std::string err;
      const int s = report::runProcess({r.python, script.string(), a.out}, &err);
      if (s != 0) throw report::PlotSetupError(script.string() + " failed (status " + std::to_string(s) + "): " + err);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "maglev robustness: figures not drawn: %s\n", e.what());
      rc = kExitError;
    }
  }
  if (!a.quiet) {
    std::cout << md;
    std::printf("\nwrote %s/robustness.{md,json,csv}%s and %zu run folders in %s/runs (%.1f s wall, %u threads)\n",
                a.out.c_str(), a.no_figures || rc != kExitOk ? "" : ", figures/", jobs.size(), a.out.c_str(),
                wall, threads);
  }
  return rc;
}

}  // namespace

void addRobustnessCommand(CLI::App& app, CommandRegistry& reg) {
  auto args = std::make_shared<RobustnessArgs>();
  auto* c = app.add_subcommand("robustness",
                               "Compare PIDSAT and RobustPI under the real levitation chain (coil, sensors, "
                               "loads, faults, model mismatch): scenarios/robustness/study.toml");
  c->add_option("--out", args->out, "Output folder (default: out/robustness)");
  c->add_option("--study", args->study, "Study file (default: scenarios/robustness/study.toml)");
  c->add_option("--jobs", args->jobs, "Parallel runs (default: the machine's cores)")->check(CLI::Range(1, 256));
  c->add_option("--set", args->sets, "Override a key in every run (repeatable)")
      ->allow_extra_args(false)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c->add_option("--only", args->only, "Run only these conditions (repeatable)")
      ->allow_extra_args(false)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c->add_flag("--quiet", args->quiet, "Print nothing but errors");
  c->add_flag("--no-figures", args->no_figures, "Skip DIR/figures/ (no Python needed)");
  reg.add(c, [args, &reg] {
    try {
      return runRobustness(*args, reg.stop);
    } catch (const std::exception& e) {  // io::IoError: an output that cannot be written
      std::fprintf(stderr, "maglev robustness: error: %s\n", e.what());
      return kExitError;
    }
  });
}

}  // namespace maglev::cli
