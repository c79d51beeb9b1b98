#include "retrace/repeat/goal_list.hpp"

namespace retrace {

void GoalList::rebuild(const Map& map, const SE3& T_o_r, KeyframeId matched, const SE3& T_k_c) {
  goals_.clear();
  const SE3 T_r_c = map.T_robot_camera();
  const SE3 T_o_c = T_o_r * T_r_c;
  SE3 T_c_g = T_k_c.inverse();  // T_c_k; walking the chain appends T_k_next
  double along = 0;
  std::optional<KeyframeId> k = matched;
  const size_t last = map.size() - 1;
  while ((k = map.next(*k))) {
    const SE3& T_prev_this = map.at(*k).T_prev_this;
    T_c_g = T_c_g * T_prev_this;
    along += T_prev_this.translation().norm();
    const SE3 T_o_goal_robot = T_o_c * T_c_g * T_r_c.inverse();
    goals_.push_back({*k, T_o_goal_robot.translation().head<2>(), map.position(*k) == last});
    if (cfg_.single_goal || along > cfg_.horizon_m) break;
  }
  // Matched the final keyframe itself: it stays the goal until arrival.
  if (goals_.empty()) {
    const SE3 T_o_goal_robot = T_o_c * T_k_c.inverse() * T_r_c.inverse();
    goals_.push_back({matched, T_o_goal_robot.translation().head<2>(), true});
  }
}

void GoalList::update(const Pose2& T_o_r) {
  const Vec2 x(T_o_r.x, T_o_r.y);
  const double c = std::cos(T_o_r.yaw), s = std::sin(T_o_r.yaw);
  while (!goals_.empty()) {
    const Goal& g = goals_.front();
    if (g.final) break;  // the final goal is left by arrival only
    const Vec2 d = g.position_o - x;
    const Vec2 local(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
    const double bearing = std::abs(std::atan2(local.y(), local.x())) * 180 / M_PI;
    const bool reached = d.norm() < cfg_.reach_radius;
    const bool out_of_scope = bearing > cfg_.scope_deg && d.norm() > cfg_.reach_radius &&
                              (d.norm() < cfg_.scope_min_distance || local.x() < 0) &&
                              goals_.size() > 1;
    if (!reached && !out_of_scope) break;
    goals_.pop_front();
  }
}

std::vector<Vec2> GoalList::in_robot_frame(const Pose2& T_o_r, size_t n) const {
  std::vector<Vec2> out;
  const double c = std::cos(T_o_r.yaw), s = std::sin(T_o_r.yaw);
  for (size_t i = 0; i < goals_.size() && i < n; ++i) {
    const Vec2 d = goals_[i].position_o - Vec2(T_o_r.x, T_o_r.y);
    out.emplace_back(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  }
  return out;
}

}  // namespace retrace
