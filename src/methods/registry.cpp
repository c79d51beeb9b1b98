#include "methods/registry.hpp"

#include "baselines/bvtr/bvtr_method.hpp"
#include "retrace/common/config.hpp"
#include "retrace/method/ours.hpp"

namespace retrace {

const std::vector<MethodEntry>& method_registry() {
  static const std::vector<MethodEntry> entries = {
      {"ours", "the paper's method: goal list, local planner, clustered map",
       [](const MethodOptions& o) -> std::unique_ptr<TeachRepeatMethod> {
         return std::make_unique<OursMethod>(o, OursVariant{});
       }},
      {"single-goal", "ours with the goal list cut to its first goal",
       [](const MethodOptions& o) -> std::unique_ptr<TeachRepeatMethod> {
         return std::make_unique<OursMethod>(o, OursVariant{.single_goal = true});
       }},
      {"no-clustering", "ours with every raw keyframe kept",
       [](const MethodOptions& o) -> std::unique_ptr<TeachRepeatMethod> {
         return std::make_unique<OursMethod>(o, OursVariant{.cluster = false});
       }},
      {"bvtr", "BVTR: image correlation, drive-to-pose",
       [](const MethodOptions& o) -> std::unique_ptr<TeachRepeatMethod> {
         return std::make_unique<bvtr::BvtrMethod>(o, false);
       }},
      {"bvtr-planner", "BVTR's goals driven by our local planner on the laser",
       [](const MethodOptions& o) -> std::unique_ptr<TeachRepeatMethod> {
         return std::make_unique<bvtr::BvtrMethod>(o, true);
       }},
  };
  return entries;
}

std::vector<std::string> method_names() {
  std::vector<std::string> out;
  for (const MethodEntry& e : method_registry()) out.emplace_back(e.name);
  return out;
}

std::unique_ptr<TeachRepeatMethod> make_method(const std::string& name, const MethodOptions& opt) {
  std::string known;
  for (const MethodEntry& e : method_registry()) {
    if (name == e.name) return e.make(opt);
    known += (known.empty() ? "" : ", ") + std::string(e.name);
  }
  throw InputError("unknown method '" + name + "' (" + known + ")");
}

}  // namespace retrace
