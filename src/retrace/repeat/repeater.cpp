#include "retrace/repeat/repeater.hpp"

#include "retrace/common/log.hpp"

#include <chrono>

namespace retrace {

const char* to_string(RepeatStatus s) {
  switch (s) {
    case RepeatStatus::Following:
      return "following";
    case RepeatStatus::Recovering:
      return "recovering";
    case RepeatStatus::Arrived:
      return "arrived";
    case RepeatStatus::Failed:
      return "failed";
  }
  return "?";
}

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Repeater::Repeater(Map& map, const Vocabulary& voc, const StereoCamera& camera,
                   const LaserGeometry& laser, RepeatConfig cfg)
    : map_(map),
      voc_(voc),
      camera_(camera),
      laser_(laser),
      cfg_(std::move(cfg)),
      frontend_(cfg_.frontend),
      localizer_(map, voc, cfg_.localizer),
      goals_(cfg_.goals),
      planner_(cfg_.planner) {
  if (map.vocabulary_checksum != 0 && map.vocabulary_checksum != voc.checksum())
    log().warn("repeat: the map was taught with another vocabulary; place recognition may suffer");
}

RepeatOutput Repeater::limit(RepeatOutput out, double dt) {
  // Command limits: speed, rate, and never forward into an inflated obstacle.
  const auto& p = cfg_.planner;
  out.v = std::clamp(out.v, -p.max_v, p.max_v);
  out.w = std::clamp(out.w, -p.max_w, p.max_w);
  if (dt > 0) {
    out.v = last_v_ + std::clamp(out.v - last_v_, -p.max_accel * dt, p.max_accel * dt);
    out.w =
        last_w_ + std::clamp(out.w - last_w_, -p.max_angular_accel * dt, p.max_angular_accel * dt);
  }
  if (out.v > 0 && planner_.pose_blocked({std::max(0.05, out.v * 0.3), 0, out.w * 0.3})) out.v = 0;
  last_v_ = out.v;
  last_w_ = out.w;
  return out;
}

void Repeater::attach_pending(const Localization& now) {
  if (pending_.empty() || !prev_match_) {
    pending_.clear();
    return;
  }
  // Keyframes between the two matched ones, with their odometry-frame poses from each match.
  const size_t a = map_.position(prev_match_->keyframe), b = map_.position(now.keyframe);
  const size_t lo = std::min(a, b), hi = std::max(a, b);
  const SE3 T_o_ka = T_o_c_prev_match_ * prev_match_->T_k_c.inverse();
  for (auto& p : pending_) {
    size_t best = lo;
    double bd = 1e18;
    SE3 T_o_best = T_o_ka;
    for (size_t i = lo; i <= hi; ++i) {
      const KeyframeId k = map_.keyframes()[i].id;
      const SE3 T_o_k = T_o_ka * map_.relative(prev_match_->keyframe, k);
      const double d = (T_o_k.translation() - p.T_o_c.translation()).norm();
      if (d < bd) bd = d, best = i, T_o_best = T_o_k;
    }
    Keyframe& kf = map_.mutable_keyframes()[best];
    ExpandedFrame e;
    e.id = map_.next_expanded_id();
    e.T_keyframe_frame = T_o_best.inverse() * p.T_o_c;
    e.features = std::move(p.features);
    kf.expanded.push_back(std::move(e));
    localizer_.add_expanded(kf.id, kf.expanded.size() - 1);
    ++stats_.expanded_frames;
  }
  pending_.clear();
}

std::vector<Vec2> Repeater::remembered_points(const SE3& T_o_r_now, double now) {
  while (!memory_.empty() && now - memory_.front().time > cfg_.obstacle_memory_s)
    memory_.pop_front();
  std::vector<Vec2> out;
  const SE3 T_now_o = T_o_r_now.inverse();
  for (const auto& m : memory_) {
    const SE3 T = T_now_o * m.T_o_r;
    for (const Vec2& p : m.points) out.push_back((T * Vec3(p.x(), p.y(), 0)).head<2>());
  }
  return out;
}

RepeatOutput Repeater::finish(RepeatOutput out, std::chrono::steady_clock::time_point t0) {
  out.timings.total_ms = ms_since(t0);
  if (out.message != last_message_) {
    log().debug("repeat t={:.1f}s: {} ({} goals)", last_time_,
                out.message.empty() ? to_string(out.status) : out.message, out.goals);
    last_message_ = out.message;
  }
  return out;
}

RepeatOutput Repeater::step(const RepeatInput& in) {
  const auto t0 = std::chrono::steady_clock::now();
  const double dt = last_time_ < 0 ? 0.1 : std::max(0.0, in.time_s - last_time_);
  last_time_ = in.time_s;
  ++stats_.frames;
  RepeatOutput out;
  // The one way the repeat ends without arriving: a stop with the reason.
  auto give_up = [&](const char* why) {
    failed_ = true;
    out.status = RepeatStatus::Failed;
    out.message = why;
    out.v = out.w = 0;
    return finish(out, t0);
  };
  if (arrived_ || failed_) {
    out.status = arrived_ ? RepeatStatus::Arrived : RepeatStatus::Failed;
    return out;
  }
  // Missing sensors or a broken pose: safe stop, never a crash.
  if (!in.odom.finite() || !in.scan) {
    out.message = !in.scan ? "laser scan missing: stopped" : "non-finite odometry: stopped";
    last_v_ = last_w_ = 0;
    out.status = RepeatStatus::Recovering;
    return out;
  }
  const SE3 T_o_r = in.odom.to_se3();
  const SE3 T_o_c = T_o_r * map_.T_robot_camera();

  // 1. Localisation.
  if (!in.left.empty() && in.left.type() == CV_8UC1) {
    const auto tf = std::chrono::steady_clock::now();
    FrameFeatures f = frontend_.extract(in.left);
    out.timings.frontend_ms = ms_since(tf);
    const auto tl = std::chrono::steady_clock::now();
    std::optional<std::pair<KeyframeId, SE3>> pred;
    if (last_match_)
      pred = std::make_pair(last_match_->first,
                            last_match_->second * T_o_c_last_match_.inverse() * T_o_c);
    out.localization = localizer_.localize(f, pred);
    out.timings.localize_ms = ms_since(tl);
    if (out.localization) {
      ++stats_.localizations;
      log().trace(
          "repeat t={:.1f}s: matched keyframe {} ({}/{} inliers, rms {:.2f} px), T_k_c t = "
          "({:.2f}, {:.2f}, {:.2f})",
          in.time_s, out.localization->keyframe.value, out.localization->inliers,
          out.localization->matches, out.localization->rms_px,
          out.localization->T_k_c.translation().x(), out.localization->T_k_c.translation().y(),
          out.localization->T_k_c.translation().z());
      goals_.rebuild(map_, T_o_r, out.localization->keyframe, out.localization->T_k_c);
      if (cfg_.expand_map) attach_pending(*out.localization);
      prev_match_ = out.localization;
      T_o_c_prev_match_ = T_o_c;
      last_match_ = std::make_pair(out.localization->keyframe, out.localization->T_k_c);
      T_o_c_last_match_ = T_o_c;
    } else if (cfg_.expand_map && prev_match_ && !in.right.empty()) {
      // A frame that matched nothing: keep it (with stereo 3D) until the next match places it.
      const Vec2 pos = T_o_c.translation().head<2>();
      if (!last_pending_pos_ || (pos - *last_pending_pos_).norm() >= cfg_.expansion_spacing_m) {
        frontend_.triangulate_stereo(f, in.left, in.right, camera_);
        Pending p{T_o_c, {}};
        for (size_t i = 0; i < f.size(); ++i)
          if (f.has_point(i)) {
            p.features.pixels.emplace_back(f.keypoints[i].x, f.keypoints[i].y);
            p.features.descriptors.push_back(f.descriptors[i]);
            p.features.points.push_back(f.points[i]);
          }
        if (p.features.size() >= 20) pending_.push_back(std::move(p)), last_pending_pos_ = pos;
      }
    }
  }

  // 2. Goals and planning.
  const auto tp = std::chrono::steady_clock::now();
  goals_.update(in.odom);
  planner_.prepare(*in.scan, laser_, remembered_points(T_o_r, in.time_s));
  {
    // Remember a thinned copy of this scan for the next cycles.
    auto pts = scan_points(*in.scan, laser_);
    std::vector<Vec2> thin;
    for (size_t i = 0; i < pts.size(); i += 3)
      if (pts[i].norm() < 2.0) thin.push_back(pts[i]);
    memory_.push_back({in.time_s, T_o_r, std::move(thin)});
  }
  // Goals inside obstacles (the route blocked by a new object) cannot be reached: track the
  // ones beyond instead.
  while (goals_.goals().size() > 1 && !goals_.goals().front().final &&
         planner_.goal_unreachable(goals_.in_robot_frame(in.odom, 1).front()))
    goals_.pop_front();
  out.goals = goals_.goals().size();
  const auto goals = goals_.in_robot_frame(in.odom, 3);
  if (goals_.only_final_left()) {
    const Vec2 g = goals.front();
    if (g.norm() < cfg_.planner.arrival_tolerance || (g.x() < 0 && g.norm() < 0.15)) {
      arrived_ = true;
      out.status = RepeatStatus::Arrived;
      out.message = "arrived at the route's end";
      last_v_ = last_w_ = 0;
      return finish(out, t0);
    }
  }
  PlanResult plan = planner_.select(goals, !goals_.empty() && goals_.goals().front().final);
  out.timings.plan_ms = ms_since(tp);
  if (goals.empty()) {
    // Never localised yet, or lost every goal: look around for a match, bounded in time.
    if (no_goals_since_ < 0) no_goals_since_ = in.time_s;
    if (in.time_s - no_goals_since_ > cfg_.lost_timeout_s)
      return give_up("no goal for too long: gave up");
    out.status = RepeatStatus::Recovering;
    out.message = "no goals: turning to find a match";
    out.w = cfg_.recovery_turn_rate;
    return finish(limit(out, dt), t0);
  }
  no_goals_since_ = -1;
  const bool near_goal_blocked = plan.branch == PlanBranch::NearGoal && plan.v == 0 && plan.w == 0;
  const bool blocked = near_goal_blocked || plan.branch == PlanBranch::Blocked;
  if (!blocked) blocked_since_ = -1;
  const bool blocked_onset = blocked && blocked_since_ < 0;
  if (blocked_onset) blocked_since_ = in.time_s;
  const bool blocked_too_long = blocked && in.time_s - blocked_since_ > cfg_.recovery_timeout_s;
  if (near_goal_blocked) {
    if (blocked_too_long) return give_up("the way to the goal stayed blocked: gave up");
    out.status = RepeatStatus::Recovering;
    out.message = "way to the near goal blocked: waiting";
  } else if (plan.branch == PlanBranch::Blocked) {
    if (blocked_onset) {
      // Latch the turning direction (towards the goal's side) so the recovery does not dither.
      recovery_dir_ = goals.front().y() >= 0 ? 1.0 : -1.0;
      log().debug("repeat: blocked; clearance {:.2f} m; candidates:\n{}",
                  planner_.grid().clearance(Vec2::Zero()), planner_.dump());
    }
    if (blocked_too_long) return give_up("no feasible candidate within the recovery time: gave up");
    // Recovery: stop, then rotate in place towards the goal side looking for a free direction;
    // when even rotating would touch something, back off slowly the way we came.
    out.status = RepeatStatus::Recovering;
    out.v = 0;
    if (!planner_.can_rotate() && in.time_s - blocked_since_ < 2.0) {
      // No rear sensing: back off briefly only, along the way we came.
      out.message = "blocked and too close to rotate: backing off";
      out.v = -0.05;
    } else {
      out.message = "blocked: rotating in place";
      out.w = recovery_dir_ * cfg_.recovery_turn_rate;
    }
  } else {
    out.v = plan.v;
    out.w = plan.w;
  }
  if (plan.branch == PlanBranch::NearGoal && out.message.empty()) out.message = "near goal";
  return finish(limit(out, dt), t0);
}

}  // namespace retrace
