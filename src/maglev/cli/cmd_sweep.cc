/// `maglev sweep`, `maglev merge`, `maglev summarize` (issue 8; docs/sweeps.md).

#include <cstdio>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "maglev/cli/commands.h"
#include "maglev/cli/process.h"
#include "maglev/io/config.h"
#include "maglev/io/files.h"
#include "maglev/sweep/sweep.h"

namespace maglev::cli {

namespace {

struct SweepArgs {
  std::string file, out, shard = "1/1";
  int jobs = 0;
  bool quiet = false;
};
struct MergeArgs {
  std::vector<std::string> dirs;
  std::string out;
};
struct SummarizeArgs {
  std::string dir;
  std::vector<std::string> by, pivot;
  std::string metric;
  bool json = false;
};

int doSweep(const SweepArgs& a, const std::atomic<bool>* stop) {
  sweep::SweepSpec spec;
  sweep::SweepOptions opt;
  try {
    spec = sweep::loadSweep(a.file);
    std::tie(opt.shard_k, opt.shard_n) = sweep::parseShard(a.shard);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev sweep: %s\n", e.what());
    return kExitBadInput;
  }
  opt.out_dir = a.out;
  opt.jobs = a.jobs;
  opt.quiet = a.quiet;
  opt.stop = stop;
  try {
    const auto r = sweep::runSweep(spec, opt);
    if (!a.quiet)
      std::printf("sweep %s, shard %d/%d: %lld runs (%lld already done, %lld run now, %lld not ok) in %.2f s"
                  " (%.2f runs/s); results in %s/results.csv\n",
                  spec.name.c_str(), opt.shard_k, opt.shard_n, static_cast<long long>(r.total),
                  static_cast<long long>(r.skipped), static_cast<long long>(r.ran),
                  static_cast<long long>(r.failed), r.wall_time,
                  r.wall_time > 0 ? static_cast<double>(r.ran) / r.wall_time : 0.0, a.out.c_str());
    // Exit 0 only when every run of the shard is recorded and the files are written.
    if (r.unwritten > 0) {
      std::fprintf(stderr,
                   "maglev sweep: %lld run(s) could not be written (first: %s); they are not recorded "
                   "and run again when the same command is started again\n",
                   static_cast<long long>(r.unwritten), r.first_write_error.c_str());
      return kExitError;
    }
    if (r.interrupted) {
      std::fprintf(stderr, "maglev sweep: interrupted%s; run the same command again to resume\n",
                   stoppedBy().c_str());
      return kExitInterrupted;
    }
    if (!r.complete) {
      std::fprintf(stderr, "maglev sweep: not every run was recorded; run the same command again\n");
      return kExitError;
    }
    return kExitOk;
  } catch (const sweep::SweepError& e) {
    std::fprintf(stderr, "maglev sweep: %s\n", e.what());
    return kExitBadInput;
  } catch (const io::IoError& e) {
    std::fprintf(stderr, "maglev sweep: error: %s\n", e.what());
    return kExitError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev sweep: error: %s\n", e.what());
    return kExitError;
  }
}

int doMerge(const MergeArgs& a) {
  try {
    sweep::mergeShards(a.dirs, a.out);
    std::printf("merged %zu folders into %s/results.csv\n", a.dirs.size(), a.out.c_str());
    return kExitOk;
  } catch (const io::IoError& e) {
    std::fprintf(stderr, "maglev merge: error: %s\n", e.what());
    return kExitError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev merge: %s\n", e.what());
    return kExitBadInput;
  }
}

int doSummarize(const SummarizeArgs& a) {
  try {
    const auto table = sweep::readResultsDir(a.dir);
    if (!a.pivot.empty()) {  // --pivot ROW COL --metric M: the metric's mean per cell
      if (a.metric.empty()) throw sweep::SweepError("--pivot ROW COL needs --metric M (a results.csv column)");
      const auto p = sweep::pivot(table, a.pivot[0], a.pivot.size() > 1 ? a.pivot[1] : "", a.metric);
      if (a.json) std::cout << sweep::pivotJson(p).dump(2) << "\n";
      else std::cout << sweep::pivotText(p);
      return kExitOk;
    }
    const auto s = sweep::summarize(table, a.by);
    if (a.json) std::cout << s.dump(2) << "\n";
    else std::cout << sweep::summaryText(s);
    return kExitOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev summarize: %s\n", e.what());
    return kExitBadInput;
  }
}

}  // namespace

void addSweepCommands(CLI::App& app, CommandRegistry& reg) {
  auto sa = std::make_shared<SweepArgs>();
  auto* c = app.add_subcommand("sweep", "Run a parameter sweep or Monte Carlo study (docs/sweeps.md)");
  c->add_option("sweep_file", sa->file, "Sweep file (TOML)")->required();
  c->add_option("--out", sa->out, "Output folder (results.csv, sweep.json, journal)")->required();
  c->add_option("--jobs", sa->jobs, "Parallel runs (default: the machine's cores)")->check(CLI::Range(1, 1024));
  c->add_option("--shard", sa->shard, "Run the K-th of N disjoint slices, K/N (default 1/1)");
  c->add_flag("--quiet", sa->quiet, "Print nothing but errors");
  reg.add(c, [sa, &reg] { return doSweep(*sa, reg.stop); });

  auto ma = std::make_shared<MergeArgs>();
  auto* m = app.add_subcommand("merge", "Combine shard outputs, checking nothing is missing or duplicated");
  m->add_option("dirs", ma->dirs, "Shard output folders")->required();
  m->add_option("--out", ma->out, "Merged output folder")->required();
  reg.add(m, [ma] { return doMerge(*ma); });

  auto su = std::make_shared<SummarizeArgs>();
  auto* s = app.add_subcommand("summarize", "Mean, std and 5/50/95 % percentiles of each metric per group");
  s->add_option("dir", su->dir, "Sweep output folder (with results.csv)")->required();
  s->add_option("--by", su->by, "Group by these columns (repeatable)")
      ->allow_extra_args(false)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  s->add_option("--pivot", su->pivot, "ROW COL: a table of --metric's mean with ROW's values down and COL's across")
      ->expected(2);
  s->add_option("--metric", su->metric, "The results.csv column of --pivot's cells");
  s->add_flag("--json", su->json, "Print JSON instead of a table");
  reg.add(s, [su] { return doSummarize(*su); });
}

}  // namespace maglev::cli
