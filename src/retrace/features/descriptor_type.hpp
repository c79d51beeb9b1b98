#pragma once
// Which binary descriptor a frontend computes, and how configs spell it (C++17: the config
// layer's header, which includes this, is also compiled by the ROS node).
#include <cstdint>
#include <optional>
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

}  // namespace retrace
