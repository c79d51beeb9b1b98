#include "sim/metrics.hpp"

#include <algorithm>
#include <cmath>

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

double path_rms(const std::vector<Vec2>& driven, const std::vector<Vec2>& taught) {
  if (driven.empty()) return 0;
  double sq = 0;
  for (const Vec2& q : driven) sq += std::pow(distance_to_polyline(q, taught), 2);
  return std::sqrt(sq / static_cast<double>(driven.size()));
}

bool run_succeeded(bool arrived, bool blocked, double endpoint_error_m, int collisions,
                   bool expect_blocked) {
  if (collisions != 0) return false;
  return expect_blocked ? blocked : arrived && endpoint_error_m <= kSuccessEndErrorM;
}

}  // namespace retrace::sim
