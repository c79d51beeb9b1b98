#pragma once
// Progress output for long commands: a bar on a terminal, a line every 10 % otherwise (logs, CI).
#include <unistd.h>
#include <cstdio>
#include <string>

namespace retrace::cli {

class ProgressBar {
 public:
  explicit ProgressBar(std::string label)
      : label_(std::move(label)), tty_(isatty(fileno(stderr))) {}
  ~ProgressBar() { finish(); }
  /// Off for the whole program (`-q`): progress is neither an error nor a result.
  static bool& enabled() {
    static bool on = true;
    return on;
  }
  void update(double fraction, const std::string& status = {}) {
    if (!enabled()) return;
    fraction = fraction < 0 ? 0 : (fraction > 1 ? 1 : fraction);
    const int pct = static_cast<int>(fraction * 100);
    if (tty_) {
      const int filled = static_cast<int>(fraction * 30);
      std::fprintf(stderr, "\r%s [%s%s] %3d%% %s   ", label_.c_str(),
                   std::string(filled, '#').c_str(), std::string(30 - filled, '.').c_str(), pct,
                   status.c_str());
      std::fflush(stderr);
      open_ = true;
    } else if (pct / 10 > last_decile_) {
      last_decile_ = pct / 10;
      std::fprintf(stderr, "%s: %d%% %s\n", label_.c_str(), pct, status.c_str());
    }
  }
  void finish() {
    if (open_) std::fprintf(stderr, "\n");
    open_ = false;
  }

 private:
  std::string label_;
  bool tty_;
  bool open_ = false;
  int last_decile_ = -1;
};

}  // namespace retrace::cli
