#pragma once
// A tiny 2D world for repeat tests without rendering: wall segments and boxes (static or moving),
// a laser ray cast against them, and a kinematic robot. Scans are exact (no noise) unless asked.
#include "retrace/sensors/laser.hpp"

#include <cmath>
#include <functional>
#include <random>
#include <vector>

namespace retrace::test {

struct Segment {
  Vec2 a, b;
};

struct ScriptedBox {
  Vec2 centre;
  Vec2 half;                             ///< half extents (axis-aligned)
  std::function<Vec2(double t)> motion;  ///< centre at time t; empty = static
  Vec2 at(double t) const { return motion ? motion(t) : centre; }
};

class ScriptedWorld {
 public:
  std::vector<Segment> walls;
  std::vector<ScriptedBox> boxes;
  double noise_m = 0;
  /// true while the laser does not see box `i` (hidden behind something the world does not
  /// hold); empty = all seen
  std::function<bool(size_t i, double t)> hidden;

  LaserGeometry laser() const {
    LaserGeometry g;
    g.T_robot_laser = {0.22, 0, 0};
    return g;
  }

  /// All segments at time t (walls plus the four sides of each box); `seen`: only what the
  /// laser sees.
  std::vector<Segment> segments(double t, bool seen = false) const {
    std::vector<Segment> s = walls;
    for (size_t i = 0; i < boxes.size(); ++i) {
      if (seen && hidden && hidden(i, t)) continue;
      const ScriptedBox& b = boxes[i];
      const Vec2 c = b.at(t), h = b.half;
      const Vec2 p[4] = {c + Vec2(-h.x(), -h.y()), c + Vec2(h.x(), -h.y()), c + Vec2(h.x(), h.y()),
                         c + Vec2(-h.x(), h.y())};
      for (int k = 0; k < 4; ++k) s.push_back({p[k], p[(k + 1) % 4]});
    }
    return s;
  }

  LaserScan scan(const Pose2& robot, double t) {
    const LaserGeometry g = laser();
    const auto segs = segments(t, true);
    const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
    const Vec2 o(robot.x + c * g.T_robot_laser.x, robot.y + s * g.T_robot_laser.x);
    LaserScan out;
    out.time_s = t;
    std::normal_distribution<double> n(0, 1);
    for (int i = 0; i < g.count; ++i) {
      const double a = robot.yaw + g.angle_min + i * g.angle_increment;
      const Vec2 d(std::cos(a), std::sin(a));
      double best = 0;
      for (const auto& sg : segs) {
        // Ray o + r d against segment a + u (b - a).
        const Vec2 e = sg.b - sg.a;
        const double den = d.x() * e.y() - d.y() * e.x();
        if (std::abs(den) < 1e-12) continue;
        const Vec2 w = sg.a - o;
        const double r = (w.x() * e.y() - w.y() * e.x()) / den;
        const double u = (w.x() * d.y() - w.y() * d.x()) / den;
        if (r > g.range_min && u >= 0 && u <= 1 && (best == 0 || r < best)) best = r;
      }
      if (best > g.range_max) best = 0;
      if (best > 0 && noise_m > 0) best += noise_m * n(rng_);
      out.ranges.push_back(static_cast<float>(best));
    }
    return out;
  }

 private:
  std::mt19937 rng_{7};
};

/// A straight corridor along x from x0 to x1, `width` wide, centred on y = 0.
inline std::vector<Segment> corridor(double x0, double x1, double width) {
  return {{{x0, -width / 2}, {x1, -width / 2}}, {{x0, width / 2}, {x1, width / 2}}};
}

}  // namespace retrace::test
