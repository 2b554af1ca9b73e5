/// `maglev tune TUNE.toml --out DIR`: controller tuning with NLopt (docs/tuning.md).

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "maglev/cli/commands.h"
#include "maglev/tune/tune.h"

namespace maglev::cli {

namespace {

struct TuneArgs {
  std::string file, out;
  int jobs = 0;
  long long max_evaluations = -1;
  bool restart = false, quiet = false;
};

int cmdTune(const TuneArgs& a, const std::atomic<bool>* stop) {
  tune::TuneSpec spec;
  try {
    spec = tune::loadTune(a.file);
  } catch (const tune::TuneError& e) {
    std::fprintf(stderr, "maglev tune: %s\n", e.what());
    return kExitBadInput;
  }
  tune::TuneOptions opt;
  opt.out_dir = a.out.empty() ? "out/" + std::filesystem::path(a.file).stem().string() : a.out;
  opt.jobs = a.jobs;
  opt.max_evaluations = a.max_evaluations;
  opt.restart = a.restart;
  opt.quiet = a.quiet;
  opt.stop = stop;
  tune::TuneResult r;
  try {
    r = tune::runTune(spec, opt);
  } catch (const tune::TuneError& e) {
    std::fprintf(stderr, "maglev tune: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev tune: error: %s\n", e.what());
    return kExitError;
  }
  if (r.interrupted) {
    std::fprintf(stderr,
                 "maglev tune: stopped after %lld new evaluations (%lld from the journal); run the same command "
                 "again to resume from %s/journal.jsonl\n",
                 r.new_evaluations, r.cached_evaluations, opt.out_dir.c_str());
    return kExitInterrupted;
  }
  if (!a.quiet) {
    std::printf("tune %s: %zu candidates, %lld new evaluations (%lld from the journal), %.1f s wall\n", spec.name.c_str(),
                r.candidates.size(), r.new_evaluations, r.cached_evaluations, r.wall_time);
    for (std::size_t i = 0; i < r.candidates.size(); ++i) {
      const auto& c = r.candidates[i];
      std::printf("  %s: objective %.6g -> %.6g (%s) after %lld evaluations\n", c.name.c_str(), c.start_objective,
                  c.best_objective, c.best_feasible ? "feasible" : "INFEASIBLE", c.evaluations);
      for (std::size_t k = 0; k < c.best.size(); ++k)
        std::printf("    %s = %.6g (start %.6g)\n", spec.candidates[i].variables[k].key.c_str(), c.best[k], c.start[k]);
    }
    std::printf("wrote %s/tune.json, trace.csv, comparison.md, journal.jsonl\n", opt.out_dir.c_str());
  }
  return kExitOk;
}

}  // namespace

void addTuneCommand(CLI::App& app, CommandRegistry& reg) {
  auto a = std::make_shared<TuneArgs>();
  auto* c = app.add_subcommand("tune", "Tune controller gains with NLopt (global then local stage) against a weighted sum of metrics, with linear-margin and simulated constraints");
  c->add_option("tune_file", a->file, "Tune file (TOML, docs/tuning.md)")->required();
  c->add_option("--out", a->out, "Output folder (default: out/<tune file stem>); holds the journal a rerun resumes from");
  c->add_option("--jobs", a->jobs, "Parallel runs per evaluation (default: the file's jobs, else the machine's cores)")->check(CLI::Range(1, 256));
  c->add_option("--max-evaluations", a->max_evaluations, "Stop after this many new evaluations (status 4, as interrupted; rerun to resume)")
      ->check(CLI::Range(0LL, 100000000LL));
  c->add_flag("--restart", a->restart, "Start over: replace an existing journal in the output folder");
  c->add_flag("--quiet", a->quiet, "Print nothing but errors");
  const std::atomic<bool>* stop = reg.stop;
  reg.add(c, [a, stop] { return cmdTune(*a, stop); });
}

}  // namespace maglev::cli
