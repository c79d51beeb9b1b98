#pragma once
// Walking a polyline (a route through goals, a path) at a fixed step.
#include "retrace/geometry/se3.hpp"

#include <optional>
#include <utility>
#include <vector>

namespace retrace {

/// Calls f(s, point) every `step` metres along `line` (s from its first point) while s is below
/// `length`, and stops early when f returns false. A line of one point is that point (s = 0).
template <class F>
void walk_polyline(const std::vector<Vec2>& line, double step, double length, F&& f) {
  if (line.size() == 1) {
    if (length > 0) f(0.0, line.front());
    return;
  }
  double along = 0;
  for (size_t i = 0; i + 1 < line.size() && along < length; ++i) {
    const Vec2 a = line[i], e = line[i + 1] - line[i];
    const double len = e.norm();
    for (double s = 0; s < len && along + s < length; s += step)
      if (!f(along + s, Vec2(a + e * (s / len)))) return;
    along += len;
  }
}

/// Distance along `line`, sampled every `step` within `length`, to the first point inside one of
/// `circles` (centre, radius); nothing when none is met.
inline std::optional<double> first_inside_along(
    const std::vector<Vec2>& line, double step, double length,
    const std::vector<std::pair<Vec2, double>>& circles) {
  std::optional<double> at;
  if (circles.empty()) return at;
  walk_polyline(line, step, length, [&](double s, const Vec2& p) {
    for (const auto& [c, r] : circles)
      if ((p - c).squaredNorm() < r * r) {
        at = s;
        return false;
      }
    return true;
  });
  return at;
}

}  // namespace retrace
