#pragma once
// Run metrics shared by the closed loop (closed_loop.cpp) and the simulator as a ROS robot.
#include "retrace/geometry/se3.hpp"

#include <vector>

namespace retrace::sim {

/// Distance from p to the nearest point of the polyline (a single point is a polyline too).
double distance_to_polyline(const Vec2& p, const std::vector<Vec2>& line);

}  // namespace retrace::sim
