#pragma once
// The 2D laser: its geometry on the robot and one scan. Shared by the planner, the repeater, the
// run-directory format, the simulator and middleware nodes.
#include "retrace/common/config.hpp"
#include "retrace/geometry/se3.hpp"

#include <cmath>
#include <vector>

namespace retrace {

struct LaserGeometry {
  double angle_min = -M_PI / 2;         ///< radians, first beam, counter-clockwise positive
  double angle_increment = M_PI / 360;  ///< radians between beams
  int count = 361;
  double range_min = 0.1, range_max = 10.0;
  Pose2 T_robot_laser{0.22, 0, 0};  ///< laser pose in the robot base frame (planar)
};

/// Refuses a geometry no laser has, errors naming `c`'s file and section ("laser.range_max"):
/// count in [1, 100000], angle_increment in (0, pi/2] spanning at most a full turn, angle_min
/// within +-2 pi, 0 <= range_min < range_max <= 1000 m, the laser within 10 m of the base. A
/// planner given range_min > range_max, a negative range_max or a zero increment would read
/// every return as free space.
void validate_laser_geometry(const LaserGeometry& g, const ConfigCheck& c);

/// The beam whose direction is nearest to the point `p_l` (laser frame): an index that may lie
/// outside [0, count) when the point is outside the laser's field; callers check the range.
inline long beam_towards(const LaserGeometry& g, const Vec2& p_l) {
  return std::lround((std::atan2(p_l.y(), p_l.x()) - g.angle_min) / g.angle_increment);
}

struct LaserScan {
  double time_s = 0;
  /// Metres; 0 = no return within range_max (free along the beam); non-finite = unknown (an
  /// invalid measurement: neither an obstacle nor free space).
  std::vector<float> ranges;
};

}  // namespace retrace
