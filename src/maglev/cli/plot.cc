/// `maglev plot`: figures of run folders (overlaid) and of the model (docs/figures.md).

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "maglev/cli/commands.h"
#include "maglev/io/config.h"
#include "maglev/io/series_writer.h"
#include "maglev/report/figures.h"
#include "maglev/report/progress.h"

namespace maglev::cli {

namespace fs = std::filesystem;

std::string findPaperScenarios(const std::string& given);  // reproduce.cc

namespace {

struct PlotArgs {
  std::vector<std::string> runs;
  std::string out, format = "png", name, scenario;
  std::vector<std::string> sets;
  std::string metric = "e_rms_front_mm", x, series;  ///< sweep figures
  bool force_map = false, quiet = false;
};

/// Default output folder: beside the first run (its parent's figures/), or out/figures.
std::string defaultOut(const PlotArgs& a) {
  if (a.runs.empty()) return "out/figures";
  if (report::isSweepDir(a.runs.front())) return (fs::path(a.runs.front()) / "figures").string();
  fs::path run = fs::path(a.runs.front()).lexically_normal();
  if (run.filename().empty()) run = run.parent_path();  // "runs/x/" -> "runs/x"
  const fs::path parent = run.parent_path();
  return (parent.empty() ? fs::path("figures") : parent / "figures").string();
}

int cmdPlot(const PlotArgs& a) {
  if (a.runs.empty() && !a.force_map) {
    std::fprintf(stderr, "maglev plot: give one or more RUN_DIR, or --force-map (see maglev plot --help)\n");
    return kExitBadInput;
  }
  const std::string out = a.out.empty() ? defaultOut(a) : a.out;
  // Sweep folders (sweep.json + results.csv) get the sweep figures, design folders (`maglev design
  // --out`) their own figure set; the others are run folders.
  std::vector<std::string> runs, sweeps, designs;
  for (const auto& r : a.runs)
    (report::isSweepDir(r) ? sweeps : report::isDesignFolder(r) ? designs : runs).push_back(r);
  std::string name = a.name;
  if (name.empty() && !runs.empty()) {
    name = report::caseStem(runs.front());
    for (const auto& r : runs)
      if (report::caseStem(r) != name) name = "compare";
  }
  if (name == "model") {
    std::fprintf(stderr, "maglev plot: --name model is reserved for the model figures\n");
    return kExitBadInput;
  }
  // Bad input first (status 2), before anything is written or Python is looked for: each run
  // folder's pair, metrics.json and the series file it records, with its size and digest
  // (io::openRunPair; prepareRun checks it again as it reads).
  for (const auto& r : runs) {
    const char* missing = !fs::is_regular_file(fs::path(r) / "timeseries.csv") &&
                                  !fs::is_regular_file(fs::path(r) / "timeseries.h5")
                              ? "timeseries.csv or timeseries.h5"
                          : !fs::is_regular_file(fs::path(r) / "metrics.json") ? "metrics.json"
                                                                               : nullptr;
    if (missing) {
      std::fprintf(stderr, "maglev plot: %s: no %s (not a `maglev run` or `maglev design --out` folder?)\n", r.c_str(), missing);
      return kExitBadInput;
    }
    try {
      (void)io::openRunPair(r);
    } catch (const io::InputError& e) {
      std::fprintf(stderr, "maglev plot: %s\n", e.what());
      return kExitBadInput;
    }
  }
  Scenario model_sc;
  if (a.force_map || (!sweeps.empty() && !a.scenario.empty())) {
    try {
      std::string file = a.scenario;
      if (file.empty()) file = findPaperScenarios("") + "/straight_random_robustpi.toml";
      model_sc = loadScenario(file, a.sets);
    } catch (const ConfigError& e) {
      std::fprintf(stderr, "maglev plot: %s\n", e.what());
      return kExitBadInput;
    }
  }
  report::Renderer renderer;
  try {
    renderer = report::findRenderer();
  } catch (const report::PlotSetupError& e) {
    std::fprintf(stderr, "maglev plot: %s\n", e.what());
    return kExitError;
  }
  try {
    std::vector<nlohmann::json> jobs;
    const std::string data = out + "/data";
    if (!runs.empty()) jobs.push_back(report::prepareRunSet(runs, name, data));
    for (const auto& d : designs) jobs.push_back(report::prepareLinearFigures(d));
    for (const auto& sw : sweeps) {
      auto job = report::prepareSweepFigures(sw, a.metric, a.x, a.series);
      if (!a.name.empty()) job["name"] = a.name;
      const std::string sweep_name = job["name"].get<std::string>();
      jobs.push_back(std::move(job));
      // A speed sweep on the elastic guideway (docs/guideway.md) also gets its DAF figure.
      if (report::isGuidewaySpeedSweep(sw)) jobs.push_back(report::prepareSpeedSweepFigures(sw, sweep_name, model_sc));
    }
    if (a.force_map) jobs.push_back(report::prepareModelFigures(model_sc, data));
    report::StatusLine status(!a.quiet);
    report::RenderOptions opt;
    opt.out_dir = out;
    opt.format = a.format;
    opt.jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    opt.progress = [&](int k, int n, const std::string& file) {
      status.show("  figure " + std::to_string(k) + "/" + std::to_string(n) + " " + file);
    };
    const auto figs = report::renderFigures(renderer, jobs, opt);
    status.clear();
    if (!a.quiet) {
      std::printf("wrote %zu figures to %s:\n", figs.size(), out.c_str());
      for (const auto& f : figs) std::printf("  %-34s %s\n", f.file.c_str(), f.title.c_str());
      std::printf("(%s/manifest.json lists them; %s/data/ holds the numbers drawn)\n", out.c_str(), out.c_str());
    }
    for (const auto& j : jobs)
      for (const auto& r : j.value("runs", nlohmann::json::array()))
        for (const auto& n : r["notes"])
          std::fprintf(stderr, "maglev plot: note: %s: %s\n", r["dir"].get<std::string>().c_str(),
                       n.get<std::string>().c_str());
  } catch (const report::PlotInputError& e) {
    std::fprintf(stderr, "maglev plot: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev plot: %s\n", e.what());
    return kExitError;
  }
  return kExitOk;
}

}  // namespace

void addPlotCommand(CLI::App& app, CommandRegistry& reg) {
  auto a = std::make_shared<PlotArgs>();
  auto* c = app.add_subcommand("plot", "Figures of run folders (overlaid, e.g. PIDSAT beside RobustPI) and of the model; needs Python 3 with matplotlib");
  c->add_option("run_dirs", a->runs, "Run folders (each with metrics.json and its timeseries.csv or timeseries.h5), drawn together; or sweep folders (sweep.json, results.csv): a metric against a key and a heat map, and for a speed sweep on the elastic guideway its DAF against speed; or design folders (maglev design --out): poles, Bode and margins");
  c->add_option("--out", a->out, "Output folder (default: figures/ beside the first run folder; out/figures with --force-map alone)");
  c->add_option("--format", a->format, "png (default), svg or pdf")->check(CLI::IsMember({"png", "svg", "pdf"}));
  c->add_option("--name", a->name, "File name prefix of the run figures (default: the run folder's name without _pidsat/_robustpi)");
  c->add_flag("--force-map", a->force_map, "Also draw the model figures: force against current, eddy factor against speed, random profile and PSD");
  c->add_option("--scenario", a->scenario, "Scenario whose parameters the model figures (and a sweep figure's marked resonance speeds) use (default: scenarios/paper/straight_random_robustpi.toml; the defaults for a sweep)");
  c->add_option("--set", a->sets, "Override a key of that scenario (repeatable)")->allow_extra_args(false)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c->add_option("--metric", a->metric, "Sweep folders: the results.csv column to draw (default e_rms_front_mm)");
  c->add_option("--x", a->x, "Sweep folders: the key along the x axis (default: the first varied key)");
  c->add_option("--series", a->series, "Sweep folders: one line per value of this key (default: the second varied key; - for none)");
  c->add_flag("--quiet", a->quiet, "Print nothing but errors");
  reg.add(c, [a] { return cmdPlot(*a); });
}

}  // namespace maglev::cli
