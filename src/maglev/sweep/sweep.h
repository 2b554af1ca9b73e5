#pragma once
/// Parameter sweeps and Monte Carlo runs (issue 8): a sweep file names a base scenario and the
/// keys to vary; every run gets a stable id from its resolved scenario (what determines its
/// results, not file paths), unique within the sweep; results stream to a journal so a killed
/// sweep resumes without losing or duplicating a row; shards split a sweep across machines.

#include <atomic>
#include <cstdint>
#include <map>
#include <optional>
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

/// A base scenario of the sweep (the `base` file, or a value of the `scenario` axis), read once
/// when the sweep is loaded, with the fixed `set` overrides applied: every run starts from this
/// content, so a file edited while the sweep runs changes nothing.
struct BaseScenario {
  std::string path;     ///< as resolved against the sweep file
  Scenario scenario;    ///< the file with the sweep's fixed `set` applied, validated
  std::string hash;     ///< 16 hex digits of its resolved content (FNV-1a 64 of its JSON)
};

/// One run of a sweep: its index in the full sweep, its stable id, and its parameter values.
struct RunSpec {
  std::int64_t index = 0;
  std::string id;  ///< 16 hex digits: FNV-1a 64 of the run's resolved scenario (scenarioToJson)
  std::vector<std::pair<std::string, std::string>> params;  ///< (key, TOML literal), axis order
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
  std::vector<BaseScenario> bases;  ///< `base` and the `scenario` axis' files, read by loadSweep
  std::vector<RunSpec> runs;        ///< every run (expandRuns), filled by loadSweep
};

/// At most this many runs in a sweep (the grid's size is checked without overflow).
inline constexpr std::int64_t kMaxRuns = 10000000;

/// Reads and checks a sweep file: keys exist; every base scenario is read (a regular file);
/// every run's scenario is resolved and passes the type, range and cross-field checks and the
/// column check before anything runs; no two runs resolve to the same scenario (a repeated value
/// would give two runs one id and one folder). Throws SweepError / ConfigError (exit status 2).
SweepSpec loadSweep(const std::string& path);

/// Every run of the sweep in a fixed order (grid: the last axis varies fastest), ids included;
/// the spec's `bases` must be loaded. Throws SweepError for a bad run or two equal runs.
std::vector<RunSpec> expandRuns(const SweepSpec& spec);

/// The parameters of run `index` (grid: mixed-radix digits, the last axis fastest; zip: the
/// index-th value of every axis), without resolving anything.
std::vector<std::pair<std::string, std::string>> paramsAt(const SweepSpec& spec, std::int64_t index);

/// The number of runs of the spec's axes (grid: the product; zip: the common length); throws
/// SweepError above kMaxRuns (no overflow).
std::int64_t runCount(const SweepSpec& spec);

/// The scenario of one run: its base (spec.bases, or the run's "scenario" value) + the run's
/// params, validated.
Scenario scenarioOf(const SweepSpec& spec, const RunSpec& run);

/// The run's parameter values for people: "kp=4000, speed=20.0" (each key's last dotted part; a
/// "scenario" value by its file stem).
std::string runLabel(const RunSpec& run);
/// Its folder under runs/ with keep_runs: the label made a file name ("kp=4000_speed=20.0",
/// at most 96 characters), then "_" and the id, which keeps it unique.
std::string runFolder(const RunSpec& run);
/// runs/<folder>/sweep_run.json: {"index", "id", "label", "params": {key: value}}.
nlohmann::json runInfo(const RunSpec& run);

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
  std::int64_t unwritten = 0; ///< runs whose files could not be written: not recorded, rerun on resume
  std::string first_write_error;  ///< the first of those errors (file and reason)
  bool interrupted = false;
  bool complete = false;      ///< every run of the shard is recorded
  double wall_time = 0.0;
};

/// Runs (the shard of) a sweep: appends one journal line per finished run, then writes
/// results.csv sorted by run index and sweep.json (the manifest) as one set (io::commitTogether,
/// sweep.json last, with results.csv's size and digest). A run whose files cannot be written
/// (a full disk) is not recorded: it runs again on resume. Throws SweepError for an --out that
/// holds another sweep, another shard, or a run whose id no longer matches (an edited base), or
/// that another sweep is writing; io::IoError when the journal or the results cannot be written.
SweepResult runSweep(const SweepSpec& spec, const SweepOptions& opt);

/// A results table: header and rows of text cells.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

/// Reads a results.csv written by runSweep (quoted cells allowed), strictly: a regular file; a
/// header that begins index, id, status, error and names every metric column; every row of as
/// many cells, an integer index, and each metric cell empty or a finite number. Throws
/// SweepError "FILE:LINE: what" naming the cell.
Table readResults(const std::string& path);

/// Reads DIR/results.csv and checks it against DIR/sweep.json when that exists (the size and
/// digest sweep.json records): a pair from two different commits is refused.
Table readResultsDir(const std::string& dir);

/// Combines shard folders into `out_dir`: checks every shard's manifest belongs to the same
/// sweep (spec hash, and the spec's own run count against total_runs), each results.csv against
/// its sweep.json, every row's index inside the sweep and in its shard, its parameters those of
/// its index, every run index exactly once, and the ids against the sweep's ids digest; writes
/// the merged results.csv and sweep.json. Throws SweepError naming the file and what is wrong.
void mergeShards(const std::vector<std::string>& dirs, const std::string& out_dir);

/// A results cell as JSON: a number when the whole cell reads as one (an integer when its text is
/// an integer), else the text; an empty cell is null.
nlohmann::json cellValue(const std::string& cell);

/// Cell order: numerically when both cells are numbers (numbers before text), else as text.
bool cellLess(const std::string& a, const std::string& b);

/// The index of column `name` in a results header; throws SweepError "OPTION 'name': no such
/// column; did you mean 'X'? (columns: ...)" (a column whose last dotted part is `name`, else
/// one a few edits away).
std::size_t resultColumn(const Table& results, const std::string& name, const std::string& option);

/// Mean, standard deviation and 5/50/95 % percentiles of every metric per group of `by` keys;
/// groups in cellLess order of their keys, whose values are numbers in the JSON where the cells
/// are numbers.
nlohmann::json summarize(const Table& results, const std::vector<std::string>& by);

/// A metric over two keys: the mean (and sample standard deviation, count) of `metric` over the
/// runs of each (row value, column value) cell, values in cellLess order. `col` empty: one column.
struct Pivot {
  std::string row_key, col_key, metric;
  std::vector<std::string> rows, cols;                ///< the values, sorted
  std::vector<std::vector<std::optional<double>>> mean, sd;  ///< [row][col]; empty cell: nullopt
  std::vector<std::vector<std::int64_t>> n;           ///< runs with a number in each cell
};
Pivot pivot(const Table& results, const std::string& row, const std::string& col, const std::string& metric);
/// {"row", "col", "metric", "rows": [...], "cols": [...], "mean": [[...]], "std": [[...]],
/// "n": [[...]]}: values as cellValue, missing cells null.
nlohmann::json pivotJson(const Pivot& p);
/// The pivot as a fixed-width text table (rows down, columns across).
std::string pivotText(const Pivot& p);

/// The summary as a fixed-width text table.
std::string summaryText(const nlohmann::json& summary);

}  // namespace maglev::sweep
