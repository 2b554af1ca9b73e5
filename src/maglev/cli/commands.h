#pragma once
/// The CLI's commands as functions (main.cc only parses arguments), so tests can call them.

#include <atomic>
#include <functional>
#include <optional>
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
struct DesignArgs {
  std::string scenario;
  std::vector<std::string> sets;
};
struct ReproduceArgs {
  std::string out = "out/reproduce", scenarios;
  int jobs = 0;
  std::vector<std::string> sets;
  bool quiet = false;
  bool no_figures = false;  ///< skip DIR/figures/ and DIR/report.html
};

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
/// standstill: the elastic guideway's standstill self-excitation study (cmd_standstill.cc).
void addStandstillCommand(CLI::App& app, CommandRegistry& reg);
/// robustness: the two controllers under the real levitation chain (robustness.cc).
void addRobustnessCommand(CLI::App& app, CommandRegistry& reg);

int cmdRun(const RunArgs& a, const std::atomic<bool>* stop);
int cmdSperling(const SperlingArgs& a);
int cmdKeys(const KeysArgs& a);
int cmdDesign(const DesignArgs& a);
int cmdReproduce(const ReproduceArgs& a, const std::atomic<bool>* stop);

}  // namespace maglev::cli
