#pragma once
/// The CLI's commands as functions (main.cc only parses arguments), so tests can call them.

#include <atomic>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace CLI {
class App;
}

namespace maglev::cli {

/// Exit statuses (docs/cli.md).
constexpr int kExitOk = 0;
constexpr int kExitError = 1;          ///< I/O or internal error
constexpr int kExitBadInput = 2;       ///< bad scenario, key, value, file or argument
constexpr int kExitDiverged = 3;       ///< the run diverged (non-finite state); results kept
constexpr int kExitInterrupted = 4;    ///< SIGINT/SIGTERM; complete files up to that time
constexpr int kExitRunFailed = 5;      ///< completed, but a contact inside the metrics window

struct RunArgs {
  std::string scenario, out;
  std::vector<std::string> sets;
  bool quiet = false;
};
struct SperlingArgs {
  std::string file, column, method = "single_fft";
  std::optional<double> from, to;
  bool json = false;
};
struct KeysArgs {
  bool markdown = false, toml = false;
};
struct ReproduceArgs {
  std::string out = "out/reproduce", scenarios;
  int jobs = 0;
  std::vector<std::string> sets;
  bool quiet = false;
  bool no_figures = false;  ///< skip DIR/figures/ and DIR/report.html
};

/// One column of a time-series file in a window of t, as `sperling` and `comfort` rate it.
struct ColumnWindow {
  std::vector<double> t, x;  ///< the rows in [from, to]
  double fs = 0.0;           ///< sample rate from t (uniform, strictly increasing)
};

/// Thrown by readColumnWindow when a termination signal arrives while the file is read.
struct Stopped {};

/// Streams `file` (CSV, or timeseries.h5), keeping only t and `column` (16 bytes a row), checks
/// it against the metrics.json beside it when it is the run's recorded series
/// (io::checkSeriesBesideMetrics), and keeps the rows with t in [from - 1e-12, to + 1e-12].
/// Throws io::InputError (fewer than 4 rows in the window, a pair that does not match),
/// io::CsvError, std::invalid_argument (no such column, a t that is not uniform), Stopped.
ColumnWindow readColumnWindow(const std::string& file, const std::string& column, std::optional<double> from,
                              std::optional<double> to);

/// Subcommands and what to run when one is parsed. A command defined in its own file provides
/// `void addXxxCommand(CLI::App& app, CommandRegistry& reg)`, called from main.cc.
struct CommandRegistry {
  std::vector<std::pair<CLI::App*, std::function<int()>>> commands;
  const std::atomic<bool>* stop = nullptr;  ///< set on SIGINT/SIGTERM
  void add(CLI::App* cmd, std::function<int()> action) {
    commands.emplace_back(cmd, std::move(action));
  }
};

/// sweep, merge, summarize (cmd_sweep.cc).
void addSweepCommands(CLI::App& app, CommandRegistry& reg);
/// plot: figures of run folders and of the model (plot.cc).
void addPlotCommand(CLI::App& app, CommandRegistry& reg);
/// linearize, design: the linear analysis (cmd_analysis.cc).
void addAnalysisCommands(CLI::App& app, CommandRegistry& reg);
/// tune: controller tuning with NLopt (cmd_tune.cc).
void addTuneCommand(CLI::App& app, CommandRegistry& reg);
/// standstill: the elastic guideway's standstill self-excitation study (cmd_standstill.cc).
void addStandstillCommand(CLI::App& app, CommandRegistry& reg);
/// comfort: ISO 2631 / EN 12299 figures of a CSV column (cmd_comfort.cc).
void addComfortCommand(CLI::App& app, CommandRegistry& reg);
/// export: a run's time series as .mat, HDF5 or CSV (cmd_export.cc).
void addExportCommand(CLI::App& app, CommandRegistry& reg);
/// robustness: the two controllers under the real levitation chain (robustness.cc).
void addRobustnessCommand(CLI::App& app, CommandRegistry& reg);

int cmdRun(const RunArgs& a, const std::atomic<bool>* stop);
int cmdSperling(const SperlingArgs& a);
int cmdKeys(const KeysArgs& a);
int cmdReproduce(const ReproduceArgs& a, const std::atomic<bool>* stop);

}  // namespace maglev::cli
