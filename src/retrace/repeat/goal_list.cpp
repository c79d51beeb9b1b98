#include "retrace/repeat/goal_list.hpp"

#include "retrace/repeat/obstacle_memory.hpp"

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
    const size_t index = map.position(*k);
    if (index < progress_) continue;  // passed already
    const SE3 T_o_goal_robot = T_o_c * T_c_g * T_r_c.inverse();
    goals_.push_back({*k, index, T_o_goal_robot.translation().head<2>(), index == last});
    if (cfg_.single_goal || along > cfg_.horizon_m) break;
  }
  // Matched the final keyframe itself: it stays the goal until arrival.
  if (goals_.empty() && map.position(matched) == last) {
    const SE3 T_o_goal_robot = T_o_c * T_k_c.inverse() * T_r_c.inverse();
    goals_.push_back({matched, last, T_o_goal_robot.translation().head<2>(), true});
  }
}

bool GoalList::reached(const Goal& g, const Pose2& T_o_r) const {
  return (g.position_o - Vec2(T_o_r.x, T_o_r.y)).norm() < cfg_.reach_radius;
}

bool GoalList::out_of_scope(size_t i, const Pose2& T_o_r) const {
  const Goal& g = goals_[i];
  const Vec2 local = to_robot_frame(T_o_r, g.position_o);
  const double bearing = std::abs(std::atan2(local.y(), local.x())) * 180 / M_PI;
  if (bearing <= cfg_.scope_deg) return false;
  if (local.norm() >= cfg_.scope_min_distance && local.x() >= 0) return false;
  // Beside or behind the robot is not enough: the robot must also have come level with the goal
  // along the route there. A robot that reaches a corner facing away from the turn has the
  // goals of the turn beside and behind it, and they are still to come.
  const Vec2 robot(T_o_r.x, T_o_r.y);
  Vec2 tangent = Vec2::Zero();
  if (i + 1 < goals_.size())
    tangent = goals_[i + 1].position_o - g.position_o;
  else if (i > 0)
    tangent = g.position_o - goals_[i - 1].position_o;
  else if (!passed_.empty())
    tangent = g.position_o - passed_.back();
  if (tangent.norm() < 1e-6) return true;  // no route direction known: the paper's rule alone
  return (robot - g.position_o).dot(tangent.normalized()) > -cfg_.reach_radius;
}

void GoalList::pass_front() {
  progress_ = std::max(progress_, goals_.front().index + 1);
  passed_.push_back(goals_.front().position_o);
  if (passed_.size() > kPassedKept) passed_.pop_front();
  goals_.pop_front();
}

size_t GoalList::prune(const Pose2& T_o_r, const PruneRules& rules) {
  size_t erased = 0;
  while (!goals_.empty() && !goals_.front().final) {  // the final goal is left by arrival only
    const Goal& g = goals_.front();
    const bool gone = reached(g, T_o_r) ||
                      (rules.scope && goals_.size() > 1 && out_of_scope(0, T_o_r)) ||
                      (rules.unreachable && goals_.size() > 1 &&
                       rules.unreachable(to_robot_frame(T_o_r, g.position_o)));
    if (!gone) break;
    pass_front();
    ++erased;
  }
  return erased;
}

void GoalList::skip_to(size_t i) {
  for (size_t k = 0; k < i && goals_.size() > 1; ++k) pass_front();
}

std::vector<Vec2> GoalList::in_robot_frame(const Pose2& T_o_r, size_t n) const {
  std::vector<Vec2> out;
  for (size_t i = 0; i < goals_.size() && i < n; ++i)
    out.push_back(to_robot_frame(T_o_r, goals_[i].position_o));
  return out;
}

void GoalConfig::validate(const ConfigCheck& c) const {
  c.in_range("horizon_m", horizon_m, 0.1, 10000);
  c.in_range("reach_radius", reach_radius, 0.001, 100);
  c.in_range("scope_deg", scope_deg, 1, 180);
  c.in_range("scope_min_distance", scope_min_distance, 0, 100);
}

}  // namespace retrace
