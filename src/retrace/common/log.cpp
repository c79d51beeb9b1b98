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

}  // namespace retrace
