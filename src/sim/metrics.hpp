#pragma once
// Run metrics shared by the closed loop (closed_loop.cpp) and the simulator as a ROS robot.
#include "retrace/geometry/se3.hpp"

#include <vector>

namespace retrace::sim {

/// Distance from p to the nearest point of the polyline (a single point is a polyline too).
double distance_to_polyline(const Vec2& p, const std::vector<Vec2>& line);

/// Root mean square of the driven path's distances from the taught one (m); 0 for no path.
double path_rms(const std::vector<Vec2>& driven, const std::vector<Vec2>& taught);

/// End points farther apart than this are no arrival, whatever the repeat said (m).
constexpr double kSuccessEndErrorM = 0.5;

/// A run succeeded: no contact, and it arrived within kSuccessEndErrorM of the taught end or,
/// where the scenario expects the route to be blocked, it stopped as blocked.
bool run_succeeded(bool arrived, bool blocked, double endpoint_error_m, int collisions,
                   bool expect_blocked);

}  // namespace retrace::sim
