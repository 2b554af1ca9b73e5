#pragma once
/// The process around a command: the one place that handles signals and the one place that
/// checks standard output at exit (docs/cli.md, "Signals" and "Exit statuses").

#include <atomic>
#include <string>

namespace maglev::cli {

/// Installs the signal handlers of `maglev` (SA_RESTART, so that I/O is not cut short):
///  - SIGINT, SIGTERM, SIGHUP, SIGALRM, SIGUSR1, SIGUSR2, SIGPIPE, SIGXCPU, SIGVTALRM and
///    SIGPROF, whose default action would end the process without a word, set the stop flag: the
///    commands that run stop as on SIGTERM (status 4, complete files up to then); a write to a
///    closed pipe then also fails with EPIPE, which the writer reports;
///  - SIGXFSZ is ignored, so that a file-size limit (`ulimit -f`) is a write error (EFBIG) that
///    the writer reports with the file's name (status 1).
void installSignalHandlers();

/// Set by the first of the handled termination signals.
const std::atomic<bool>* stopFlag();

/// The first termination signal received, 0 if none.
int stopSignal();

/// "SIGHUP", "SIGTERM", ... ("signal N" for others).
std::string signalName(int sig);

/// " (SIGHUP)" for the signal that stopped the process, "" if none.
std::string stoppedBy();

/// Gives standard output a 1 MiB buffer when it is not a terminal (before anything is written),
/// so that a write error usually shows at exit, with its reason, rather than mid-output.
void bufferStandardOutput();

/// Flushes standard output (the C++ and C streams). If anything written to it was lost (a full
/// disk, /dev/full, a closed pipe), prints `maglev COMMAND: error: cannot write standard output:
/// REASON` on standard error and returns 1 in place of 0, 3 or 5 (the promised output is not
/// complete); other statuses (2, 4, 1) are kept.
int finishStandardOutput(const std::string& command, int status);

}  // namespace maglev::cli
