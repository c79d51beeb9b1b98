// `retrace`: the command-line program. Each subcommand lives in its own file and registers here.
#include "cli/commands.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <CLI/CLI.hpp>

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
  try {
    return retrace::cli::run_selected(app);
  } catch (const retrace::InputError& e) {
    retrace::log().error("{}", e.what());
    return 1;
  } catch (const std::exception& e) {
    retrace::log().error("failed: {}", e.what());
    return 1;
  }
}
