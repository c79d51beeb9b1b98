#include "baselines/bvtr/bvtr_method.hpp"

#include <chrono>
#include <cmath>

namespace retrace::bvtr {
namespace {
using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
}  // namespace

BvtrMethod::BvtrMethod(const MethodOptions& opt, bool with_planner)
    : opt_(opt), with_planner_(with_planner) {}

bool BvtrMethod::wants_teach_frame(const Pose2& odom, bool last) const {
  return last || teacher_.wants_keyframe(odom);
}

void BvtrMethod::teach_frame(const cv::Mat& left, const Pose2& odom, bool last) {
  if (last)
    teacher_.add_final(left, odom);
  else
    teacher_.add(left, odom);
}

void BvtrMethod::finish_teach(Map /*ours: unused, BVTR repeats on its own keyframes*/, int) {
  route_ = teacher_.finish();
}

MethodTeachStats BvtrMethod::teach_stats() const {
  const int n = static_cast<int>(repeater_ ? repeater_->size() : route_.size());
  return {n, n};
}

void BvtrMethod::start_repeat(const MethodRobot& robot) {
  const PinholeCamera& cam = robot.stereo.left;
  const double fov = 2 * std::atan(cam.width / (2 * cam.fx));
  repeater_.emplace(std::move(route_), fov, cfg_);
  repeater_->set_pass_by_projection(with_planner_);
  planner_.emplace(robot.fitted(opt_.repeat.planner));
  memory_.emplace(opt_.repeat.obstacles);
  laser_ = robot.laser;
}

double BvtrMethod::route_progress() const {
  const Repeater& r = *repeater_;
  if (r.size() <= 1) return 1.0;
  return static_cast<double>(r.finished() ? r.size() - 1 : r.goal_index() - 1) /
         static_cast<double>(r.size() - 1);
}

MethodStep BvtrMethod::repeat_step(const RepeatInput& in) {
  MethodStep s;
  RepeatOutput& out = s.out;
  const auto t0 = Clock::now();
  const StepInfo info = repeater_->update(in.left, in.odom);
  const auto t1 = Clock::now();
  ++stats_.frames;
  if (info.correlation >= cfg_.recognition_threshold) ++stats_.localizations, s.localised = true;
  out.timings.localize_ms = ms(t0, t1);
  if (info.finished) {
    out.status = RepeatStatus::Arrived;
    out.message = "reached the last goal";
  } else if (!with_planner_) {
    const Command c = drive_to_pose(in.odom, info.target, info.stop_at_goal, cfg_);
    out.v = c.v, out.w = c.w;
    out.status = RepeatStatus::Following;
    out.message = "following the goal chain";
    out.timings.plan_ms = ms(t1, Clock::now());
  } else {
    const auto tp = Clock::now();
    plan(in, info, out);
    out.timings.plan_ms = ms(tp, Clock::now());
  }
  // The step's cost: comparisons and control (the laser's preparation counted in the plan).
  out.timings.total_ms = out.timings.localize_ms + out.timings.plan_ms;
  out.goals = repeater_->size() - repeater_->goal_index();
  return s;
}

void BvtrMethod::plan(const RepeatInput& in, const StepInfo& info, RepeatOutput& out) {
  LocalPlanner& planner = *planner_;
  const RepeatConfig& rc = opt_.repeat;
  Repeater& rep = *repeater_;
  if (!in.scan) {
    out.status = RepeatStatus::Waiting;
    out.message = "laser scan missing: stopped";
    return;
  }
  // The laser sees the front half only: the rolling obstacle map (ours) keeps what the robot
  // passes beside, so the planner does not turn into an obstacle it has just driven past.
  memory_->add_scan(*in.scan, laser_, in.odom, in.time_s, scan_points(*in.scan, laser_));
  planner.prepare(*in.scan, laser_, memory_->points_robot(in.odom, rc.planner.grid_extent * 1.5));
  const SE3 T_r_o = in.odom.to_se3().inverse();
  auto in_robot = [&](const Pose2& g) -> Vec2 { return (T_r_o * Vec3(g.x, g.y, 0)).head<2>(); };
  // As our goal list does: an intermediate goal the robot cannot stand on (inside something
  // new) is passed, so the planner steers for the goals beyond it.
  for (int k = 0; k < 20 && planner.goal_unreachable(in_robot(rep.goals_ahead(1).front())); ++k)
    if (!rep.skip_goal()) break;
  std::vector<Pose2> ahead = rep.goals_ahead(3);
  if (rep.goal_index() == info.goal_index) ahead.front() = info.target;
  std::vector<Vec2> goals_r;
  for (const Pose2& g : ahead) goals_r.push_back(in_robot(g));
  const PlanResult plan = planner.select(goals_r, rep.goal_index() + 1 == rep.size());
  out.v = plan.v, out.w = plan.w;
  if (plan.branch != PlanBranch::Blocked &&
      !(plan.branch == PlanBranch::NearGoal && !plan.way_free)) {
    blocked_since_ = -1;
    out.status = RepeatStatus::Following;
    out.message = "following the goal chain";
    return;
  }
  if (blocked_since_ < 0) blocked_since_ = in.time_s;
  out.status = RepeatStatus::Waiting;
  out.message = "no free way towards the goals";
  // No arc free: our repeat's recovery, the same code, backing off first (it has no detours:
  // the arcs start at the robot, so standing too close to something blocks them all).
  if (plan.branch == PlanBranch::Blocked) {
    RecoveryLimits limits = rc.recovery();
    limits.backoff_first = true;
    const RecoveryCommand c = recovery_command(
        limits, planner.can_rotate(), memory_->free_behind(in.odom, planner.config().footprint()),
        in.time_s - blocked_since_, goals_r.empty() || goals_r.front().y() >= 0 ? 1.0 : -1.0);
    out.v = c.v, out.w = c.w;
    out.message = "no free arc: " + std::string(c.what);
  }
  if (in.time_s - blocked_since_ > rc.blocked_timeout_s) {
    out.status = RepeatStatus::Blocked;
    out.message = "no free way towards the goals for too long";
  }
}

}  // namespace retrace::bvtr
