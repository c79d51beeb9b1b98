#include "retrace/repeat/obstacle_memory.hpp"

#include "retrace/repeat/grid_cells.hpp"

#include <algorithm>
#include <cmath>

namespace retrace {

int64_t ObstacleMemory::key(const Vec2& p) const {
  return cell_key(cell_index(p.x(), cfg_.cell_m), cell_index(p.y(), cfg_.cell_m));
}

void ObstacleMemory::clear_seen_through(const LaserScan& scan, const LaserGeometry& g,
                                        const Pose2& T_o_r) {
  if (scan.ranges.empty() || g.angle_increment <= 0) return;
  const SE3 T_o_l = T_o_r.to_se3() * g.T_robot_laser.to_se3();
  const Pose2 laser = Pose2::from_se3(T_o_l);
  const int n = static_cast<int>(scan.ranges.size());
  // Free length of beam i: its range, or the maximum range when it returned nothing. An unknown
  // or too-close beam clears nothing.
  auto free_length = [&](int i) { return beam_free_length(scan.ranges[i], g); };
  for (auto it = cells_.begin(); it != cells_.end();) {
    const Vec2 q = to_robot_frame(laser, it->second.p);
    const double r = q.norm();
    const int i = static_cast<int>(beam_towards(g, q));
    bool cleared = false;
    if (r > g.range_min && r < g.range_max && i >= 1 && i + 1 < n) {
      // All three neighbouring beams must pass beyond the cell: a beam grazing an object's edge
      // must not erase the edge.
      cleared = true;
      for (int k = i - 1; k <= i + 1 && cleared; ++k)
        cleared = free_length(k) > r + cfg_.clear_margin_m;
    }
    it = cleared ? cells_.erase(it) : std::next(it);
  }
}

void ObstacleMemory::add_scan(const LaserScan& scan, const LaserGeometry& geom, const Pose2& T_o_r,
                              double time_s, const std::vector<Vec2>& points_r,
                              const std::vector<bool>& skip) {
  const Vec2 robot(T_o_r.x, T_o_r.y);
  for (auto it = cells_.begin(); it != cells_.end();) {
    const bool old = time_s - it->second.time_s > cfg_.keep_s;
    const bool far = (it->second.p - robot).norm() > cfg_.radius_m;
    it = (old || far) ? cells_.erase(it) : std::next(it);
  }
  clear_seen_through(scan, geom, T_o_r);
  for (size_t i = 0; i < points_r.size(); ++i) {
    if (i < skip.size() && skip[i]) continue;
    if (points_r[i].norm() > cfg_.radius_m) continue;
    const Vec2 p = to_odom_frame(T_o_r, points_r[i]);
    const auto [it, fresh] = cells_.try_emplace(key(p), Cell{p, time_s, time_s});
    if (!fresh) it->second.p = p, it->second.time_s = time_s;
  }
}

bool ObstacleMemory::free_behind(const Pose2& T_o_r, const Footprint& fp) const {
  const double hl = fp.half_length() + fp.margin, hw = fp.half_width() + fp.margin;
  for (const Vec2& q : points_robot(T_o_r, hl + 0.6))
    if (q.x() < 0 && q.x() > -(hl + 0.4) && std::abs(q.y()) < hw) return false;
  return true;
}

bool ObstacleMemory::known_since(const Vec2& p, double time_s, double age_s) const {
  const int64_t ix = cell_index(p.x(), cfg_.cell_m), iy = cell_index(p.y(), cfg_.cell_m);
  for (int64_t dx = -1; dx <= 1; ++dx)
    for (int64_t dy = -1; dy <= 1; ++dy) {
      const auto it = cells_.find(cell_key(ix + dx, iy + dy));
      if (it != cells_.end() && time_s - it->second.first_s > age_s) return true;
    }
  return false;
}

void ObstacleMemory::forget_recent_near(const Vec2& p_o, double radius, double time_s,
                                        double age_s) {
  for (auto it = cells_.begin(); it != cells_.end();) {
    const bool recent = time_s - it->second.first_s <= age_s;
    it = recent && (it->second.p - p_o).norm() < radius ? cells_.erase(it) : std::next(it);
  }
}

std::vector<Vec2> ObstacleMemory::points_odom(const Vec2& centre_o, double radius) const {
  std::vector<Vec2> out;
  for (const auto& [k, c] : cells_)
    if ((c.p - centre_o).squaredNorm() <= radius * radius) out.push_back(c.p);
  return out;
}

std::vector<Vec2> ObstacleMemory::points_robot(const Pose2& T_o_r, double radius) const {
  std::vector<Vec2> out = points_odom({T_o_r.x, T_o_r.y}, radius);
  for (Vec2& p : out) p = to_robot_frame(T_o_r, p);
  return out;
}

void ObstacleMemoryConfig::validate(const ConfigCheck& c) const {
  c.in_range("cell_m", cell_m, 0.005, 10);
  c.in_range("keep_s", keep_s, 0, 1e6);
  c.in_range("radius_m", radius_m, 0.1, 1000);
  c.in_range("clear_margin_m", clear_margin_m, 0, 100);
}

}  // namespace retrace
