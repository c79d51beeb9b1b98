#pragma once
// Recovering when no arc of the local planner is free (the robot too close to something, the
// arcs all starting inside the inflated obstacle): one behaviour for our repeat and for the
// baselines that drive with our planner (bvtr-planner), so that they differ in what they
// localise against, not in how they get unstuck.
#include <string_view>

namespace retrace {

struct RecoveryLimits {
  double turn_rate = 0.4;       ///< rad/s, turning in place towards the goal's side
  double backoff_s = 2.0;       ///< back off at most this long...
  double backoff_speed = 0.05;  ///< ...this slowly (m/s)
  /// Back off first, then turn: for a planner with no detours, whose arcs all start in front
  /// of the obstacle (bvtr-planner; docs/evaluation.md has what turning first did to it).
  /// Otherwise turn first and back off only when too close to turn (ours).
  bool backoff_first = false;
};

struct RecoveryCommand {
  double v = 0, w = 0;
  std::string_view what;  ///< what it does, for the status message
};

/// One cycle of recovery, `elapsed_s` after it began: turn in place towards `side` (+1 left,
/// -1 right: where the goal lies) when the robot can turn; back off slowly the way it came
/// while `rear_free` and for at most `backoff_s`, when even turning would touch something (or
/// first, with `backoff_first`); else stand.
inline RecoveryCommand recovery_command(const RecoveryLimits& limits, bool can_rotate,
                                        bool rear_free, double elapsed_s, double side) {
  const bool may_back = elapsed_s < limits.backoff_s && rear_free;
  if (limits.backoff_first && may_back) return {-limits.backoff_speed, 0, "backing off"};
  if (can_rotate) return {0, (side >= 0 ? 1.0 : -1.0) * limits.turn_rate, "turning on the spot"};
  if (may_back) return {-limits.backoff_speed, 0, "backing off"};
  return {0, 0, "standing: too close to turn or back off"};
}

}  // namespace retrace
