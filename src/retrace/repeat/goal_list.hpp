#pragma once
// Long-term goal management (paper Sec. III-C.3): on every successful match with K_i, the goals
// are the following keyframes along the chain, composed from the matched relative pose and the
// map's relative transforms, and stored in the odometry frame so they stay valid between matches
// (behind an obstacle, while the view no longer matches the map).
//
// Route progress only moves forward: goals that were reached, skipped or found unreachable raise
// the progress mark, and a later match never brings back a goal before it. A route that passes
// the same place twice (laps) is therefore driven in the taught order.
#include "retrace/common/config.hpp"
#include "retrace/map/map.hpp"

#include <deque>
#include <functional>

namespace retrace {

struct GoalConfig {
  double horizon_m = 12;      ///< goals further along the chain than this are not kept
  double reach_radius = 0.3;  ///< an intermediate goal closer than this is reached
  double scope_deg = 60;      ///< g0 outside +-scope (after an avoidance manoeuvre) is erased...
  double scope_min_distance = 0.8;  ///< ...when closer than this or behind the robot (a goal
                                    ///< further ahead but to the side is a turn still to come),
                                    ///< and the robot has come level with it along the route
  bool single_goal = false;         ///< ablation: keep g0 only

  template <class V>
  void visit(V& v) {
    v("horizon_m", horizon_m), v("reach_radius", reach_radius), v("scope_deg", scope_deg);
    v("scope_min_distance", scope_min_distance), v("single_goal", single_goal);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

struct Goal {
  KeyframeId keyframe;
  size_t index = 0;    ///< position of the keyframe along the chain
  Vec2 position_o;     ///< robot-base position of the goal in the odometry frame
  bool final = false;  ///< the route's last keyframe
};

/// Why goals leave the list (the predicates of GoalList::prune).
struct PruneRules {
  bool scope = true;  ///< apply the paper's +-scope erasure (off while detouring)
  /// An intermediate goal the robot cannot stand on (inside a new obstacle), robot frame.
  std::function<bool(const Vec2& goal_r)> unreachable;
};

class GoalList {
 public:
  explicit GoalList(GoalConfig cfg = {}) : cfg_(cfg) {}

  /// Rebuild from a match: robot pose T_o_r now, matched keyframe and T_k_c. The paper's
  /// T^k_{g0} = inv(T^i_k) T^i_{S(i)}, T^k_{g1} = T^k_{g0} T^{S(i)}_{S(S(i))}, ... in our notation
  /// T_c_g0 = inv(T_k_c) T_k_next, T_c_g1 = T_c_g0 T_next_nextnext, ... Goals before the progress
  /// mark are not brought back.
  void rebuild(const Map& map, const SE3& T_o_r, KeyframeId matched, const SE3& T_k_c);
  /// Erases leading goals that are reached, out of scope or unreachable; returns how many.
  size_t prune(const Pose2& T_o_r, const PruneRules& rules = {});
  /// Drops the goals before list position `i` (a detour's target); they count as passed.
  void skip_to(size_t i);
  /// Goals in the robot frame, nearest first (at most `n`).
  std::vector<Vec2> in_robot_frame(const Pose2& T_o_r, size_t n = 3) const;
  const std::deque<Goal>& goals() const { return goals_; }
  bool empty() const { return goals_.empty(); }
  bool only_final_left() const { return goals_.size() == 1 && goals_.front().final; }
  void clear() { goals_.clear(); }
  /// Chain position up to which the route counts as driven (0 before the first goal is passed).
  size_t progress() const { return progress_; }
  /// The last goal passed, odometry frame (the route's start of the remaining goals).
  std::optional<Vec2> last_passed() const {
    return passed_.empty() ? std::nullopt : std::optional<Vec2>(passed_.back());
  }
  /// The last goals passed, oldest first (at most kPassedKept): the route just behind the
  /// robot. A detour drops every goal before its target at once, so the robot on its way may
  /// be metres from the last one passed and beside goals dropped before it.
  const std::deque<Vec2>& passed() const { return passed_; }
  static constexpr size_t kPassedKept = 16;

 private:
  bool reached(const Goal& g, const Pose2& T_o_r) const;
  /// The paper's scope rule for goals_[i], once the robot is level with it along the route.
  bool out_of_scope(size_t i, const Pose2& T_o_r) const;
  void pass_front();
  GoalConfig cfg_;
  std::deque<Goal> goals_;
  size_t progress_ = 0;
  std::deque<Vec2> passed_;
};

}  // namespace retrace
