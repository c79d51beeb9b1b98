#pragma once
// Long-term goal management (paper Sec. III-C.3): on every successful match with K_i, the goals
// are the following keyframes along the chain, composed from the matched relative pose and the
// map's relative transforms, and stored in the odometry frame so they stay valid between matches.
#include "retrace/map/map.hpp"

#include <deque>

namespace retrace {

struct GoalConfig {
  double horizon_m = 12;            ///< goals further along the chain than this are not kept
  double reach_radius = 0.3;        ///< an intermediate goal closer than this is reached
  double scope_deg = 60;            ///< g0 outside +-scope (after an avoidance manoeuvre) is erased
  double scope_min_distance = 0.8;  ///< ...unless closer than this (a sharp turn right at a goal)
  bool single_goal = false;         ///< ablation: keep g0 only

  template <class V>
  void visit(V& v) {
    v("horizon_m", horizon_m), v("reach_radius", reach_radius), v("scope_deg", scope_deg);
    v("scope_min_distance", scope_min_distance), v("single_goal", single_goal);
  }
};

struct Goal {
  KeyframeId keyframe;
  Vec2 position_o;     ///< robot-base position of the goal in the odometry frame
  bool final = false;  ///< the route's last keyframe
};

class GoalList {
 public:
  explicit GoalList(GoalConfig cfg = {}) : cfg_(cfg) {}

  /// Rebuild from a match: robot pose T_o_r now, matched keyframe and T_k_c. The paper's
  /// T^k_{g0} = inv(T^i_k) T^i_{S(i)}, T^k_{g1} = T^k_{g0} T^{S(i)}_{S(S(i))}, ... in our notation
  /// T_c_g0 = inv(T_k_c) T_k_next, T_c_g1 = T_c_g0 T_next_nextnext, ...
  void rebuild(const Map& map, const SE3& T_o_r, KeyframeId matched, const SE3& T_k_c);
  /// Erase reached goals and g0 when it leaves the +-scope (paper), given the robot pose.
  void update(const Pose2& T_o_r);
  /// Goals in the robot frame, nearest first (at most `n`).
  std::vector<Vec2> in_robot_frame(const Pose2& T_o_r, size_t n = 3) const;
  const std::deque<Goal>& goals() const { return goals_; }
  bool empty() const { return goals_.empty(); }
  bool only_final_left() const { return goals_.size() == 1 && goals_.front().final; }
  void clear() { goals_.clear(); }
  void pop_front() { goals_.pop_front(); }

 private:
  GoalConfig cfg_;
  std::deque<Goal> goals_;
};

}  // namespace retrace
