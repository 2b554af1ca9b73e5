#include "maglev/cli/process.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>

#include "maglev/cli/commands.h"

namespace maglev::cli {

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};

constexpr int kStopSignals[] = {SIGINT,  SIGTERM, SIGHUP,  SIGALRM,   SIGUSR1,
                                SIGUSR2, SIGPIPE, SIGXCPU, SIGVTALRM, SIGPROF};

extern "C" void onStopSignal(int sig) {
  int none = 0;
  g_signal.compare_exchange_strong(none, sig);
  g_stop.store(true);
}

}  // namespace

void installSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  for (int sig : kStopSignals) sigaction(sig, &sa, nullptr);
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGXFSZ, &ign, nullptr);
}

const std::atomic<bool>* stopFlag() { return &g_stop; }

int stopSignal() { return g_signal.load(); }

std::string signalName(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGHUP: return "SIGHUP";
    case SIGALRM: return "SIGALRM";
    case SIGUSR1: return "SIGUSR1";
    case SIGUSR2: return "SIGUSR2";
    case SIGXCPU: return "SIGXCPU";
    case SIGVTALRM: return "SIGVTALRM";
    case SIGPROF: return "SIGPROF";
    case SIGPIPE: return "SIGPIPE";
    case SIGXFSZ: return "SIGXFSZ";
    default: return "signal " + std::to_string(sig);
  }
}

std::string stoppedBy() {
  const int sig = stopSignal();
  return sig == 0 ? std::string() : " (" + signalName(sig) + ")";
}

void bufferStandardOutput() {
  static char buffer[std::size_t{1} << 20];  // (glibc ignores the size without a buffer of ours)
  if (!::isatty(STDOUT_FILENO)) std::setvbuf(stdout, buffer, _IOFBF, sizeof buffer);
}

int finishStandardOutput(const std::string& command, int status) {
  // The first flush's errno is the reason (std::cout is synchronised with stdout: its flush is
  // stdout's, and a second one finds nothing left to write).
  errno = 0;
  std::cout.flush();
  int err = errno;
  const bool flushed = std::fflush(stdout) == 0;
  if (err == 0) err = errno;
  if (flushed && !std::ferror(stdout) && std::cout.good()) return status;
  std::fprintf(stderr, "maglev %s: error: cannot write standard output: %s\n", command.c_str(),
               err != 0 ? std::strerror(err) : "an earlier write failed (its reason was not kept)");
  return status == kExitOk || status == kExitDiverged || status == kExitRunFailed ? kExitError : status;
}

}  // namespace maglev::cli
