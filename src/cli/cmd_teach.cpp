#include "cli/commands.hpp"

namespace retrace::cli {
void register_teach(CLI::App&) {}
}  // namespace retrace::cli
