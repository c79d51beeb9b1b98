#pragma once
// A rolling local obstacle map in the odometry frame: the laser sees only the front half, so what
// it saw a moment ago is remembered while the robot drives past it (beside a box during a detour,
// a wall while turning). Cells are forgotten by age and distance, and cleared when a newer beam
// passes through them (a person who walked away leaves no ghost behind).
#include "retrace/common/config.hpp"
#include "retrace/geometry/se3.hpp"
#include "retrace/repeat/footprint.hpp"
#include "retrace/sensors/laser.hpp"

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace retrace {

struct ObstacleMemoryConfig {
  double cell_m = 0.05;          ///< points are kept at most one per cell of this size
  double keep_s = 40;            ///< forget cells not seen for this long
  double radius_m = 6;           ///< forget cells further than this from the robot
  double clear_margin_m = 0.15;  ///< a beam clears a cell it passes this far before its end

  template <class V>
  void visit(V& v) {
    v("cell_m", cell_m), v("keep_s", keep_s), v("radius_m", radius_m),
        v("clear_margin_m", clear_margin_m);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

class ObstacleMemory {
 public:
  explicit ObstacleMemory(ObstacleMemoryConfig cfg = {}) : cfg_(cfg) {}
  const ObstacleMemoryConfig& config() const { return cfg_; }
  /// One scan at robot pose T_o_r: clears the cells its beams pass through, then stores its end
  /// points (robot frame), except those flagged in `skip` (e.g. points on moving objects).
  void add_scan(const LaserScan& scan, const LaserGeometry& geom, const Pose2& T_o_r, double time_s,
                const std::vector<Vec2>& points_r, const std::vector<bool>& skip = {});
  /// Remembered points (odometry frame) within `radius` of `centre_o`.
  std::vector<Vec2> points_odom(const Vec2& centre_o, double radius) const;
  /// Remembered points in the robot frame of T_o_r, within `radius` of the robot.
  std::vector<Vec2> points_robot(const Pose2& T_o_r, double radius) const;
  /// Whether a robot at T_o_r can back up: nothing remembered just behind its footprint (the
  /// laser looks forward, so what is behind is only ever remembered).
  bool free_behind(const Pose2& T_o_r, const Footprint& footprint) const;
  /// True when an obstacle has been remembered within one cell of `p_o` since before
  /// `time_s - age_s` (static structure, as opposed to something that just arrived there).
  bool known_since(const Vec2& p_o, double time_s, double age_s) const;
  /// Forgets cells within `radius` of `p_o` first seen after `time_s - age_s`: the trail a moving
  /// obstacle left before it was recognised as moving (older structure stays).
  void forget_recent_near(const Vec2& p_o, double radius, double time_s, double age_s);
  size_t size() const { return cells_.size(); }
  void clear() { cells_.clear(); }

 private:
  struct Cell {
    Vec2 p;
    double time_s;   ///< last seen
    double first_s;  ///< first seen (kept while the cell is seen again and again)
  };
  int64_t key(const Vec2& p) const;
  void clear_seen_through(const LaserScan& scan, const LaserGeometry& geom, const Pose2& T_o_r);
  ObstacleMemoryConfig cfg_;
  std::unordered_map<int64_t, Cell> cells_;
};

/// SE(2) helpers used by the repeat modules (x forward, y left).
inline Vec2 to_robot_frame(const Pose2& T_o_r, const Vec2& p_o) {
  const double c = std::cos(T_o_r.yaw), s = std::sin(T_o_r.yaw);
  const Vec2 d = p_o - Vec2(T_o_r.x, T_o_r.y);
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
}
inline Vec2 to_odom_frame(const Pose2& T_o_r, const Vec2& p_r) {
  const double c = std::cos(T_o_r.yaw), s = std::sin(T_o_r.yaw);
  return {T_o_r.x + c * p_r.x() - s * p_r.y(), T_o_r.y + s * p_r.x() + c * p_r.y()};
}

}  // namespace retrace
