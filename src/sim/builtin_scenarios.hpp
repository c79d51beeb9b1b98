#pragma once
#include <string>
#include <utility>
#include <vector>

namespace retrace::sim {
/// (name, YAML text) of every built-in scenario, in the order `retrace --help` lists them.
const std::vector<std::pair<std::string, std::string>>& builtin_scenario_texts();
}  // namespace retrace::sim
