#include "sim/metrics.hpp"

#include <algorithm>

namespace retrace::sim {

double distance_to_polyline(const Vec2& p, const std::vector<Vec2>& line) {
  if (line.size() == 1) return (p - line[0]).norm();
  double best = 1e18;
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    const Vec2 a = line[i], b = line[i + 1];
    const double t =
        std::clamp((p - a).dot(b - a) / std::max(1e-12, (b - a).squaredNorm()), 0.0, 1.0);
    best = std::min(best, (a + (b - a) * t - p).norm());
  }
  return best;
}

}  // namespace retrace::sim
