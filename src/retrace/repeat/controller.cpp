#include "retrace/repeat/controller.hpp"

#include "retrace/common/log.hpp"

#include <algorithm>

namespace retrace {

const char* to_string(RepeatStatus s) {
  switch (s) {
    case RepeatStatus::Localising:
      return "localising";
    case RepeatStatus::Following:
      return "following";
    case RepeatStatus::Detouring:
      return "detouring";
    case RepeatStatus::Waiting:
      return "waiting";
    case RepeatStatus::GivingWay:
      return "giving-way";
    case RepeatStatus::Recovering:
      return "recovering";
    case RepeatStatus::Arrived:
      return "arrived";
    case RepeatStatus::Blocked:
      return "blocked";
    case RepeatStatus::Lost:
      return "lost";
  }
  return "?";
}

bool is_final(RepeatStatus s) {
  return s == RepeatStatus::Arrived || s == RepeatStatus::Blocked || s == RepeatStatus::Lost;
}

namespace {
/// A config given in code is checked like a loaded one, before any grid is sized from it.
RepeatConfig checked(RepeatConfig cfg) {
  validate_tree(cfg, "repeat config");
  return cfg;
}

/// A laser geometry no laser has (range_min above range_max, a zero increment) would read every
/// return as free space: refused here too, whoever built it.
const LaserGeometry& checked(const LaserGeometry& laser) {
  validate_laser_geometry(laser, ConfigCheck("repeat laser geometry", "laser."));
  return laser;
}
}  // namespace

RepeatController::RepeatController(const Map& map, const LaserGeometry& laser, RepeatConfig cfg)
    : map_(map),
      laser_(checked(laser)),
      cfg_(checked(std::move(cfg))),
      goals_(cfg_.goals),
      planner_(cfg_.planner),
      world_(laser_, cfg_.obstacles, cfg_.movers, cfg_.standing_mover_s, cfg_.parked,
             {cfg_.planner.unknown_gap_deg * M_PI / 180, cfg_.planner.unknown_range_m,
              cfg_.planner.footprint()}),
      detour_planner_(cfg_.detour, cfg_.planner.footprint()),
      lanes_(cfg_.crossings) {}

void RepeatController::Timers::shift(double dt) {
  for (double* t : {&mode_since, &no_goals_since, &no_path_since, &clear_since, &detour_since,
                    &last_plan, &people_since, &hold_since, &aside_changed})
    if (*t >= 0) *t += dt;
}

double RepeatController::route_progress() const {
  if (mode_ == RepeatStatus::Arrived) return 1.0;
  return map_.size() <= 1 ? 0.0
                          : std::min(1.0, static_cast<double>(goals_.progress()) /
                                              static_cast<double>(map_.size() - 1));
}

std::pair<size_t, size_t> RepeatController::match_bounds() const {
  const size_t back = static_cast<size_t>(std::max(0, cfg_.localizer.window_back));
  const size_t lo = goals_.progress() > back ? goals_.progress() - back : 0;
  size_t hi = std::min(map_.size() - 1, lo);
  for (double along = 0; hi + 1 < map_.size() && along < 1.5 * cfg_.goals.horizon_m; ++hi)
    along += map_.keyframes()[hi + 1].T_prev_this.translation().norm();
  return {lo, hi};
}

// ---------------------------------------------------------------------------------------------
// One cycle: perceive, assess, decide, command.

ControlOutput RepeatController::step(const Pose2& T_o_r, const LaserScan* scan,
                                     const std::optional<Localization>& match, double time_s,
                                     const std::optional<Pose2>& T_o_r_scan) {
  // Missing sensors, a scan that measured (almost) nothing or a broken pose: safe stop, never a
  // crash.
  const double measured = scan ? measured_fraction(*scan, laser_) : 0;
  if (!T_o_r.finite()) return stand(time_s, "non-finite odometry: stopped");
  if (!scan) return stand(time_s, "laser scan missing: stopped");
  if (measured < cfg_.min_scan_measured_fraction)
    return stand(time_s, fmt::format("laser scan of {} beams, {:.0f} % of them measured "
                                     "(min_scan_measured_fraction {:.0f} %): stopped",
                                     scan->ranges.size(), 100 * measured,
                                     100 * cfg_.min_scan_measured_fraction));
  double dt = 0;
  ControlOutput out = open_cycle(time_s, dt);
  if (is_final(mode_)) return out;
  if (cfg_.known_ground_only) {
    const double turned = last_odom_ ? std::abs(wrap_angle(T_o_r.yaw - last_odom_->yaw)) : 0;
    known_.add(T_o_r, footprint(), time_s);
    sweep_known_ = known_.turn_sweep_known(T_o_r, footprint(), time_s);
    blind_turn_rad_ = sweep_known_ ? 0 : blind_turn_rad_ + turned;
  }
  const double stepped =
      last_odom_ ? std::hypot(T_o_r.x - last_odom_->x, T_o_r.y - last_odom_->y) : 0;
  stats_.driven_m += stepped;
  if (matches_ > 0) stats_.unmatched_m += stepped;
  stats_.longest_unmatched_m = std::max(stats_.longest_unmatched_m, stats_.unmatched_m);
  last_odom_ = T_o_r;
  if (match) {
    stats_.unmatched_m = 0;
    ++matches_;
    goals_.rebuild(map_, T_o_r.to_se3(), match->keyframe, match->T_k_c);
  }
  perceive(*scan, T_o_r, T_o_r_scan && T_o_r_scan->finite() ? *T_o_r_scan : T_o_r, time_s);
  const Facts facts = assess(T_o_r);
  decide(facts, T_o_r, time_s);
  switch (mode_) {
    case RepeatStatus::Localising:
      command_localising(out);
      break;
    case RepeatStatus::Following:
      command_following(facts, out);
      break;
    case RepeatStatus::Detouring:
      command_detouring(T_o_r, out);
      break;
    case RepeatStatus::Waiting:
      command_waiting(facts, out);
      break;
    case RepeatStatus::GivingWay:
      command_giving_way(T_o_r, time_s, out);
      break;
    case RepeatStatus::Recovering:
      command_recovering(time_s, out);
      break;
    default:
      out.v = out.w = 0;
  }
  out.status = mode_;
  out.message = reason_;
  out.goals = goals_.goals().size();
  return limit(out, dt);
}

ControlOutput RepeatController::open_cycle(double time_s, double& dt) {
  dt = last_time_ < 0 ? cfg_.first_step_dt_s : std::max(0.0, time_s - last_time_);
  last_time_ = time_s;
  ControlOutput out;
  out.status = mode_;
  out.goals = goals_.goals().size();
  out.message = reason_;
  return out;
}

ControlOutput RepeatController::stand(double time_s, std::string why) {
  double dt = 0;
  ControlOutput out = open_cycle(time_s, dt);
  if (is_final(mode_)) return out;
  // A dropout does not count against the mode's timers: they resume where they were.
  timers_.shift(dt);
  last_v_ = last_w_ = 0;
  out.message = std::move(why);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Perception: moving obstacles, the rolling obstacle map, the planner's grid.

void RepeatController::perceive(const LaserScan& scan, const Pose2& T_o_r, const Pose2& T_o_r_scan,
                                double now) {
  // A scan is placed where it was taken. A late scan placed at the pose now would shift every
  // obstacle by the way driven since and turn it by the turn since: a static one would seem to
  // move with the robot, and the room ahead would look longer than it is.
  world_.update(scan, T_o_r_scan, now);
  if (cfg_.known_ground_only) known_.add_scan(scan, laser_, T_o_r_scan, now);
  const bool same =
      T_o_r_scan.x == T_o_r.x && T_o_r_scan.y == T_o_r.y && T_o_r_scan.yaw == T_o_r.yaw;
  LaserGeometry laser_now = laser_;  // the laser where it was then, seen from the robot now
  if (!same)
    laser_now.T_robot_laser = Pose2::from_se3(T_o_r.to_se3().inverse() * T_o_r_scan.to_se3() *
                                              laser_.T_robot_laser.to_se3());
  // The planner sees the scan, the remembered static obstacles and where each moving obstacle
  // will be over the next second.
  planner_.prepare(scan, laser_now, world_.planner_points(T_o_r, cfg_.planner.grid_extent * 1.5));
}

bool RepeatController::route_ahead_blocked(const std::vector<Vec2>& goals_r) const {
  // Static obstacles only (moving ones are waited for), with the robot's minimum clearance.
  return world_.route_blocked(last_odom_.value_or(Pose2{}), goals_r, footprint().touch_clearance(),
                              cfg_.route_check_m);
}

double RepeatController::worst_ttc(double v, double w,
                                   const std::vector<MovingObstacle>& movers_r) const {
  double worst = -1;
  const double clearance = footprint().circumscribed_radius() + cfg_.people_margin_m;
  for (const auto& r : movers_r) {
    const double t = time_to_conflict(r, v, w, clearance, cfg_.stop_ttc_s + 1.0);
    if (t >= 0 && (worst < 0 || t < worst)) worst = t;
  }
  return worst;
}

RepeatController::Facts RepeatController::assess(const Pose2& T_o_r) {
  PruneRules rules;
  // A detour points away from the goals on purpose, also while it waits for a person to pass.
  rules.scope = mode_ != RepeatStatus::Detouring && !detour_ && !aside_;
  // Aside, what covers the goals is the mover we let pass: they are free again once it has.
  if (!aside_) rules.unreachable = [this](const Vec2& g) { return planner_.goal_unreachable(g); };
  goals_.prune(T_o_r, rules);
  Facts f;
  f.have_goals = !goals_.empty();
  const std::vector<Vec2> goals_r = goals_.in_robot_frame(T_o_r, 3);
  const std::vector<MovingObstacle> movers_r = world_.movers_in_robot_frame(T_o_r);
  for (const auto& c : planner_.candidates()) f.arcs_free |= c.feasible;
  if (f.have_goals) {
    if (goals_.only_final_left()) {
      const Vec2& g = goals_r.front();
      f.arrived = g.norm() < cfg_.planner.arrival_tolerance ||
                  (g.x() < 0 && g.norm() < cfg_.arrival_overshoot_m);
    }
    planner_.set_movers(movers_r);
    f.follow = planner_.select(goals_r, goals_.goals().front().final);
    const std::vector<Vec2> ahead_r = goals_.in_robot_frame(T_o_r, 64);
    f.route_blocked = route_ahead_blocked(ahead_r);
    if (cfg_.parked.berth_m > 0)
      f.parked_near =
          world_
              .parked_on_route(T_o_r, ahead_r, footprint().touch_clearance() + cfg_.parked.berth_m,
                               cfg_.route_check_m)
              .has_value();
  }
  // Against moving obstacles: the motion we would make, and standing still.
  const double v = f.follow.v > 0 ? f.follow.v : cfg_.planner.speed;
  f.ttc_go = worst_ttc(v, f.follow.v > 0 ? f.follow.w : 0.0, movers_r);
  f.ttc_stand = worst_ttc(0, 0, movers_r);
  f.ttc_back = worst_ttc(-cfg_.backoff_speed, 0, movers_r);
  return f;
}

Berth RepeatController::parked_berth() const {
  Berth b{{}, cfg_.parked.berth_m, cfg_.parked.berth_weight};
  for (const ParkedObject& o : world_.parked()) {
    b.points_o.push_back(o.position_o);
    for (int k = 0; k < 16; ++k) {
      const double a = k * M_PI / 8;
      b.points_o.push_back(o.position_o + o.radius * Vec2(std::cos(a), std::sin(a)));
    }
  }
  return b;
}

size_t RepeatController::first_goal_past_parked() const {
  const double reach = footprint().touch_clearance() + cfg_.parked.berth_m;
  size_t first = 0;
  const auto& goals = goals_.goals();
  for (size_t i = 0; i < goals.size(); ++i)
    for (const ParkedObject& o : world_.parked())
      if ((goals[i].position_o - o.position_o).norm() < o.radius + reach) first = i + 1;
  return first;
}

bool RepeatController::detour_replan_due(double now) const {
  return !detour_ || now - timers_.last_plan >= cfg_.detour.replan_period_s ||
         mode_ != RepeatStatus::Detouring;
}

bool RepeatController::decide_pass_wide(const Pose2& T_o_r, double now) {
  using S = RepeatStatus;
  if (detour_replan_due(now)) {
    // Not to the final goal: where the route ends just past a parked object the robot must stop
    // on the goal, and a detour that ends on it comes in at an angle, off the taught line; it
    // drives the route there with the usual clearance.
    const size_t first = first_goal_past_parked();
    if (first >= goals_.goals().size() || goals_.goals()[first].final ||
        !plan_detour(T_o_r, now, first))
      return false;
  }
  if (!detour_) return false;
  if (mode_ != S::Detouring) {
    timers_.detour_since = now, ++stats_.detours;
    if (log().should_log(spdlog::level::debug)) {
      std::string objects;
      for (const ParkedObject& o : world_.parked())
        objects +=
            fmt::format(" ({:.2f}, {:.2f}) r {:.2f}", o.position_o.x(), o.position_o.y(), o.radius);
      log().debug("repeat t={:.1f}s: passing a parked object wide, {:.1f} m; parked:{}", now,
                  detour_->length_m, objects);
    }
  }
  enter(S::Detouring, now, "passing a parked object wide");
  return true;
}

bool RepeatController::plan_detour(const Pose2& T_o_r, double now, size_t first) {
  timers_.last_plan = now;
  const Vec2 robot(T_o_r.x, T_o_r.y);
  const auto obstacles = world_.memory().points_odom(robot, cfg_.detour.extent_m * 1.5);
  std::vector<Vec2> goals_o, route_o;
  if (goals_.last_passed()) route_o.push_back(*goals_.last_passed());
  route_o.push_back(robot);
  for (const auto& g : goals_.goals()) goals_o.push_back(g.position_o);
  route_o.insert(route_o.end(), goals_o.begin(), goals_o.end());
  auto path = detour_planner_.plan(obstacles, robot, route_o, goals_o, first, parked_berth());
  if (!path) {
    if (log().should_log(spdlog::level::trace)) {
      std::string near;
      for (const Vec2& o : obstacles)
        if ((o - robot).norm() < 3.0) near += fmt::format(" ({:.2f},{:.2f})", o.x(), o.y());
      log().trace("repeat t={:.1f}s: no detour from ({:.2f}, {:.2f}); obstacles within 3 m:{}", now,
                  robot.x(), robot.y(), near);
    }
    detour_.reset();
    return false;
  }
  log().trace(
      "repeat t={:.1f}s: detour to goal {} at ({:.2f}, {:.2f}), {:.1f} m, {} obstacle cells", now,
      goals_.goals()[path->target].index, path->points_o.back().x(), path->points_o.back().y(),
      path->length_m, obstacles.size());
  goals_.skip_to(path->target);  // the goals before the target are behind the obstacle
  path->target = 0;
  detour_ = std::move(path);
  return true;
}

// ---------------------------------------------------------------------------------------------
// Transitions: every mode change is decided here.

void RepeatController::start_no_path(const Pose2& T_o_r, double now) {
  if (timers_.no_path_since >= 0) return;
  timers_.no_path_since = now;
  no_path_anchor_ = {{T_o_r.x, T_o_r.y}, goals_.progress()};
}

void RepeatController::clear_no_path(const Pose2& T_o_r) {
  // A way that opens for a moment (a gap in the scan, an obstacle not yet fully seen) does not
  // reset the blocked timer: only real progress does, a goal passed or a metre driven.
  if (timers_.no_path_since < 0) return;
  const bool moved = (Vec2(T_o_r.x, T_o_r.y) - no_path_anchor_.first).norm() > 1.0;
  if (moved || goals_.progress() > no_path_anchor_.second) timers_.no_path_since = -1;
}

void RepeatController::enter(RepeatStatus m, double now, std::string why) {
  if (m != RepeatStatus::GivingWay) {
    aside_.reset(), passing_.clear(), frozen_.clear();
  }
  if (m != mode_) {
    log().debug("repeat t={:.1f}s: {} -> {}: {}", now, to_string(mode_), to_string(m), why);
    mode_ = m;
    timers_.mode_since = now;
  }
  reason_ = std::move(why);
}

void RepeatController::decide(const Facts& f, const Pose2& T_o_r, double now) {
  using S = RepeatStatus;
  if (f.arrived) return enter(S::Arrived, now, "arrived at the route's end");
  if (!f.have_goals) {
    detour_.reset();
    if (timers_.no_goals_since < 0) timers_.no_goals_since = now;
    if (now - timers_.no_goals_since > cfg_.lost_timeout_s)
      return enter(S::Lost, now,
                   fmt::format("no goal for {:.0f} s: lost", now - timers_.no_goals_since));
    return enter(
        S::Localising, now,
        matches_ == 0 ? "looking for a first match" : "every goal lost: looking for a match");
  }
  timers_.no_goals_since = -1;

  // Moving obstacles first: out of the way of one that comes at us; never drive into one; stop,
  // wait while it crosses, go when clear.
  if (cfg_.give_way && decide_give_way(f, T_o_r, now)) return;
  if (decide_crossing_hold(T_o_r, now)) return;
  bool standing_ahead = false;
  if (decide_keep_back(T_o_r, now, &standing_ahead)) return;
  if (f.ttc_go >= 0 && f.ttc_go < cfg_.stop_ttc_s) {
    timers_.clear_since = -1;
    if (!waiting_for_people_) {
      ++stats_.waits, timers_.people_since = now;
      for (const auto& m : world_.movers())
        log().debug(
            "repeat t={:.1f}s: moving obstacle {} at ({:.2f}, {:.2f}) (robot frame), "
            "{:.2f} m/s, radius {:.2f}",
            now, m.id, to_robot_frame(T_o_r, m.position_o).x(),
            to_robot_frame(T_o_r, m.position_o).y(), m.velocity_o.norm(), m.radius);
    }
    waiting_for_people_ = true;
    if (now - timers_.people_since > cfg_.max_wait_s)
      return enter(S::Blocked, now, "moving obstacles kept the way blocked: stopped");
    return enter(S::Waiting, now, "a moving obstacle is crossing our way: waiting");
  }
  if (waiting_for_people_) {
    if (timers_.clear_since < 0) timers_.clear_since = now;
    if (now - timers_.clear_since < cfg_.wait_clear_s) return;  // stay until clear for a while
    waiting_for_people_ = false;
  }

  // The way along the route: detour around what blocks it, or wait and then give up.
  if (mode_ == S::Detouring && now - timers_.detour_since > cfg_.detour.max_duration_s)
    return enter(
        S::Blocked, now,
        fmt::format("the detour took longer than {:.0f} s: stopped", cfg_.detour.max_duration_s));
  // Blocked by a mover that stopped: no detour close beside it (it may set off); the planner
  // takes the robot up to the gap, and decide_keep_back() holds it there.
  if (f.route_blocked && !standing_ahead) {
    if (detour_replan_due(now) || !f.arcs_free) plan_detour(T_o_r, now);
    if (!detour_) {
      start_no_path(T_o_r, now);
      if (now - timers_.no_path_since > cfg_.blocked_timeout_s)
        return enter(S::Blocked, now,
                     fmt::format("no path to any goal for {:.0f} s: the route is blocked",
                                 now - timers_.no_path_since));
      return enter(S::Waiting, now, "no path around the obstacle: waiting");
    }
    clear_no_path(T_o_r);
    if (mode_ != S::Detouring) {
      timers_.detour_since = now, ++stats_.detours;
      log().debug("repeat t={:.1f}s: detour of {:.1f} m planned", now, detour_->length_m);
    }
    return enter(S::Detouring, now, "route blocked: detouring");
  }
  if (f.parked_near && !standing_ahead && decide_pass_wide(T_o_r, now)) return;
  detour_.reset();  // the way ahead is free again: back on the route

  // Following, unless no arc is free (too close to something) or the near goal is walled off.
  if (f.follow.branch == PlanBranch::Blocked) {
    if (mode_ != S::Recovering) {
      const auto g = goals_.in_robot_frame(T_o_r, 1);
      recovery_dir_ = g.empty() || g.front().y() >= 0 ? 1.0 : -1.0;
      log().debug("repeat: no free arc; clearance {:.2f} m; candidates:\n{}",
                  planner_.grid().clearance(Vec2::Zero()), planner_.dump());
    }
    if (mode_ == S::Recovering && now - timers_.mode_since > cfg_.recovery_timeout_s)
      return enter(S::Blocked, now, "no free arc within the recovery time: stopped");
    return enter(S::Recovering, now, "no free arc: recovering");
  }
  if (f.follow.branch == PlanBranch::NearGoal && !f.follow.way_free) {
    start_no_path(T_o_r, now);
    if (now - timers_.no_path_since > cfg_.blocked_timeout_s)
      return enter(S::Blocked, now, "the way to the last goal stayed blocked: stopped");
    return enter(S::Waiting, now, "the way to the near goal is blocked: waiting");
  }
  clear_no_path(T_o_r);
  enter(S::Following, now,
        f.follow.branch == PlanBranch::NearGoal ? "near goal" : "following the goal list");
}

std::vector<Vec2> RepeatController::route_ahead(const Pose2& T_o_r) const {
  std::vector<Vec2> route{{T_o_r.x, T_o_r.y}};
  for (const auto& g : goals_.goals()) route.push_back(g.position_o);
  return route;
}

bool RepeatController::decide_keep_back(const Pose2& T_o_r, double now, bool* standing_ahead) {
  const double gap = cfg_.standing_mover_gap_m;
  if (gap <= 0) return false;
  const std::vector<Vec2> route = route_ahead(T_o_r);
  const double clearance = footprint().touch_clearance(), reach = std::max(cfg_.route_check_m, gap);
  // Trailing one that goes our way: as far back, since it may stop and turn at any moment.
  std::vector<MovingObstacle> going_our_way;
  if (route.size() > 1)
    for (const MovingObstacle& f : world_.fitted_movers())
      if (f.velocity_o.dot(route[1] - route[0]) > 0) going_our_way.push_back(f);
  if (first_contact_on_route(route, going_our_way, clearance, gap)) {
    enter(RepeatStatus::Waiting, now, "a mover ahead goes our way: keeping back");
    return true;
  }
  const auto at = world_.standing().first_on_route(route, clearance, reach + 0.5);
  if (!at) return false;
  *standing_ahead = true;
  if (*at >= gap) return false;
  // Nearer than the gap: back away along the way we came (limit() keeps the rear free).
  // After standing_mover_s it is forgotten, and detoured or waited for as any obstacle.
  if (*at < gap - 0.2) escape_v_ = -cfg_.backoff_speed;
  enter(RepeatStatus::Waiting, now, "a mover stopped on the route ahead: keeping back");
  return true;
}

double time_to_travel(double v0, double d, double v_max, double accel) {
  double t = 0;
  if (v0 < 0) {  // going the other way: stop first, and come back over the braking distance
    t = -v0 / accel;
    d += v0 * v0 / (2 * accel);
    v0 = 0;
  }
  v0 = std::min(v0, v_max);
  const double accel_m = (v_max * v_max - v0 * v0) / (2 * accel);
  if (d <= accel_m) return t + (-v0 + std::sqrt(v0 * v0 + 2 * accel * d)) / accel;
  return t + (v_max - v0) / accel + (d - accel_m) / v_max;
}

bool RepeatController::decide_crossing_hold(const Pose2& T_o_r, double now) {
  const std::vector<Vec2> route = route_ahead(T_o_r);
  lanes_.update(world_.fitted_movers(), route, now);
  escape_v_ = 0;
  // Caught inside a lane as its mover comes (it was never seen moving before the robot came
  // beside it): out of the band the faster way, at the base's limit; standing is the worst.
  const double robot_r = footprint().circumscribed_radius();
  if (const auto x = lanes_.escape(route, T_o_r.yaw, robot_r, 3.0, now)) {
    const double v = cfg_.planner.max_v, a = cfg_.planner.max_accel;
    // Driving on, the robot is on its way out ahead already; backing, it must stop first.
    const double ahead_s = time_to_travel(last_v_, x->forward_m, v, a);
    const double back_s = time_to_travel(-last_v_, x->backward_m, v, a);
    const bool back = back_s < ahead_s && rear_free();
    const double out_s = back ? back_s : ahead_s;
    if (out_s < 4.0) {
      escape_v_ = back ? -v : v;
      log().debug(
          "repeat t={:.1f}s: inside a crossing lane, its mover in {:.1f} s: out {} ({:.2f} m)", now,
          x->mover_in_s, back ? "backwards" : "ahead", back ? x->backward_m : x->forward_m);
      enter(RepeatStatus::Waiting, now, "a mover comes at us in its lane: getting out of it");
      return true;
    }
  }
  const auto hold = lanes_.check(route, robot_r, cfg_.planner.speed, now);
  // Held once the lane is as close as the robot needs to stop (a cycle at this speed, braking,
  // a margin): it never stops inside the lane's band.
  const double v = std::max(0.0, last_v_);
  const double stop_m = v * v / (2 * cfg_.planner.max_accel) + v * 0.2 + 0.1;
  if (!hold || hold->entry_m > stop_m) {
    timers_.hold_since = -1;
    return false;
  }
  if (timers_.hold_since < 0) {
    timers_.hold_since = now;
    const auto& l = lanes_.lanes()[hold->lane];
    log().debug(
        "repeat t={:.1f}s: holding {:.2f} m before a crossing lane: its mover could be in our way "
        "in {:.1f} s, crossing takes {:.1f} s ({}, {:.2f} m/s, shortest pause {:.1f} s, radius "
        "{:.2f} m, {:.2f} m seen)",
        now, hold->entry_m, hold->mover_in_s, hold->need_s, l.moving ? "moving" : "standing",
        l.speed, l.min_pause_s, l.radius, l.seen_radius);
  }
  if (now - timers_.hold_since > cfg_.max_wait_s) {
    enter(RepeatStatus::Blocked, now, "a mover kept crossing our way: stopped");
    return true;
  }
  enter(RepeatStatus::Waiting, now, "a mover crosses our way ahead: waiting before its lane");
  return true;
}

// ---------------------------------------------------------------------------------------------
// Commands, one function per mode.

void RepeatController::command_localising(ControlOutput& out) {
  // Look around for a match, in place, where turning is safe.
  out.v = 0;
  out.w = planner_.can_rotate() ? cfg_.recovery_turn_rate : 0.0;
}

void RepeatController::command_following(const Facts& f, ControlOutput& out) {
  out.v = f.follow.v;
  out.w = f.follow.w;
}

void RepeatController::command_detouring(const Pose2& T_o_r, ControlOutput& out) {
  // A cycle whose decision kept the mode but dropped the path (the way is to be clear for a
  // while first): stand.
  if (!detour_) {
    out.v = out.w = 0;
    return;
  }
  std::vector<Vec2> carrots = detour_planner_.carrots(*detour_, {T_o_r.x, T_o_r.y});
  for (Vec2& c : carrots) c = to_robot_frame(T_o_r, c);
  const PlanResult p = planner_.select(carrots, false);
  out.v = p.v;
  out.w = p.w;
  if (p.branch != PlanBranch::Blocked) return;
  if (planner_.can_rotate())  // face the path again
    out.w = (carrots.empty() || carrots.front().y() >= 0 ? 1.0 : -1.0) * cfg_.recovery_turn_rate;
  else if (rear_free())  // too close to turn: make room, slowly, the way we came
    out.v = -cfg_.recovery_backoff_speed;
}

void RepeatController::command_waiting(const Facts& f, ControlOutput& out) {
  out.v = out.w = 0;
  if (escape_v_ != 0) {  // out of a crossing lane, straight (limit() keeps it off obstacles)
    out.v = escape_v_;
    return;
  }
  // Something comes at us while we stand: make room if the way back is free and backing away
  // meets it later than standing would.
  const bool stand_unsafe = f.ttc_stand >= 0 && f.ttc_stand < cfg_.backoff_ttc_s;
  const bool back_better = f.ttc_back < 0 || f.ttc_back > f.ttc_stand;
  if (stand_unsafe && back_better && rear_free()) out.v = -cfg_.backoff_speed;
}

void RepeatController::command_recovering(double now, ControlOutput& out) {
  const RecoveryCommand c = recovery_command(cfg_.recovery(), planner_.can_rotate(), rear_free(),
                                             now - timers_.mode_since, recovery_dir_);
  out.v = c.v, out.w = c.w;
}

bool RepeatController::rear_free() const {
  const Pose2 pose = last_odom_.value_or(Pose2{});
  // Nothing remembered there, and the ground known: the robot came over it, or the laser saw it.
  return world_.rear_free(pose, footprint()) &&
         (!cfg_.known_ground_only || known_.behind_known(pose, footprint(), 0.1, last_time_));
}

ControlOutput RepeatController::limit(ControlOutput out, double dt) {
  // Command limits: speed, rate, and never into an inflated obstacle, forwards or backwards.
  const auto& p = cfg_.planner;
  if (!std::isfinite(out.v) || !std::isfinite(out.w)) out.v = out.w = 0;
  out.v = std::clamp(out.v, -p.max_v, p.max_v);
  out.w = std::clamp(out.w, -p.max_w, p.max_w);
  // A turn whose centre lies within the body sweeps the rear corners over ground the forward
  // laser cannot see now: only over known ground. Else the robot moves off forwards first, where
  // the front is free (checked below): a robot docked with its back to a wall.
  const bool on_the_spot =
      out.w != 0 && std::abs(out.v) < footprint().half_width() * std::abs(out.w);
  const double next_turn =
      std::min(std::abs(out.w), std::abs(last_w_) + p.max_angular_accel * dt) * dt;
  const bool move_off = cfg_.known_ground_only && on_the_spot && !sweep_known_ &&
                        blind_turn_rad_ + next_turn > cfg_.blind_turn_rad;
  if (move_off) {
    out.v = cfg_.move_off_speed, out.w = 0;
    out.message = "moving off before turning: the ground behind the robot is not known";
  }
  if (dt > 0) {
    out.v = last_v_ + std::clamp(out.v - last_v_, -p.max_accel * dt, p.max_accel * dt);
    out.w =
        last_w_ + std::clamp(out.w - last_w_, -p.max_angular_accel * dt, p.max_angular_accel * dt);
  } else {
    // A time that does not advance (a repeated or zero stamp): braking, never speeding up.
    out.v = std::clamp(out.v, std::min(0.0, last_v_), std::max(0.0, last_v_));
    out.w = std::clamp(out.w, std::min(0.0, last_w_), std::max(0.0, last_w_));
  }
  const double la = cfg_.safety_lookahead_s;
  if (out.v > 0 && planner_.pose_blocked({std::max(0.05, out.v * la), 0, out.w * la})) {
    out.v = 0;
    if (move_off)
      out.message =
          "standing: the ground behind the robot is not known and the way ahead is not free";
  }
  if (out.v < 0 && !rear_free()) out.v = 0;
  last_v_ = out.v;
  last_w_ = out.w;
  return out;
}

void RepeatConfig::validate(const ConfigCheck& c) const {
  c.in_range("expansion_spacing_m", expansion_spacing_m, 0, 1000);
  c.in_range("expansion_min_features", expansion_min_features, 0, 100000);
  c.in_range("expansion_max_correction_m", expansion_max_correction_m, 0, 100);
  c.in_range("expansion_drift_per_m", expansion_drift_per_m, 0, 1);
  c.in_range("expansion_cap_per_keyframe", expansion_cap_per_keyframe, 0, 100000);
  c.in_range("hidden_view_fraction", hidden_view_fraction, 0, 1);
  c.in_range("recovery_timeout_s", recovery_timeout_s, 0.1, 1e6);
  c.in_range("recovery_turn_rate", recovery_turn_rate, 0.01, 20);
  c.in_range("recovery_backoff_s", recovery_backoff_s, 0, 1000);
  c.in_range("recovery_backoff_speed", recovery_backoff_speed, 0, 10);
  c.in_range("move_off_speed", move_off_speed, 0, 10);
  c.in_range("blind_turn_rad", blind_turn_rad, 0, 2 * M_PI);
  c.in_range("lost_timeout_s", lost_timeout_s, 0.1, 1e6);
  c.in_range("blocked_timeout_s", blocked_timeout_s, 0.1, 1e6);
  c.in_range("route_check_m", route_check_m, 0, 1000);
  c.in_range("stop_ttc_s", stop_ttc_s, 0, 1000);
  c.in_range("backoff_ttc_s", backoff_ttc_s, 0, 1000);
  c.in_range("backoff_speed", backoff_speed, 0, 10);
  c.in_range("wait_clear_s", wait_clear_s, 0, 1e6);
  c.in_range("max_wait_s", max_wait_s, 0.1, 1e6);
  c.in_range("people_margin_m", people_margin_m, 0, 100);
  c.in_range("give_way_heading_deg", give_way_heading_deg, 0, 45);
  c.in_range("give_way_ttc_s", give_way_ttc_s, 0, 100);
  c.in_range("give_way_margin_m", give_way_margin_m, 0, 10);
  c.in_range("give_way_max_path_m", give_way_max_path_m, 0.1, 20);
  c.in_range("standing_mover_gap_m", standing_mover_gap_m, 0, 20);
  c.in_range("standing_mover_s", standing_mover_s, 0, 1e6);
  c.in_range("arrival_overshoot_m", arrival_overshoot_m, 0, 100);
  c.in_range("safety_lookahead_s", safety_lookahead_s, 0, 100);
  c.in_range("first_step_dt_s", first_step_dt_s, 0.001, 10);
  c.in_range("min_scan_measured_fraction", min_scan_measured_fraction, 0, 1);
  c.in_range("blank_image_structure", blank_image_structure, 0, 255);
  c.in_range("blank_image_timeout_s", blank_image_timeout_s, 0, 1e6);
  c.in_range("blank_near_m", blank_near_m, 0, 100);
  c.in_range("mount_tolerance_m", mount_tolerance_m, 0, 100);
  c.in_range("mount_tolerance_deg", mount_tolerance_deg, 0, 180);
}

}  // namespace retrace
