#pragma once
// The scripted teach operator: pure pursuit along the scenario's waypoints on ground truth.
#include "retrace/geometry/se3.hpp"

#include <vector>

namespace retrace::sim {

/// Progress along the route is kept as arc length and only moves forward, within a window
/// ahead of where it is: a route that passes the same place twice (laps, figure-eights) is driven
/// in order, never short-cut to a later pass.
class PurePursuit {
 public:
  PurePursuit(std::vector<Vec2> route, double speed, double lookahead = 0.6);
  /// Command (v, omega) for the pose; sets done() when the route's end is reached.
  std::pair<double, double> command(const Pose2& pose);
  bool done() const { return done_; }

 private:
  Vec2 at(double s) const;  ///< point at arc length s
  std::vector<Vec2> route_;
  std::vector<double> cum_;  ///< arc length at each waypoint
  double speed_, lookahead_;
  double s_ = 0;  ///< progress (arc length)
  bool done_ = false;
};

}  // namespace retrace::sim
