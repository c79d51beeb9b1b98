#pragma once
#include <array>
#include <bit>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace retrace {

/// A 256-bit binary descriptor (BRIEF or ORB).
using Descriptor = std::array<uint64_t, 4>;

inline int hamming(const Descriptor& a, const Descriptor& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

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
