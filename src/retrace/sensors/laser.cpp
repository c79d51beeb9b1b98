#include "retrace/sensors/laser.hpp"

namespace retrace {

void validate_laser_geometry(const LaserGeometry& g, const ConfigCheck& c) {
  c.in_range("count", g.count, 1, 100000);
  c.in_range("angle_min", g.angle_min, -2 * M_PI, 2 * M_PI);
  c.finite("angle_increment", g.angle_increment);
  if (!(g.angle_increment > 1e-6 && g.angle_increment <= M_PI / 2))
    c.fail("angle_increment", "must be in (0, pi/2] radians (beams counter-clockwise), not " +
                                  std::to_string(g.angle_increment));
  if (!((g.count - 1) * g.angle_increment <= 2 * M_PI + 1e-6))
    c.fail("angle_increment", "times 'count' - 1 spans more than a full turn (" +
                                  std::to_string((g.count - 1) * g.angle_increment) + " rad)");
  c.in_range("range_min", g.range_min, 0, 100);
  c.in_range("range_max", g.range_max, 0.05, 1000);
  c.less("range_min", g.range_min, "range_max", g.range_max);
  c.in_range("T_robot_laser.x", g.T_robot_laser.x, -10, 10);
  c.in_range("T_robot_laser.y", g.T_robot_laser.y, -10, 10);
  c.in_range("T_robot_laser.yaw", g.T_robot_laser.yaw, -2 * M_PI, 2 * M_PI);
}

}  // namespace retrace
