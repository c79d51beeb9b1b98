#pragma once
// Every teach-and-repeat method by name: ours, its ablations and the baselines. Adding a method
// is a class implementing TeachRepeatMethod (a folder of its own under src/baselines/ for a
// baseline) and one entry in registry.cpp.
#include "retrace/method/teach_repeat_method.hpp"

#include <memory>
#include <string>
#include <vector>

namespace retrace {

struct MethodEntry {
  const char* name;
  const char* description;
  std::unique_ptr<TeachRepeatMethod> (*make)(const MethodOptions&);
};

/// In the order they are listed to users.
const std::vector<MethodEntry>& method_registry();
std::vector<std::string> method_names();
/// The method of that name; InputError naming the known ones otherwise.
std::unique_ptr<TeachRepeatMethod> make_method(const std::string& name, const MethodOptions& opt);

}  // namespace retrace
