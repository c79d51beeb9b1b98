#pragma once
// ROS parameters onto Retrace's config structs: the node's private parameters form the same tree
// as a `--config` YAML file (e.g. ~repeat/planner/max_v is repeat.planner.max_v), loaded by the
// structs' visit(). Parameters no struct knows are rejected by name.
#include "retrace/common/config.hpp"
#include "retrace/config/yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <set>
#include <string>
#include <vector>

namespace retrace::ros1 {

/// Every key path a config's visit() lists, e.g. "repeat/planner/max_v".
class KeyCollector {
 public:
  explicit KeyCollector(std::string prefix = "") : prefix_(std::move(prefix)) {}
  template <class T>
  void operator()(const char* key, const T&) {
    keys_.insert(prefix_ + key);
  }
  template <class Sub>
  void section(const char* key, Sub& sub) {
    keys_.insert(prefix_ + key);
    KeyCollector c(prefix_ + key + "/");
    sub.visit(c);
    keys_.insert(c.keys_.begin(), c.keys_.end());
  }
  const std::set<std::string>& keys() const { return keys_; }

 private:
  std::string prefix_;
  std::set<std::string> keys_;
};

/// Leaf key paths present in a YAML map ("a/b/c").
std::vector<std::string> leaf_keys(const YAML::Node& node, const std::string& prefix = "");

/// Key paths of `params` that `Config` does not know.
template <class Config>
std::vector<std::string> unknown_keys(const YAML::Node& params) {
  Config cfg;
  KeyCollector c;
  cfg.visit(c);
  std::vector<std::string> unknown;
  for (const auto& k : leaf_keys(params))
    if (!c.keys().count(k)) unknown.push_back(k);
  return unknown;
}

/// Loads `cfg` from the parameter tree; throws InputError naming unknown or mistyped parameters.
template <class Config>
void load_params(const YAML::Node& params, Config& cfg, const std::string& ns) {
  const auto unknown = unknown_keys<Config>(params);
  if (!unknown.empty()) {
    Config cfg;
    KeyCollector c;
    cfg.visit(c);
    const std::vector<std::string> known(c.keys().begin(), c.keys().end());
    std::string list;
    for (const auto& k : unknown) {
      const std::string hint = closest_key(k, known);
      list += (list.empty() ? "" : ", ") + ns + k +
              (hint.empty() ? "" : " (did you mean '" + ns + hint + "'?)");
    }
    throw InputError("unknown parameter(s): " + list +
                     " (the node's parameters are the keys of its config, printed at start)");
  }
  load_config(params, cfg, ns);
}

}  // namespace retrace::ros1
