#pragma once
/// One scenario run end to end: build the force law, track, plant and controllers from the
/// scenario, simulate, and produce the time series and the metrics report (metrics.json).

#include <atomic>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/control/custom.h"
#include "maglev/io/scenario.h"
#include "maglev/sim/simulation.h"

namespace maglev::sim {

/// A requested output column that does not exist (names the key and suggests a column).
struct ColumnError : std::invalid_argument {
  /// what() is "key 'output.columns': " + detail.
  explicit ColumnError(const std::string& what_is_wrong)
      : std::invalid_argument("key 'output.columns': " + what_is_wrong), detail(what_is_wrong) {}
  std::string detail;  ///< the message without the key
};

/// The run was stopped (RunOptions::stop) during its setup, before its first step: nothing was
/// simulated or written.
struct SetupInterrupted : std::runtime_error {
  SetupInterrupted()
      : std::runtime_error("interrupted during the run's setup (making the random track profile); "
                           "nothing simulated or written") {}
};

struct RunOptions {
  std::string out_dir;        ///< write timeseries.csv and metrics.json here ("" = no files)
  bool keep_series = false;   ///< keep the recorded columns in memory (RunResult::series)
  const std::atomic<bool>* stop = nullptr;  ///< polled: set to interrupt the run
  std::atomic<double>* progress = nullptr;  ///< receives the simulated time while running
  /// Optional user controllers (control/custom.h): called once per unit u (0-based, the plant's
  /// unit order) before the run; a non-empty law replaces the scenario's controller on that unit,
  /// and metrics.controller.custom_units lists those units. Unset or all empty: built-in only.
  std::function<control::ControlLaw(int unit)> custom_controller;
  /// Run in the chain loop (sim/chain.h) even when every Part II model is off (tests: with every
  /// component ideal it gives the bits of the loop of sim/simulation.h).
  bool force_chain = false;
};

struct RunResult {
  RunStatus status = RunStatus::ok;
  nlohmann::json report;              ///< the content of metrics.json
  std::vector<std::string> columns;   ///< recorded column names (t first)
  std::vector<std::vector<double>> series;  ///< per column, when keep_series
  double wall_time = 0.0;             ///< [s]
};

/// Runs the scenario. Throws ColumnError / std::invalid_argument for bad setups before any
/// file is created, SetupInterrupted when stopped before the first step, io::IoError when an
/// output cannot be written; timeseries.csv and metrics.json are written under temporary names
/// and committed together, metrics.json last (io::commitTogether).
RunResult runScenario(const Scenario& sc, const RunOptions& opt);

/// The columns a scenario would record (t first), resolved from output.columns.
std::vector<std::string> resolveColumns(const Scenario& sc);

/// Every column a scenario's plant and controller can record (t first).
std::vector<std::string> availableColumns(const Scenario& sc);

/// The resolved filter gain beta1 of RobustPI for this scenario (design rule when 0).
double resolvedBeta1(const Scenario& sc);

/// "ok" | "diverged" | "interrupted".
const char* statusName(RunStatus s);

}  // namespace maglev::sim
