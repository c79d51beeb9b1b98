#pragma once
// Detours (beyond the paper's Algorithm 1, which only scores one-second arcs): when the way along
// the taught route is blocked by something new, a path is searched on a grid in the odometry
// frame, built from the rolling obstacle map, to the first goal of the goal list that can be
// reached beyond the obstacle. The search never leaves a band around the taught route, so a
// blocked route ends in a stop rather than a tour of the building. The repeater follows the path
// with the same arc critics, through carrots along it, and rejoins the route at its end.
#include "retrace/common/config.hpp"
#include "retrace/geometry/se3.hpp"
#include "retrace/repeat/footprint.hpp"

#include <optional>
#include <vector>

namespace retrace {

struct DetourConfig {
  double resolution_m = 0.05;
  double extent_m = 5;                ///< the search grid spans +-extent around the robot
  double max_route_distance_m = 2.0;  ///< never plan further than this from the taught route
  double max_duration_s = 60;         ///< a detour that takes longer ends as blocked
  double comfort_m = 0.25;            ///< clearance beyond the minimum that paths prefer...
  double comfort_weight = 3.0;        ///< ...this strongly (cost factor at the minimum)
  double replan_period_s = 1.0;
  double carrot_m = 0.7;  ///< the planner tracks points this far apart along the path
  int max_targets = 8;    ///< goals tried as the detour's end, in route order
  /// A path longer than factor x straight distance + 2 m is no detour but a tour (through space
  /// never seen, behind forgotten walls): refused.
  double max_length_factor = 2.5;

  template <class V>
  void visit(V& v) {
    v("resolution_m", resolution_m), v("extent_m", extent_m),
        v("max_route_distance_m", max_route_distance_m), v("max_duration_s", max_duration_s);
    v("comfort_m", comfort_m), v("comfort_weight", comfort_weight),
        v("replan_period_s", replan_period_s), v("carrot_m", carrot_m);
    v("max_targets", max_targets), v("max_length_factor", max_length_factor);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

/// Where a moving obstacle that does not yield will sweep: the segment its centre covers, widened
/// by `half_width` (its radius, the robot's and a margin) on both sides.
struct SweptPath {
  Vec2 from_o{0, 0}, to_o{0, 0};
  double half_width = 0.5;  ///< at `from_o`...
  double spread = 0;        ///< ...growing by this much per metre along: the heading's error
  double distance(const Vec2& p) const;  ///< from p to the segment
  /// How far `p` is outside the path (negative inside).
  double clearance(const Vec2& p) const;
  bool contains(const Vec2& p) const { return clearance(p) < 0; }
};

/// Things to keep further from than the minimum clearance where there is room (parked objects,
/// parked_objects.hpp): a path cell within `margin_m` beyond the minimum clearance of one of
/// `points_o` costs up to `weight` times more, the nearer the more.
struct Berth {
  std::vector<Vec2> points_o;
  double margin_m = 0;
  double weight = 0;
};

struct DetourPath {
  std::vector<Vec2> points_o;  ///< from the robot to the target goal, odometry frame
  size_t target = 0;           ///< index into the goals given to plan()
  double length_m = 0;
};

class DetourPlanner {
 public:
  /// The robot's centre never comes nearer an obstacle than the footprint's touch_clearance();
  /// a target needs its turn_clearance() so that the robot can turn there.
  DetourPlanner(DetourConfig cfg, const Footprint& footprint);
  /// Path from `start_o` to the first of `goals_o` (from index `first`) that can be reached with
  /// the clearance, within the band of `max_route_distance_m` around the polyline `route_o`,
  /// keeping the `berth` where it can.
  std::optional<DetourPath> plan(const std::vector<Vec2>& obstacles_o, const Vec2& start_o,
                                 const std::vector<Vec2>& route_o, const std::vector<Vec2>& goals_o,
                                 size_t first = 0, const Berth& berth = {}) const;
  /// Giving way: the shortest path from `start_o` to a place outside every swept path, no longer
  /// than `max_length_m`, within the band around `route_o`, where the robot can turn (to face
  /// along the route while it waits). The path may cross the swept paths (the robot stands in
  /// one) but prefers not to. Nothing when there is no such place.
  std::optional<DetourPath> pull_aside(const std::vector<Vec2>& obstacles_o, const Vec2& start_o,
                                       const std::vector<Vec2>& route_o,
                                       const std::vector<SweptPath>& swept,
                                       double max_length_m) const;
  /// Carrots for the arc planner: up to `n` points spaced `carrot_m` along `path` after the point
  /// nearest to `robot_o`.
  std::vector<Vec2> carrots(const DetourPath& path, const Vec2& robot_o, size_t n = 3) const;
  const DetourConfig& config() const { return cfg_; }

 private:
  DetourConfig cfg_;
  double min_clearance_, turn_clearance_;
};

}  // namespace retrace
