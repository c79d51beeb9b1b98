#pragma once
#include "retrace/features/descriptor_type.hpp"

#include <array>
#include <bit>
#include <cstdint>
#include <vector>

namespace retrace {

/// A 256-bit binary descriptor (BRIEF or ORB).
using Descriptor = std::array<uint64_t, 4>;

inline int hamming(const Descriptor& a, const Descriptor& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

}  // namespace retrace
