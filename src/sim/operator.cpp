#include "sim/operator.hpp"

#include <algorithm>
#include <cmath>

namespace retrace::sim {

PurePursuit::PurePursuit(std::vector<Vec2> route, double speed, double lookahead)
    : route_(std::move(route)), speed_(speed), lookahead_(lookahead) {}

std::pair<double, double> PurePursuit::command(const Pose2& pose) {
  const Vec2 p(pose.x, pose.y);
  const Vec2 goal = route_.back();
  if ((goal - p).norm() < 0.05 ||
      (segment_ + 2 >= route_.size() && (goal - p).norm() < 0.25 &&
       (goal - p).dot(Vec2(std::cos(pose.yaw), std::sin(pose.yaw))) < 0)) {
    done_ = true;
    return {0, 0};
  }
  // Advance along segments while the robot has passed their end.
  while (segment_ + 2 < route_.size()) {
    const Vec2 a = route_[segment_], b = route_[segment_ + 1];
    const double t = (p - a).dot(b - a) / std::max(1e-9, (b - a).squaredNorm());
    if (t < 1.0 && (b - p).norm() > lookahead_) break;
    ++segment_;
  }
  // Look-ahead point: walk `lookahead_` metres along the route from the projection.
  const Vec2 a = route_[segment_], b = route_[segment_ + 1];
  const double t = std::clamp((p - a).dot(b - a) / std::max(1e-9, (b - a).squaredNorm()), 0.0, 1.0);
  Vec2 q = a + (b - a) * t;
  double left = lookahead_;
  size_t s = segment_;
  Vec2 target = q;
  while (true) {
    const Vec2 end = route_[s + 1];
    const double d = (end - target).norm();
    if (d >= left) {
      target += (end - target) * (left / std::max(d, 1e-9));
      break;
    }
    left -= d;
    target = end;
    if (s + 2 >= route_.size()) break;
    ++s;
  }
  const double dx = target.x() - p.x(), dy = target.y() - p.y();
  const double alpha = wrap_angle(std::atan2(dy, dx) - pose.yaw);
  const double dist = std::max(0.1, std::hypot(dx, dy));
  // Turn on the spot when the target is far off the heading; slow down near the end.
  double v = speed_ * std::clamp(std::cos(alpha), 0.0, 1.0);
  const double to_end = (goal - p).norm();
  if (segment_ + 2 >= route_.size()) v = std::min(v, std::max(0.05, 0.8 * to_end));
  double w = 2 * v * std::sin(alpha) / dist;
  if (std::abs(alpha) > 1.0) w = std::copysign(0.6, alpha);
  return {v, std::clamp(w, -0.8, 0.8)};
}

}  // namespace retrace::sim
