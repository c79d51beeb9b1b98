#include "params.hpp"
#include "retrace/config/yaml.hpp"

namespace retrace::ros1 {

std::vector<std::string> leaf_keys(const YAML::Node& node, const std::string& prefix) {
  std::vector<std::string> out;
  if (!node.IsMap()) return out;
  for (const auto& kv : node) {
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap()) {
      const auto sub = leaf_keys(kv.second, key + "/");
      out.insert(out.end(), sub.begin(), sub.end());
    } else {
      out.push_back(key);
    }
  }
  return out;
}

}  // namespace retrace::ros1
