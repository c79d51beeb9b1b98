#pragma once
// The one logging facade of the library. The library logs through `retrace::log()` and stays quiet
// by default (level warn); applications configure the level and sinks once, in main.
#include "retrace/common/limited_warnings.hpp"

#include <spdlog/spdlog.h>

#include <memory>
#include <string>

namespace retrace {

/// The library's logger ("retrace"). Created on first use with a stderr sink at level warn.
spdlog::logger& log();

/// Replace the library's logger (for applications that want their own sinks).
void set_logger(std::shared_ptr<spdlog::logger> logger);

}  // namespace retrace
