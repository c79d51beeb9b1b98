#pragma once
// The one logging facade of the library. The library logs through `retrace::log()` and stays quiet
// by default (level warn); applications configure the level and sinks once, in main.
#include <spdlog/spdlog.h>

#include <memory>
#include <string>

namespace retrace {

/// The library's logger ("retrace"). Created on first use with a stderr sink at level warn.
spdlog::logger& log();

/// Replace the library's logger (for applications that want their own sinks).
void set_logger(std::shared_ptr<spdlog::logger> logger);

/// Warnings of one kind rate-limited: the first `limit` are logged, the rest only counted, and
/// summary() logs how many were not shown ("... and 1995 more unreadable images").
class LimitedWarnings {
 public:
  explicit LimitedWarnings(std::string what, int limit = 10)
      : what_(std::move(what)), limit_(limit) {}
  void warn(const std::string& message) {
    if (count_++ < limit_)
      log().warn("{}", message);
    else if (count_ == limit_ + 1)
      log().warn("further {} are counted, not logged", what_);
  }
  int count() const { return count_; }
  void summary() const {
    if (count_ > limit_) log().warn("... and {} more {} (not logged)", count_ - limit_, what_);
  }

 private:
  std::string what_;
  int limit_;
  int count_ = 0;
};

}  // namespace retrace
