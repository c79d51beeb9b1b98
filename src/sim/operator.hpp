#pragma once
// The scripted teach operator: pure pursuit along the scenario's waypoints on ground truth.
#include "retrace/geometry/se3.hpp"

#include <vector>

namespace retrace::sim {

class PurePursuit {
 public:
  PurePursuit(std::vector<Vec2> route, double speed, double lookahead = 0.6);
  /// Command (v, omega) for the pose; sets done() when the route's end is reached.
  std::pair<double, double> command(const Pose2& pose);
  bool done() const { return done_; }

 private:
  std::vector<Vec2> route_;
  double speed_, lookahead_;
  size_t segment_ = 0;
  bool done_ = false;
};

}  // namespace retrace::sim
