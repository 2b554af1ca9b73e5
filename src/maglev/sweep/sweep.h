#pragma once
/// Parameter sweeps and Monte Carlo runs (issue 8): a sweep file names a base scenario and the
/// keys to vary; every run gets a stable id from its parameters; results stream to a journal so
/// a killed sweep resumes without losing or duplicating a row; shards split a sweep across
/// machines.

#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/scenario.h"

namespace maglev::sweep {

/// A bad sweep file or argument (what() names the file and the key).
struct SweepError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// One varied key and its values, as TOML-literal text (`4000`, `"robustpi"`, `"a.toml"`).
struct Axis {
  std::string key;                  ///< dotted scenario key, or "scenario" (a base file)
  std::vector<std::string> values;  ///< TOML literal of each value
};

/// The parsed sweep file.
struct SweepSpec {
  std::string file;                 ///< the sweep file's path
  std::string name;                 ///< sweep name (default: file stem)
  std::string base;                 ///< base scenario path (resolved against the sweep file)
  std::string mode = "grid";        ///< grid (cartesian product) | zip (element-wise)
  std::vector<Axis> axes;           ///< in file order
  std::vector<std::string> sets;    ///< fixed overrides applied to every run ("KEY=VALUE")
  bool keep_runs = false;           ///< write a per-run folder (timeseries.csv, metrics.json)
  /// Some run is on the elastic guideway (the base or a varied scenario has guideway.type =
  /// "spans", or a guideway key is varied): results.csv gets guidewayMetricColumns() too.
  bool guideway = false;
};

/// One run of a sweep: its index in the full sweep, its stable id, and its parameter values.
struct RunSpec {
  std::int64_t index = 0;
  std::string id;                                      ///< 16 hex digits, FNV-1a of the params
  std::vector<std::pair<std::string, std::string>> params;  ///< (key, TOML literal), axis order
};

/// Reads and checks a sweep file (keys exist, values type-check on the base scenario).
SweepSpec loadSweep(const std::string& path);

/// Every run of the sweep in a fixed order (grid: the last axis varies fastest).
std::vector<RunSpec> expandRuns(const SweepSpec& spec);

/// The scenario of one run: base (or the run's "scenario" file) + fixed sets + the run's params.
Scenario scenarioOf(const SweepSpec& spec, const RunSpec& run);

/// Parses "K/N" (1 <= K <= N); throws SweepError.
std::pair<int, int> parseShard(const std::string& text);

/// The metrics columns of results.csv, in order.
const std::vector<std::string>& metricColumns();
/// The elastic guideway's columns after them in a sweep with `guideway` (docs/sweeps.md):
/// metrics.json's guideway.daf, max_midspan_mm, static_midspan_mm, peak_midspan_accel.
const std::vector<std::string>& guidewayMetricColumns();

struct SweepOptions {
  std::string out_dir;
  int jobs = 0;          ///< 0 = the machine's cores
  int shard_k = 1, shard_n = 1;
  bool quiet = false;
  const std::atomic<bool>* stop = nullptr;
};

/// Summary of a sweep invocation.
struct SweepResult {
  std::int64_t total = 0;     ///< runs in this shard
  std::int64_t skipped = 0;   ///< already in the journal (resumed)
  std::int64_t ran = 0;
  std::int64_t failed = 0;    ///< status other than ok (recorded, not fatal)
  bool interrupted = false;
  double wall_time = 0.0;
};

/// Runs (the shard of) a sweep: appends one journal line per finished run, then writes
/// results.csv sorted by run index and sweep.json (the manifest) atomically.
SweepResult runSweep(const SweepSpec& spec, const SweepOptions& opt);

/// A results table: header and rows of text cells.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

/// Reads a results.csv written by runSweep (quoted cells allowed).
Table readResults(const std::string& path);

/// Combines shard folders into `out_dir`: checks every shard's manifest belongs to the same
/// sweep, that every run index appears exactly once, writes the merged results.csv and
/// sweep.json. Throws SweepError naming what is missing or duplicated.
void mergeShards(const std::vector<std::string>& dirs, const std::string& out_dir);

/// Mean, standard deviation and 5/50/95 % percentiles of every metric per group of `by` keys.
nlohmann::json summarize(const Table& results, const std::vector<std::string>& by);

/// The summary as a fixed-width text table.
std::string summaryText(const nlohmann::json& summary);

}  // namespace maglev::sweep
