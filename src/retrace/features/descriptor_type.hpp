#pragma once
// Which binary descriptor a frontend computes, and how configs spell it (C++17: the config
// layer's header, which includes this, is also compiled by the ROS node).
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace retrace {

enum class DescriptorType : uint8_t { Brief = 0, Orb = 1 };

/// "brief" or "orb", as configs and the command line spell them.
inline const char* descriptor_name(DescriptorType t) {
  return t == DescriptorType::Orb ? "orb" : "brief";
}
/// The type a name spells, or nothing for an unknown name.
inline std::optional<DescriptorType> parse_descriptor_type(std::string_view name) {
  if (name == "brief") return DescriptorType::Brief;
  if (name == "orb") return DescriptorType::Orb;
  return std::nullopt;
}

/// The describe_scale values a frontend accepts and a map may hold.
inline bool valid_describe_scale(double s) {
  return s > 0.05 && s <= 1;
}

/// How descriptors are computed, as far as matching depends on it: descriptors made another way
/// do not match. A map records its teach's; a repeat computes its own the same way.
struct DescriptorSettings {
  DescriptorType type = DescriptorType::Brief;
  double describe_scale = 1.0;  ///< FrontendConfig::describe_scale
  bool operator==(const DescriptorSettings& o) const {
    return type == o.type && describe_scale == o.describe_scale;
  }
  bool operator!=(const DescriptorSettings& o) const { return !(*this == o); }
  /// "brief at describe_scale 0.5", as messages name them.
  std::string text() const {
    std::string scale = std::to_string(describe_scale);
    scale.erase(scale.find_last_not_of('0') + 1);  // "0.500000" -> "0.5", "1.000000" -> "1."
    if (!scale.empty() && scale.back() == '.') scale.pop_back();
    return std::string(descriptor_name(type)) + " at describe_scale " + scale;
  }
};

}  // namespace retrace
