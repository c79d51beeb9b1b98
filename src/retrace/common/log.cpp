#include "retrace/common/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>

#include <mutex>

namespace retrace {
namespace {
std::shared_ptr<spdlog::logger>& logger_slot() {
  static std::shared_ptr<spdlog::logger> logger;
  return logger;
}
std::mutex& logger_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

spdlog::logger& log() {
  std::lock_guard lock(logger_mutex());
  auto& slot = logger_slot();
  if (!slot) {
    slot = spdlog::stderr_color_mt("retrace");
    slot->set_level(spdlog::level::warn);
  }
  return *slot;
}

void set_logger(std::shared_ptr<spdlog::logger> logger) {
  std::lock_guard lock(logger_mutex());
  logger_slot() = std::move(logger);
}

void LimitedWarnings::warn(const std::string& message) {
  if (count_++ < limit_)
    log().warn("{}", message);
  else if (count_ == limit_ + 1)
    log().warn("further {} are counted, not logged", what_);
}

void LimitedWarnings::summary() const {
  if (count_ > limit_) log().warn("... and {} more {} (not logged)", count_ - limit_, what_);
}

}  // namespace retrace
