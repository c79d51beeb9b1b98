#pragma once
// The robot's rectangular footprint about its base and the clearance kept around it: the one
// place every radius the planners and the controller use is derived from.
#include <algorithm>
#include <cmath>

namespace retrace {

struct Footprint {
  double length = 0.5, width = 0.44;  ///< m, along and across the robot's heading
  double margin = 0.06;               ///< clearance kept around the footprint (m)

  double half_length() const { return length / 2; }
  double half_width() const { return width / 2; }
  /// Whether `p` (robot frame) lies within the footprint and its margin: the robot's own body.
  bool contains(double x, double y) const {
    return std::abs(x) <= half_length() + margin && std::abs(y) <= half_width() + margin;
  }
  /// Centre to the farthest corner, no margin: the radius a turning robot sweeps.
  double circumscribed_radius() const { return std::hypot(half_length(), half_width()); }
  /// Centre-to-obstacle distance below which the footprint with its margin touches it, whatever
  /// the heading (its inscribed radius plus the margin).
  double touch_clearance() const { return std::min(length, width) / 2 + margin; }
  /// The clearance a robot standing along the way needs at its sides.
  double side_clearance() const { return half_width() + margin; }
  /// Centre-to-obstacle distance beyond which it can turn in place with its margin.
  double turn_clearance() const { return circumscribed_radius() + margin; }
  /// The same for a turn on the spot now: the corners sweep past an obstacle for an instant, so
  /// a slack of 2 cm stands in for the margin.
  double rotate_now_clearance() const { return circumscribed_radius() + 0.02; }
};

}  // namespace retrace
