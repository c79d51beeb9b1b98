#include "cli/commands.hpp"

namespace retrace::cli {

std::vector<Command>& commands() {
  static std::vector<Command> c;
  return c;
}

void register_all(CLI::App& app) {
#ifdef RETRACE_WITH_SIM
  register_sim(app);
  register_bench(app);
#endif
  register_teach(app);
  register_map(app);
  register_vocab(app);
#ifdef RETRACE_WITH_ROSBAG
  register_bag(app);
#endif
  register_import(app);
  register_repeat(app);
  register_scale(app);
}

int run_selected(CLI::App&) {
  // The deepest parsed subcommand wins (e.g. `sim record` over `sim`).
  const Command* chosen = nullptr;
  for (const auto& c : commands())
    if (c.app->parsed()) chosen = &c;
  return chosen ? chosen->run() : 2;
}

}  // namespace retrace::cli
