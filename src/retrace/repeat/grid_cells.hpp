#pragma once
// Square cells of a plane keyed by one integer, for sparse maps in the odometry frame (the
// obstacle memory, the known ground).
#include <cmath>
#include <cstdint>

namespace retrace {

/// The index of the cell of size `cell_m` along one axis that holds `v`.
inline int64_t cell_index(double v, double cell_m) {
  return static_cast<int64_t>(std::floor(v / cell_m));
}

/// One key for the cell (ix, iy); cell_key_x and cell_key_y give them back.
inline int64_t cell_key(int64_t ix, int64_t iy) {
  return (ix << 32) ^ (iy & 0xffffffff);
}
inline int64_t cell_key_x(int64_t key) {
  return key >> 32;
}
inline int64_t cell_key_y(int64_t key) {
  return static_cast<int32_t>(key & 0xffffffff);
}

}  // namespace retrace
