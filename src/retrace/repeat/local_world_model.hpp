#pragma once
// What the repeat knows of the robot's surroundings from the laser, apart from the route: the
// moving obstacles (tracked, with the line each moves on), where movers stopped, and the rolling
// memory of static obstacles (which covers what the forward-looking laser no longer sees).
// RepeatController decides on it; it decides nothing itself.
#include "retrace/repeat/footprint.hpp"
#include "retrace/repeat/moving_obstacles.hpp"
#include "retrace/repeat/obstacle_memory.hpp"
#include "retrace/repeat/parked_objects.hpp"
#include "retrace/repeat/standing_movers.hpp"
#include "retrace/sensors/laser.hpp"

#include <deque>
#include <map>
#include <optional>
#include <vector>

namespace retrace {

/// How a scan's unseen wedges are read (PlannerConfig::unknown_gap_deg, unknown_range_m;
/// laser.hpp, unseen_points).
struct UnseenSpace {
  double gap_rad = 3 * M_PI / 180, range_m = 0.5;
  Footprint body;  ///< unseen points on the robot's own body are none
};

class LocalWorldModel {
 public:
  /// `standing_keep_s`: how long a mover that stopped is remembered as one (StandingMovers).
  /// `unseen`: what the laser could not see, remembered as an obstacle until a beam passes
  /// through it.
  LocalWorldModel(const LaserGeometry& laser, const ObstacleMemoryConfig& obstacles,
                  const MovingObstacleConfig& movers, double standing_keep_s,
                  const ParkedConfig& parked = {}, UnseenSpace unseen = {});
  /// One scan at odometry pose T_o_r (time `now`, s).
  void update(const LaserScan& scan, const Pose2& T_o_r, double now);

  /// This cycle's moving obstacles, odometry frame.
  const std::vector<MovingObstacle>& movers() const { return movers_; }
  /// The same with position and velocity in the robot frame at T_o_r.
  std::vector<MovingObstacle> movers_in_robot_frame(const Pose2& T_o_r) const;
  /// The movers in the same order, each with its position and velocity from the line fitted
  /// to its recent positions (a cart's heading from one scan to the next is too noisy to say on
  /// which side it passes); fitted once per update.
  const std::vector<MovingObstacle>& fitted_movers() const { return fitted_; }
  const StandingMovers& standing() const { return standing_; }
  const ObstacleMemory& memory() const { return memory_; }
  /// Compact objects standing in front of the walls, confirmed (odometry frame).
  const std::vector<ParkedObject>& parked() const { return parked_now_; }
  /// Distance along the polyline robot -> goals_r (robot frame) within `check_m` to where the
  /// robot's centre first comes within `clearance` of a parked object's edge.
  std::optional<double> parked_on_route(const Pose2& T_o_r, const std::vector<Vec2>& goals_r,
                                        double clearance, double check_m) const;

  /// What the planner's grid gets besides the scan (robot frame): the remembered static
  /// obstacles within `radius` and where each mover will be over the next second, so that no
  /// arc cuts in front of a person.
  std::vector<Vec2> planner_points(const Pose2& T_o_r, double radius) const;
  /// Whether a remembered static obstacle comes nearer than `clearance` to the polyline robot ->
  /// goals_r (robot frame) within `check_m` of the robot (moving ones are waited for, not here).
  bool route_blocked(const Pose2& T_o_r, const std::vector<Vec2>& goals_r, double clearance,
                     double check_m) const;
  /// Whether the robot can back up: nothing remembered just behind its footprint (the laser
  /// looks forward).
  bool rear_free(const Pose2& T_o_r, const Footprint& footprint) const {
    return memory_.free_behind(T_o_r, footprint);
  }

 private:
  void record_movers(double now);
  void update_parked(const std::vector<Vec2>& pts_r, const Pose2& T_o_r, double now);
  void inherit_parked_size(const Pose2& T_o_r);
  MovingObstacle fitted(const MovingObstacle& m) const;

  LaserGeometry laser_;
  UnseenSpace unseen_;
  ObstacleMemory memory_;
  MovingObstacleTracker tracker_;
  StandingMovers standing_;
  ParkedObjects parked_;
  std::vector<ParkedObject> parked_now_;
  std::map<int, double> parked_size_;  ///< movers that set off from a parked object: id -> radius
  MovingObstacleConfig movers_cfg_;
  std::vector<MovingObstacle> movers_, fitted_;
  /// Each mover's recent positions (id -> (time, position)), for fitted().
  std::map<int, std::deque<std::pair<double, Vec2>>> mover_history_;
};

}  // namespace retrace
