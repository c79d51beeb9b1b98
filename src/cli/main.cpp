// `retrace`: the command-line program. Each subcommand lives in its own file and registers here.
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/output_path.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"Retrace: visual teach-and-repeat navigation on a topo-metric graph map"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "retrace 0.1.0");
  int verbose = 0;
  bool quiet = false;
  app.add_flag("-v,--verbose", verbose, "Log details (-v debug, -vv trace)");
  app.add_flag("-q,--quiet", quiet, "Only log errors");

  retrace::cli::register_all(app);

  // CLI11 reports an unknown first word as a missing subcommand; name it instead.
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.empty() || arg[0] == '-') continue;
    const CLI::App& root = app;
    const auto subs = root.get_subcommands(
        std::function<bool(const CLI::App*)>([](const CLI::App*) { return true; }));
    const bool known = std::any_of(subs.begin(), subs.end(),
                                   [&](const CLI::App* s) { return s->check_name(arg); });
    if (!known) {
      std::string names;
      for (const auto* sub : subs) names += (names.empty() ? "" : ", ") + sub->get_name();
      std::fprintf(stderr, "unknown command '%s' (commands: %s; see retrace --help)\n", arg.c_str(),
                   names.c_str());
      return 2;
    }
    break;
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  // The one place where logging is configured.
  auto logger = spdlog::stderr_color_mt("retrace-cli");
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  logger->set_level(verbose >= 2   ? spdlog::level::trace
                    : verbose == 1 ? spdlog::level::debug
                    : quiet        ? spdlog::level::err
                                   : spdlog::level::info);
  retrace::set_logger(logger);
  retrace::cli::ProgressBar::enabled() = !quiet;
  try {
    return retrace::cli::run_selected(app);
  } catch (const retrace::InputError& e) {
    // Errors name the outputs the user gave, not the temporaries they were written into.
    retrace::log().error("{}", retrace::name_outputs_in(e.what()));
    return 1;
  } catch (const std::exception& e) {
    // A library's exception that no boundary turned into an InputError: its gist, without the
    // library's internals (source lines, exception ids).
    retrace::log().error("failed: {}", retrace::name_outputs_in(retrace::describe_exception(e)));
    return 1;
  }
}
