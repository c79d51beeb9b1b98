#include "retrace/repeat/distance_transform.hpp"

#include <algorithm>

namespace retrace {

void distance_transform(std::vector<float>& dist, int n, float resolution, float none) {
  const float inf = 1e6f, d1 = 1.0f, d2 = 1.41421356f;
  for (auto& d : dist) d = d == 0 ? 0.0f : inf;
  auto at = [&](int x, int y) -> float& { return dist[static_cast<size_t>(y) * n + x]; };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      float& d = at(x, y);
      if (x > 0) d = std::min(d, at(x - 1, y) + d1);
      if (y > 0) d = std::min(d, at(x, y - 1) + d1);
      if (x > 0 && y > 0) d = std::min(d, at(x - 1, y - 1) + d2);
      if (x + 1 < n && y > 0) d = std::min(d, at(x + 1, y - 1) + d2);
    }
  for (int y = n - 1; y >= 0; --y)
    for (int x = n - 1; x >= 0; --x) {
      float& d = at(x, y);
      if (x + 1 < n) d = std::min(d, at(x + 1, y) + d1);
      if (y + 1 < n) d = std::min(d, at(x, y + 1) + d1);
      if (x + 1 < n && y + 1 < n) d = std::min(d, at(x + 1, y + 1) + d2);
      if (x > 0 && y + 1 < n) d = std::min(d, at(x - 1, y + 1) + d2);
    }
  for (auto& d : dist) d = d >= inf ? none : d * resolution;
}

}  // namespace retrace
