#pragma once
/// Figures of runs and of the model (docs/figures.md). The numbers are computed here, in C++,
/// from the run folders and the model's own functions (force law, eddy factor, random profile,
/// amplitude spectrum, Sperling weighting) and written as CSV files; `scripts/maglev_plot.py`
/// (matplotlib) only draws them. The simulation never needs Python: only rendering does.

#include <cstddef>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/scenario.h"

namespace maglev::report {

/// A run folder or argument that cannot be used (missing or malformed timeseries.csv or
/// metrics.json, a missing column): bad input, exit status 2.
struct PlotInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Rendering cannot happen or failed (no Python with matplotlib, no plot script, the script
/// failed, an output file cannot be written): exit status 1. what() says what to install.
struct PlotSetupError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The renderer: a Python interpreter that imports matplotlib and numpy, and the script.
struct Renderer {
  std::string python;  ///< interpreter path or name
  std::string script;  ///< path of scripts/maglev_plot.py
};

/// Finds the renderer. Python: $MAGLEV_PYTHON alone when it is set (an explicit choice is not
/// replaced by another interpreter), else /usr/bin/python3, else `python3` on PATH; the first
/// that can `import matplotlib, numpy`. Script: $MAGLEV_PLOT_SCRIPT, else
/// MAGLEV_SOURCE_DIR/scripts/maglev_plot.py, else scripts/maglev_plot.py in the current folder.
/// Throws PlotSetupError naming every candidate tried, why it failed, and how to install.
Renderer findRenderer();

/// Runs argv[0] (searched on PATH) with `argv`, its standard output inherited, its standard
/// error collected in `err_text` (if not null). Returns the exit status (127: not started).
int runProcess(const std::vector<std::string>& argv, std::string* err_text);

/// The resolved scenario of a run, rebuilt from its metrics.json "scenario" object.
Scenario scenarioFromJson(const nlohmann::json& scenario);

/// One line naming a case for titles: "straight track, 3 mm / 23 m sine, 40 m/s (144 km/h),
/// vehicle, saturation+eddy".
std::string describeCase(const Scenario& sc);

/// The case name of a run folder: its name without a `_pidsat` / `_robustpi` suffix.
std::string caseStem(const std::string& run_dir);

/// Runs of at most this many rows are drawn from every row (the figures read timeseries.csv);
/// longer ones from a min/max envelope (report/envelope.h) of kDrawBuckets to 2 kDrawBuckets
/// buckets written to the data folder, so that neither preparing nor drawing holds the series.
inline constexpr std::size_t kDrawWholeRows = std::size_t{1} << 16;
inline constexpr std::size_t kDrawBuckets = 2048;
/// The spectrum of a window of more than metrics::kSperlingBandAbove rows is kept up to this
/// frequency [Hz] (the figure's axis ends there) and computed by the banded transform.
inline constexpr double kSpectrumLongUpTo = 100.0;

/// Prepares one overlay set (one figure of each kind, every run of `run_dirs` drawn in it):
/// reads each run, writes its derived data (spectrum of the ride acceleration with the Sperling
/// weighting and the accumulated W; the vertical-curve geometry under the units and at the body
/// centre; for long runs the envelope drawn) to `data_dir`, and returns the job for the script.
/// Each timeseries.csv is read once, streamed (io::streamCsv), not held. `name` prefixes the files.
/// Throws PlotInputError.
nlohmann::json prepareRunSet(const std::vector<std::string>& run_dirs, const std::string& name,
                             const std::string& data_dir);

/// True for a sweep folder whose results.csv has the elastic guideway's columns (daf, ...) and a
/// track.speed axis: `maglev plot` draws prepareSpeedSweepFigures' figure for it as well.
bool isGuidewaySpeedSweep(const std::string& dir);

/// The job of a guideway speed sweep's figure (DAF, largest midspan deflection, gap error and W
/// against speed, per controller) from its results.csv; `sc` gives the vehicle and girder
/// (the marked resonance speeds). Throws PlotInputError for a sweep without the guideway's
/// columns or without a track.speed axis.
nlohmann::json prepareSpeedSweepFigures(const std::string& dir, const std::string& name, const Scenario& sc);

/// Prepares the model figures from the force, eddy and irregularity parameters of `sc`:
/// force against current at several gaps for each force model, the eddy factor against speed,
/// a random profile with its PSD estimate against the target PSD. Writes CSV to `data_dir`.
nlohmann::json prepareModelFigures(const Scenario& sc, const std::string& data_dir);

/// The figure job of a `maglev design --out DIR` folder (DIR/linear_job.json, whose file names
/// are relative to DIR): pole map, track-wave Bode, loop Bode and Nyquist. Throws PlotInputError.
nlohmann::json prepareLinearFigures(const std::string& design_dir);

/// True when `dir` holds a design folder's linear_job.json.
bool isDesignFolder(const std::string& dir);

/// One rendered figure (an entry of manifest.json).
struct Figure {
  std::string file;   ///< file name inside the output folder
  std::string set;    ///< the overlay set or "model"
  std::string kind;   ///< overview, gap_error, ..., force_map, eddy_factor, random_profile
  std::string title;  ///< what the figure shows
  std::string caption;  ///< one sentence for readers (used by report.html)
};

struct RenderOptions {
  std::string out_dir;           ///< figures and manifest.json go here
  std::string format = "png";    ///< png | svg | pdf
  int jobs = 1;                  ///< parallel rendering processes
  /// Called after each figure: (done, total, file name). May be empty.
  std::function<void(int, int, const std::string&)> progress;
};

/// Whether `dir` is a sweep output folder (sweep.json and results.csv, docs/sweeps.md).
bool isSweepDir(const std::string& dir);

/// The job of a sweep's figures (`maglev plot SWEEP_DIR`): `metric` (a results.csv column)
/// against the key `x` (default: the first varied key), one line per value of `series`
/// (default: the second varied key, if any; "-" for none), and, with two keys, a heat map of
/// the metric over them; every point the mean over the runs that share its values
/// (sweep::pivot). Throws PlotInputError for an unknown column (with a suggestion) or a sweep
/// without varied keys.
nlohmann::json prepareSweepFigures(const std::string& sweep_dir, const std::string& metric,
                                   const std::string& x, const std::string& series);

/// Renders `jobs` (from prepareRunSet / prepareModelFigures) with the script, writes
/// out_dir/manifest.json (the script's, with per-figure pixel statistics) and returns the
/// figures in order. Throws PlotSetupError.
std::vector<Figure> renderFigures(const Renderer& r, const std::vector<nlohmann::json>& jobs,
                                  const RenderOptions& opt);

}  // namespace maglev::report
