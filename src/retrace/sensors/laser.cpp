#include "retrace/sensors/laser.hpp"

#include <algorithm>
#include <limits>

namespace retrace {

double measured_fraction(const LaserScan& scan, const LaserGeometry& g) {
  if (scan.ranges.empty() || scan.ranges.size() != static_cast<size_t>(g.count)) return 0;
  const auto measured = std::count_if(scan.ranges.begin(), scan.ranges.end(), [&](float r) {
    return classify_beam(r, g) != Beam::Unknown;
  });
  return static_cast<double>(measured) / static_cast<double>(scan.ranges.size());
}

std::vector<Vec2> unseen_points(const LaserScan& scan, const LaserGeometry& g, double max_gap_rad,
                                double unknown_range, double fill_to, double step) {
  std::vector<Vec2> out;
  const SE3 T_r_l = g.T_robot_laser.to_se3();
  const size_t n = scan.ranges.size();
  auto kind = [&](size_t i) { return classify_beam(scan.ranges[i], g); };
  auto put = [&](size_t i, double r) {
    const double a = g.angle_min + static_cast<double>(i) * g.angle_increment;
    out.push_back((T_r_l * Vec3(r * std::cos(a), r * std::sin(a), 0)).head<2>());
  };
  const double too_close = std::max(g.range_min, 0.01);
  // How near beam i puts an obstacle: its return, range_min when too close, none (infinity).
  auto nearest = [&](size_t i) {
    switch (kind(i)) {
      case Beam::Return:
        return static_cast<double>(scan.ranges[i]);
      case Beam::TooClose:
        return too_close;
      default:
        return std::numeric_limits<double>::infinity();
    }
  };
  // A scan all round is a circle: a run of unknown beams across its seam is one run. Walked from
  // a beam that measured something, so that no run is cut in two.
  const bool circle = static_cast<double>(n) * g.angle_increment >= 2 * M_PI - 1e-6;
  size_t first = 0;
  if (circle)
    while (first < n && kind(first) == Beam::Unknown) ++first;
  if (first == n) first = 0;  // nothing measured: one run, all round
  const auto beam = [&](size_t k) { return (first + k) % n; };  // the k-th beam walked
  for (size_t k = 0; k < n;) {
    const size_t i = beam(k);
    if (kind(i) == Beam::TooClose) put(i, too_close);
    if (kind(i) != Beam::Unknown) {
      ++k;
      continue;
    }
    size_t end = k;  // one past the run of unknown beams, in walking order
    while (end < n && kind(beam(end)) == Beam::Unknown) ++end;
    double near = std::numeric_limits<double>::infinity();
    if (k > 0 || (circle && end < n)) near = nearest(beam(k + n - 1));
    if (end < n || (circle && k > 0)) near = std::min(near, nearest(beam(end)));
    const bool wide = static_cast<double>(end - k) * g.angle_increment > max_gap_rad;
    if (wide) near = std::min(near, unknown_range);
    if (std::isfinite(near))
      for (size_t j = k; j < end; ++j) {
        put(beam(j), near);
        for (double r = near + step; wide && step > 0 && r <= fill_to; r += step) put(beam(j), r);
      }
    k = end;
  }
  return out;
}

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
