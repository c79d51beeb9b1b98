#pragma once
// Rate-limited warnings, apart from log.hpp so that a class holding them needs no spdlog.
#include <string>
#include <utility>

namespace retrace {

/// Warnings of one kind rate-limited: the first `limit` are logged (retrace::log(), level warn),
/// the rest only counted, and summary() logs how many were not shown ("... and 1995 more
/// unreadable images").
class LimitedWarnings {
 public:
  explicit LimitedWarnings(std::string what, int limit = 10)
      : what_(std::move(what)), limit_(limit) {}
  void warn(const std::string& message);
  int count() const { return count_; }
  void summary() const;

 private:
  std::string what_;
  int limit_;
  int count_ = 0;
};

}  // namespace retrace
