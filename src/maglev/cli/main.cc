/// The `maglev` command line: run, sperling, keys, reproduce, and the commands of commands.h.

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "maglev/cli/commands.h"
#include "maglev/cli/process.h"

int main(int argc, char** argv) {
  using namespace maglev::cli;
  CLI::App app{"maglev: levitation control of EMS maglev vehicles (single point and 23-DOF vehicle)",
               "maglev"};
  app.set_version_flag("--version", std::string("maglev ") + MAGLEV_VERSION);
  app.require_subcommand(1);

  RunArgs run;
  auto* c_run = app.add_subcommand("run", "Simulate one scenario file: writes DIR/timeseries.csv and DIR/metrics.json");
  c_run->add_option("scenario", run.scenario, "Scenario file (TOML)")->required();
  c_run->add_option("--out", run.out, "Output folder (default: out/<scenario file stem>)");
  c_run->add_option("--set", run.sets, "Override a key: --set controller.pidsat.kp=4000 (repeatable)")
      ->allow_extra_args(false)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c_run->add_flag("--quiet", run.quiet, "Print nothing but errors");

  SperlingArgs sp;
  auto* c_sp = app.add_subcommand("sperling", "Sperling ride index W of one column of a CSV file (sample rate from the t column)");
  c_sp->add_option("file", sp.file, "CSV file with a header row and a t column")->required();
  c_sp->add_option("--column", sp.column, "Column of acceleration [m/s^2]")->required();
  c_sp->add_option("--from", sp.from, "Use rows with t >= FROM [s]");
  c_sp->add_option("--to", sp.to, "Use rows with t <= TO [s]");
  c_sp->add_option("--method", sp.method, "single_fft (default, as metrics.json) or segmented (GB/T 5599, 5-s Hann windows)")
      ->check(CLI::IsMember({"single_fft", "segmented"}));
  c_sp->add_flag("--json", sp.json, "Print a JSON object instead of text");

  KeysArgs keys;
  auto* c_keys = app.add_subcommand("keys", "List every scenario key with its default, unit and valid range");
  c_keys->add_flag("--markdown", keys.markdown, "Print the Markdown table used in docs/formats.md");
  c_keys->add_flag("--toml", keys.toml, "Print a complete scenario file with every default");

  ReproduceArgs rep;
  auto* c_rep = app.add_subcommand("reproduce", "Run the paper's eight Table 4 cases and compare with the paper");
  c_rep->add_option("--out", rep.out, "Output folder (default: out/reproduce)");
  c_rep->add_option("--jobs", rep.jobs, "Parallel runs (default: the machine's cores)")->check(CLI::Range(1, 256));
  c_rep->add_option("--scenarios", rep.scenarios, "Folder of the eight scenario files (default: scenarios/paper beside the executable's source tree)");
  c_rep->add_option("--set", rep.sets, "Override a key in every case (repeatable)")->allow_extra_args(false)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c_rep->add_flag("--quiet", rep.quiet, "Print nothing but errors");
  c_rep->add_flag("--no-figures", rep.no_figures, "Skip DIR/figures/ and DIR/report.html (no Python needed)");

  // Commands that live in their own files register themselves here (commands.h).
  CommandRegistry reg;
  reg.stop = stopFlag();
  reg.add(c_run, [&] { return cmdRun(run, reg.stop); });
  reg.add(c_sp, [&] { return cmdSperling(sp); });
  reg.add(c_keys, [&] { return cmdKeys(keys); });
  reg.add(c_rep, [&] { return cmdReproduce(rep, reg.stop); });
  addSweepCommands(app, reg);
  addAnalysisCommands(app, reg);
  addTuneCommand(app, reg);
  addPlotCommand(app, reg);
  addComfortCommand(app, reg);
  addExportCommand(app, reg);
  addRobustnessCommand(app, reg);
  addStandstillCommand(app, reg);

  // Handlers first: a signal while the arguments are parsed is then already handled.
  installSignalHandlers();
  bufferStandardOutput();
  // A first argument that is neither an option nor a command: say so and list the commands
  // (CLI11 would only say that a subcommand is required).
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const auto& [cmd, action] : reg.commands) {
      known = known || cmd->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + cmd->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "maglev: unknown command '%s' (commands: %s; maglev --help lists them)\n",
                   argv[1], names.c_str());
      return kExitBadInput;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return finishStandardOutput(argc > 1 ? argv[1] : "", code == 0 ? kExitOk : kExitBadInput);
  }
  for (auto& [cmd, action] : reg.commands)
    if (cmd->parsed()) return finishStandardOutput(cmd->get_name(), action());
  return kExitBadInput;
}
