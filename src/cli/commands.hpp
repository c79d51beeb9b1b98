#pragma once
#include <CLI/CLI.hpp>

#include <functional>
#include <vector>

namespace retrace::cli {

/// A subcommand: its CLI11 node and the action to run when it was selected.
struct Command {
  CLI::App* app;
  std::function<int()> run;
};

/// Registry filled by the register_* functions below.
std::vector<Command>& commands();

void register_all(CLI::App& app);
int run_selected(CLI::App& app);

void register_sim(CLI::App& app);
void register_teach(CLI::App& app);
void register_map(CLI::App& app);
void register_vocab(CLI::App& app);
void register_bench(CLI::App& app);
void register_bag(CLI::App& app);  // when built with rosbag (ros/)
void register_import(CLI::App& app);
void register_repeat(CLI::App& app);
void register_scale(CLI::App& app);

}  // namespace retrace::cli
