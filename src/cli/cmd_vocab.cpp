#include "cli/commands.hpp"

namespace retrace::cli {
void register_vocab(CLI::App&) {}
}  // namespace retrace::cli
