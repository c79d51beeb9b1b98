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
  /// Metres, one per beam, read by classify_beam (the conventions of ROS's REP 117): a range in
  /// [range_min, range_max] is a return; 0, +inf or a range beyond range_max is no return within
  /// range_max (free along the beam); -inf is an object too close to measure (an obstacle at
  /// range_min); NaN, a negative range or one in (0, range_min) is unknown (an invalid
  /// measurement: neither an obstacle nor free space).
  std::vector<float> ranges;
};

/// What one beam says (LaserScan::ranges).
enum class Beam { Return, NoReturn, TooClose, Unknown };

inline Beam classify_beam(double r, const LaserGeometry& g) {
  if (std::isnan(r)) return Beam::Unknown;
  if (std::isinf(r)) return r > 0 ? Beam::NoReturn : Beam::TooClose;
  if (r == 0 || r > g.range_max) return Beam::NoReturn;
  return r >= g.range_min && r > 0 ? Beam::Return : Beam::Unknown;
}

/// How far along a beam of range `r` is free: to `return_margin` short of a return, range_max
/// when it returned nothing, 0 when it is unknown or too close to measure.
inline double beam_free_length(double r, const LaserGeometry& g, double return_margin = 0) {
  switch (classify_beam(r, g)) {
    case Beam::Return:
      return r - return_margin;
    case Beam::NoReturn:
      return g.range_max;
    default:
      return 0;
  }
}

/// The fraction of a scan's beams that measured something (a return, no return, too close); 0
/// for a scan of another beam count than the geometry's.
double measured_fraction(const LaserScan& scan, const LaserGeometry& g);

/// Points (robot frame) standing for what a scan could not see, so that a planner never reads it
/// as free space: an obstacle at range_min along each too-close beam; along a run of unknown
/// beams no wider than `max_gap_rad`, an obstacle as near as the nearer of its two neighbours'
/// returns (none when both returned nothing: a dropout amid free space); along a wider run, from
/// `unknown_range` (or its neighbours' returns, when nearer) out to `fill_to`, every `step`: the
/// whole wedge it could not see, so that the robot may turn but never drive into it.
std::vector<Vec2> unseen_points(const LaserScan& scan, const LaserGeometry& g, double max_gap_rad,
                                double unknown_range, double fill_to, double step);

}  // namespace retrace
