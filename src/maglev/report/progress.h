#pragma once
/// A one-line progress display on standard error, redrawn in place, shown only when standard
/// error is a terminal (quiet in CI, in pipes and in files).

#include <unistd.h>

#include <cstdio>
#include <mutex>
#include <string>

namespace maglev::report {

class StatusLine {
 public:
  /// Enabled when `want` and standard error is a terminal.
  explicit StatusLine(bool want) : enabled_(want && isatty(STDERR_FILENO) == 1) {}
  ~StatusLine() { clear(); }
  StatusLine(const StatusLine&) = delete;
  StatusLine& operator=(const StatusLine&) = delete;

  bool enabled() const { return enabled_; }
  /// Replaces the status line (cut to 100 characters).
  void show(const std::string& text) {
    if (!enabled_) return;
    std::lock_guard<std::mutex> lock(mu_);
    std::fprintf(stderr, "\r\033[K%s", text.substr(0, 100).c_str());
    std::fflush(stderr);
    shown_ = true;
  }
  /// Prints a permanent line (with its own newline) above the status line.
  void print(const std::string& line) {
    std::lock_guard<std::mutex> lock(mu_);
    if (shown_) std::fprintf(stderr, "\r\033[K");
    std::fprintf(stderr, "%s\n", line.c_str());
    shown_ = false;
  }
  /// Erases the status line.
  void clear() {
    std::lock_guard<std::mutex> lock(mu_);
    if (enabled_ && shown_) {
      std::fprintf(stderr, "\r\033[K");
      std::fflush(stderr);
    }
    shown_ = false;
  }

 private:
  bool enabled_;
  bool shown_ = false;
  std::mutex mu_;
};

}  // namespace maglev::report
