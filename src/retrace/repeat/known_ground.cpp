#include "retrace/repeat/known_ground.hpp"

#include "retrace/repeat/grid_cells.hpp"

#include <algorithm>
#include <cmath>

namespace retrace {

int64_t KnownGround::key(double x, double y) const {
  return cell_key(cell_index(x, cell_m_), cell_index(y, cell_m_));
}

void KnownGround::mark(double x_o, double y_o, double time_s) {
  cells_[key(x_o, y_o)] = time_s;
}

void KnownGround::add_scan(const LaserScan& scan, const LaserGeometry& g, const Pose2& T_o_r,
                           double time_s, double reach_m) {
  if (!T_o_r.finite() || scan.ranges.size() != static_cast<size_t>(g.count)) return;
  const SE3 T_o_l = T_o_r.to_se3() * g.T_robot_laser.to_se3();
  const Vec3 o = T_o_l.translation();
  const double step = cell_m_ / 2;
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    // Unknown, or something right at the laser: nothing is known along it. The cell of a return
    // is not free.
    const double free = std::min(beam_free_length(scan.ranges[i], g, cell_m_), reach_m);
    if (free <= 0) continue;
    const double a = g.angle_min + g.angle_increment * static_cast<double>(i);
    const Vec3 d = T_o_l.linear() * Vec3(std::cos(a), std::sin(a), 0);
    for (double t = 0; t <= free; t += step) mark(o.x() + t * d.x(), o.y() + t * d.y(), time_s);
  }
}

void KnownGround::add(const Pose2& T_o_r, const Footprint& footprint, double time_s) {
  if (!T_o_r.finite()) return;
  const double c = std::cos(T_o_r.yaw), s = std::sin(T_o_r.yaw);
  // Cells whose centre lies under the footprint (without its margin): a cell half under it is
  // not known free.
  const double hl = footprint.half_length(), hw = footprint.half_width();
  const double reach = std::hypot(hl, hw);
  const int64_t lo_x = cell_index(T_o_r.x - reach, cell_m_);
  const int64_t hi_x = cell_index(T_o_r.x + reach, cell_m_);
  const int64_t lo_y = cell_index(T_o_r.y - reach, cell_m_);
  const int64_t hi_y = cell_index(T_o_r.y + reach, cell_m_);
  for (int64_t ix = lo_x; ix <= hi_x; ++ix)
    for (int64_t iy = lo_y; iy <= hi_y; ++iy) {
      const double cx = (static_cast<double>(ix) + 0.5) * cell_m_ - T_o_r.x;
      const double cy = (static_cast<double>(iy) + 0.5) * cell_m_ - T_o_r.y;
      const double xr = c * cx + s * cy, yr = -s * cx + c * cy;
      if (std::abs(xr) <= hl && std::abs(yr) <= hw) cells_[cell_key(ix, iy)] = time_s;
    }
  if (time_s - last_prune_s_ < 5) return;
  last_prune_s_ = time_s;
  for (auto it = cells_.begin(); it != cells_.end();) {
    const double x = (static_cast<double>(cell_key_x(it->first)) + 0.5) * cell_m_;
    const double y = (static_cast<double>(cell_key_y(it->first)) + 0.5) * cell_m_;
    const bool old = time_s - it->second > keep_s_;
    it = old || std::hypot(x - T_o_r.x, y - T_o_r.y) > radius_m_ ? cells_.erase(it) : std::next(it);
  }
}

bool KnownGround::known(const Pose2& T_o_r, double x0, double x1, double half_y, double radius,
                        double time_s) const {
  const double c = std::cos(T_o_r.yaw), s = std::sin(T_o_r.yaw);
  const double step = cell_m_ / 2;
  for (double x = x0; x <= x1 + 1e-9; x += step)
    for (double y = -half_y; y <= half_y + 1e-9; y += step) {
      if (radius > 0 && std::hypot(x, y) > radius) continue;
      const auto it = cells_.find(key(T_o_r.x + c * x - s * y, T_o_r.y + s * x + c * y));
      if (it == cells_.end() || time_s - it->second > keep_s_) return false;
    }
  return true;
}

bool KnownGround::turn_sweep_known(const Pose2& T_o_r, const Footprint& footprint,
                                   double time_s) const {
  // Turning on the spot, the rear corners sweep the disc of the turning radius: behind the rear
  // edge, out to that radius, and as wide as the disc is there. (The front and the flanks ahead
  // of the laser are the laser's to check; the flanks beside the body are left: see the docs.)
  // A lattice point within a cell of the trail's edge may lie in a cell whose centre was just
  // outside every footprint: the lattice keeps a cell inside the trail's width.
  const double r = footprint.rotate_now_clearance();
  const double rear = footprint.half_length() + cell_m_ / 4;
  if (r <= rear) return true;
  const double half_y = std::min(std::sqrt(r * r - rear * rear), inner_half_width(footprint));
  return known(T_o_r, -r, -rear, half_y, r, time_s);
}

bool KnownGround::behind_known(const Pose2& T_o_r, const Footprint& footprint, double depth_m,
                               double time_s) const {
  const double rear = footprint.half_length() + cell_m_ / 4;
  return known(T_o_r, -rear - depth_m, -rear, inner_half_width(footprint), 0, time_s);
}

}  // namespace retrace
