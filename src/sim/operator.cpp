#include "sim/operator.hpp"

#include <algorithm>
#include <cmath>

namespace retrace::sim {

PurePursuit::PurePursuit(std::vector<Vec2> route, double speed, double lookahead)
    : route_(std::move(route)), speed_(speed), lookahead_(lookahead) {
  cum_.assign(route_.size(), 0.0);
  for (size_t i = 1; i < route_.size(); ++i)
    cum_[i] = cum_[i - 1] + (route_[i] - route_[i - 1]).norm();
}

Vec2 PurePursuit::at(double s) const {
  if (route_.size() < 2 || s <= 0) return route_.empty() ? Vec2::Zero() : route_.front();
  const size_t i = std::upper_bound(cum_.begin(), cum_.end(), s) - cum_.begin();
  if (i >= route_.size()) return route_.back();
  const double len = cum_[i] - cum_[i - 1];
  return route_[i - 1] + (route_[i] - route_[i - 1]) * ((s - cum_[i - 1]) / std::max(len, 1e-9));
}

std::pair<double, double> PurePursuit::command(const Pose2& pose) {
  const Vec2 p(pose.x, pose.y);
  const double total = cum_.empty() ? 0.0 : cum_.back();
  // Progress: the nearest route point within a window just behind to ahead of the current one.
  double best_s = s_, best_d = 1e18;
  for (double s = std::max(0.0, s_ - 0.3); s <= std::min(total, s_ + 1.0); s += 0.02)
    if (const double d = (at(s) - p).squaredNorm(); d < best_d) best_d = d, best_s = s;
  s_ = std::max(s_, best_s);
  const Vec2 goal = route_.back();
  const Vec2 heading(std::cos(pose.yaw), std::sin(pose.yaw));
  const bool near_end = total - s_ < 0.25;
  if (near_end && ((goal - p).norm() < 0.05 || (goal - p).dot(heading) < 0)) {
    done_ = true;
    return {0, 0};
  }
  const Vec2 target = at(std::min(total, s_ + lookahead_));
  const double dx = target.x() - p.x(), dy = target.y() - p.y();
  const double alpha = wrap_angle(std::atan2(dy, dx) - pose.yaw);
  const double dist = std::max(0.1, std::hypot(dx, dy));
  // Turn on the spot when the target is far off the heading; slow down near the end.
  double v = speed_ * std::clamp(std::cos(alpha), 0.0, 1.0);
  const double to_end = total - s_;
  if (to_end < 2 * lookahead_) v = std::min(v, std::max(0.05, 0.8 * (goal - p).norm()));
  double w = 2 * v * std::sin(alpha) / dist;
  if (std::abs(alpha) > 1.0) w = std::copysign(0.6, alpha);
  return {v, std::clamp(w, -0.8, 0.8)};
}

}  // namespace retrace::sim
