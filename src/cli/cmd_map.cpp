#include "cli/commands.hpp"

namespace retrace::cli {
void register_map(CLI::App&) {}
}  // namespace retrace::cli
