// Helpers shared by the unit tests: temporary directories, whole-file reads and running shell
// commands (the `maglev` binary in particular) with their output captured. Header-only; include
// as "support/test_support.h".

#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <ios>
#include <source_location>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace maglev::test {

/// A fresh directory under the system temp dir, removed (with everything in it) by the destructor.
/// Its name is a prefix, the process id, a time stamp and a counter, so that concurrent test
/// processes never share one.
class TempDir {
 public:
  /// Named after the source file that creates it: maglev_<file stem>_<pid>_<stamp>_<n>, e.g.
  /// maglev_cli_test_... for tests/cli/cli_test.cc.
  /// (Compilers without std::source_location, such as clang 14 with libstdc++ 12, get the prefix
  /// maglev_test_.)
#if defined(__cpp_lib_source_location)
  explicit TempDir(std::source_location where = std::source_location::current())
      : TempDir("maglev_" + std::filesystem::path(where.file_name()).stem().string() + "_") {}
#else
  TempDir() : TempDir(std::string("maglev_test_")) {}
#endif
  /// Named `prefix`<pid>_<stamp>_<n>.
  explicit TempDir(const std::string& prefix) {
    static std::atomic<int> counter{0};
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = std::filesystem::temp_directory_path() /
            (prefix + std::to_string(::getpid()) + "_" + std::to_string(stamp) + "_" +
             std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }

  /// Writes `text` to `name` inside the directory; returns the full path.
  std::string write(const std::string& name, const std::string& text) const {
    const std::filesystem::path file = path_ / name;
    std::ofstream(file, std::ios::binary) << text;
    return file.string();
  }

  /// Names of the entries in the directory, sorted.
  std::vector<std::string> entries() const {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(path_)) {
      out.push_back(e.path().filename().string());
    }
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  std::filesystem::path path_;
};

/// `s` single-quoted for the POSIX shell (an embedded ' becomes '\'').
inline std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// The whole content of the file `p` (empty if it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Exit status (-1 if the command did not exit normally) and captured stdout and stderr.
struct CmdResult {
  int status = -1;
  std::string out, err;
};

/// Runs the shell command line `command` in the working directory `cwd` with stdout redirected to
/// the file `out` and stderr to the file `err`; returns the exit status and the two files' text.
/// The files are left in place.
inline CmdResult runCommand(const std::string& command, const std::filesystem::path& cwd,
                            const std::filesystem::path& out, const std::filesystem::path& err) {
  const std::string cmd = "cd " + quote(cwd.string()) + " && " + command + " >" +
                          quote(out.string()) + " 2>" + quote(err.string());
  const int raw = std::system(cmd.c_str());
  CmdResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

#ifdef MAGLEV_BINARY
/// The shell command line `maglev ARGS`: the binary under test (MAGLEV_BINARY), quoted, then
/// `args` as given (already quoted by the caller where needed).
inline std::string maglevCommand(const std::string& args) {
  return quote(MAGLEV_BINARY) + " " + args;
}
#endif

/// A child process started by spawn(), with the files its stdout and stderr go to.
struct Child {
  pid_t pid = -1;
  std::filesystem::path out, err;
};

/// How spawn() starts a child.
struct SpawnOptions {
  std::filesystem::path cwd = ".";
  std::filesystem::path out, err;  ///< stdout and stderr files (created, truncated)
  long long file_size_limit = -1;  ///< RLIMIT_FSIZE in bytes for the child (-1: unchanged)
};

/// Starts `argv` (argv[0] the program) with fork/exec, so that a signal goes to it alone and its
/// exit status is its own; the child has default signal dispositions (SIGXFSZ included).
inline Child spawn(const std::vector<std::string>& argv_in, const SpawnOptions& o) {
  Child c;
  c.out = o.out;
  c.err = o.err;
  std::vector<std::string> argv_s = argv_in;
  c.pid = ::fork();
  if (c.pid == 0) {
    ::signal(SIGXFSZ, SIG_DFL);
    ::signal(SIGPIPE, SIG_DFL);
    if (::chdir(o.cwd.c_str()) != 0) ::_exit(126);
    const int fo = ::open(o.out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int fe = ::open(o.err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fo < 0 || fe < 0) ::_exit(126);
    ::dup2(fo, 1);
    ::dup2(fe, 2);
    if (o.file_size_limit >= 0) {
      const rlimit lim{static_cast<rlim_t>(o.file_size_limit), static_cast<rlim_t>(o.file_size_limit)};
      if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(125);
    }
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return c;
}

#ifdef MAGLEV_BINARY
/// Starts `maglev ARGS` (MAGLEV_BINARY) in `cwd`, stdout and stderr to logs/stdout.txt and
/// logs/stderr.txt.
inline Child startMaglev(const std::vector<std::string>& args, const std::filesystem::path& cwd,
                         const std::filesystem::path& logs) {
  std::vector<std::string> argv = {MAGLEV_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  SpawnOptions o;
  o.cwd = cwd;
  o.out = logs / "stdout.txt";
  o.err = logs / "stderr.txt";
  return spawn(argv, o);
}
#endif

/// Waits for the child up to `timeout`; returns its raw wait status, or -1 on timeout (the child
/// is then killed).
inline int waitFor(pid_t pid, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return -1;
}

/// Waits until process `pid` has a handler installed for `sig` (the SigCgt mask of
/// /proc/PID/status), up to `timeout`: a signal sent earlier would meet the default action, the
/// more so under the sanitizers' slow start.
inline bool waitForHandler(pid_t pid, int sig, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    std::ifstream status("/proc/" + std::to_string(pid) + "/status");
    for (std::string line; std::getline(status, line);) {
      if (line.rfind("SigCgt:", 0) != 0) continue;
      const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
      if (mask >> (sig - 1) & 1ULL) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

/// Waits until a file whose name starts with `prefix` exists somewhere below `dir`, up to
/// `timeout`.
inline bool waitForFile(const std::filesystem::path& dir, const std::string& prefix,
                        std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    std::error_code ec;
    if (std::filesystem::exists(dir, ec)) {
      for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
           !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
        if (it->path().filename().string().rfind(prefix, 0) == 0) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

/// The files below `dir` with ".tmp." in their name (unfinished atomic writes).
inline std::vector<std::string> tempFiles(const std::filesystem::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!std::filesystem::exists(dir, ec)) return out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) out.push_back(e.path().string());
  return out;
}

}  // namespace maglev::test
