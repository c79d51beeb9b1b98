// RepeatController, GivingWay: pulling aside out of the band a mover that does not stop sweeps
// (a cart pushed blind down a corridor), standing there while it passes, and back to the route.
// The swept bands, the lines they are frozen on while the robot waits, the movers tracked past
// it out of the laser's view, and the place aside.
#include "retrace/common/log.hpp"
#include "retrace/repeat/controller.hpp"

#include <algorithm>

namespace retrace {

namespace {

/// Within this of straight ahead (or of straight behind, backing) the robot drives to its place
/// aside at once; further round, it turns in place first.
constexpr double kStraightRad = 1.0;

/// Late and driving on, a place within this of straight ahead is driven to on an arc (a little
/// past square to the side: an arc still gets there sooner than stopping to turn in place).
constexpr double kArcRad = M_PI / 2 + 0.2;

/// The band a mover at `m` moving at `v` sweeps, `dt` after it was seen: over `horizon_s` when
/// it goes away from the robot; when it comes towards it, however slowly, the whole way to it
/// and a metre past (not more: a heading error grows with the distance it is carried over).
SweptPath swept_by(const MovingObstacle& m, const Vec2& v, double dt, double horizon_s,
                   const Vec2& robot, double robot_r, double spread) {
  const Vec2 p = m.position_o + v * dt;
  const double speed = v.norm(), half_width = m.radius + robot_r;
  double length = speed * horizon_s;
  if (speed > 1e-3) {
    const double along = (robot - p).dot(v) / speed;
    if (along > 0) length = along + half_width + 1.0;
  }
  const Vec2 dir = speed > 1e-3 ? Vec2(v / speed) : Vec2(Vec2::Zero());
  return {p, p + dir * length, half_width, spread};
}

}  // namespace

std::vector<SweptPath> RepeatController::live_swept_paths(double horizon_s,
                                                          const Vec2& robot) const {
  std::vector<SweptPath> out;
  const double robot_r = give_way_radius();
  const double spread = std::tan(cfg_.give_way_heading_deg * M_PI / 180);
  for (MovingObstacle f : world_.fitted_movers()) {
    const auto frozen = frozen_.find(f.id);
    if (frozen == frozen_.end()) continue;
    // Its radius as when we decided: seen near, a box shows two faces and its extent grows to
    // the diagonal, while what it sweeps does not.
    f.radius = frozen->second.radius;
    const Vec2& dir = frozen->second.dir;
    out.push_back(swept_by(f, dir * std::max(0.0, f.velocity_o.dot(dir)), 0, horizon_s, robot,
                           robot_r, spread));
  }
  return out;
}

std::vector<SweptPath> RepeatController::give_way_paths(double now, const Vec2& robot) const {
  const double horizon = cfg_.give_way_ttc_s + 2.0;
  std::vector<SweptPath> out = swept_paths(horizon, now, robot);
  if (mode_ != RepeatStatus::GivingWay) return out;
  for (const SweptPath& s : live_swept_paths(horizon, robot)) out.push_back(s);
  return out;
}

std::vector<SweptPath> RepeatController::swept_paths(double horizon_s, double now,
                                                     const Vec2& robot) const {
  std::vector<SweptPath> out;
  const double robot_r = give_way_radius();
  // The heading a track gives is a few degrees off (its visible face shifts as it turns to the
  // laser), and carried over metres that puts it beside the robot instead of past it.
  const double spread = std::tan(cfg_.give_way_heading_deg * M_PI / 180);
  auto add = [&](const MovingObstacle& m, const Vec2& v, double dt) {
    out.push_back(swept_by(m, v, dt, horizon_s, robot, robot_r, spread));
  };
  for (MovingObstacle f : world_.fitted_movers()) {
    if (const auto frozen = frozen_.find(f.id); frozen != frozen_.end()) {
      // Along the line it was on when we decided, at its current progress and speed.
      const Vec2 &p0 = frozen->second.p0, &dir = frozen->second.dir;
      const double speed = std::max(0.0, f.velocity_o.dot(dir));
      f.position_o = p0 + dir * (f.position_o - p0).dot(dir);
      f.velocity_o = dir * speed;
    }
    add(f, f.velocity_o, 0);
  }
  for (const auto& [m, seen] : passing_)
    if (seen < now) add(m, m.velocity_o, now - seen);  // seen this cycle: already among the movers
  return out;
}

void RepeatController::freeze(const MovingObstacle& f) {
  frozen_[f.id] = {f.position_o, f.velocity_o.normalized(), f.radius, f.velocity_o.norm()};
}

void RepeatController::track_passing(const Vec2& robot, double now) {
  for (const MovingObstacle& f : world_.fitted_movers()) {
    if (frozen_.count(f.id)) continue;
    // A new track (the tracker lost and found it again as it came near): on the line of the
    // mover it is close to, else on its own line as first seen.
    for (const auto& [id, track] : std::map<int, FrozenTrack>(frozen_)) {
      const Vec2 off = f.position_o - track.p0;
      if ((off - track.dir * off.dot(track.dir)).norm() < 0.5) {
        frozen_[f.id] = track;
        break;
      }
    }
    if (!frozen_.count(f.id) && f.velocity_o.norm() >= f.min_speed) freeze(f);
  }
  for (MovingObstacle smoothed : world_.fitted_movers()) {
    auto it = std::find_if(passing_.begin(), passing_.end(),
                           [&](const auto& p) { return p.first.id == smoothed.id; });
    if (const auto frozen = frozen_.find(smoothed.id); frozen != frozen_.end()) {
      const Vec2 &p0 = frozen->second.p0, &dir = frozen->second.dir;
      smoothed.position_o = p0 + dir * (smoothed.position_o - p0).dot(dir);
      smoothed.velocity_o = dir * std::max(0.0, smoothed.velocity_o.dot(dir));
    }
    if (it != passing_.end())
      *it = {smoothed, now};
    else if (smoothed.velocity_o.norm() >= smoothed.min_speed)
      passing_.emplace_back(smoothed, now);
  }
  // Gone once its centre is past us by its radius and ours, or unseen for longer than it
  // would take to pass at the speed it came with: the speed last seen lags as it leaves the
  // laser's view (the robot turned away to reach its place, or it went beside the robot), and
  // a fixed few seconds let the robot back onto the route in front of a slow cart it could no
  // longer see. One that stopped out of sight is forgotten within 30 s.
  const double robot_r = give_way_radius();
  passing_.erase(
      std::remove_if(passing_.begin(), passing_.end(),
                     [&](const auto& p) {
                       const auto& [m, seen] = p;
                       const double speed = m.velocity_o.norm();
                       if (speed < 1e-3) return true;
                       const double to_pass =
                           (robot - m.position_o).dot(m.velocity_o) / speed + m.radius + robot_r;
                       const auto came = frozen_.find(m.id);
                       const double came_speed = came == frozen_.end() ? speed : came->second.speed;
                       const double unseen_s =
                           std::clamp(to_pass / std::max(came_speed, 0.05) + 2.0, 8.0, 30.0);
                       if (now - seen > unseen_s) return true;
                       return to_pass < speed * (now - seen);
                     }),
      passing_.end());
}

std::optional<DetourPath> RepeatController::plan_aside(const Vec2& robot,
                                                       const std::vector<SweptPath>& away_from,
                                                       double now) {
  // The route's bound runs from the goals passed last, not the last alone: on a detour (passing
  // a parked object wide) the goals up to its target count as passed, and the robot is still
  // among them (`blind-office-306`: with the bound a corridor ahead, no place aside was found
  // beside a route with room on both sides, and a cart hit the robot where it stood).
  std::vector<Vec2> route_o(goals_.passed().begin(), goals_.passed().end());
  for (const auto& g : goals_.goals()) route_o.push_back(g.position_o);
  if (route_o.empty()) route_o.push_back(robot);
  // With no goal behind it yet (none passed, or all those kept passed ahead of it while a mover
  // covered them) the robot is behind the first point: the route's bound is then carried back
  // along its first segment to beside the robot.
  if (route_o.size() > 1 && (route_o[1] - route_o[0]).norm() > 1e-3) {
    const Vec2 dir = (route_o[1] - route_o[0]).normalized();
    const double along = (robot - route_o[0]).dot(dir);
    if (along < 0) route_o.insert(route_o.begin(), route_o[0] + dir * (along - 0.5));
  }
  const auto obstacles = world_.memory().points_odom(robot, cfg_.give_way_max_path_m + 1.5);
  timers_.last_plan = now;
  return detour_planner_.pull_aside(obstacles, robot, route_o, away_from, cfg_.give_way_max_path_m);
}

bool RepeatController::move_further_aside(const Vec2& robot, const std::vector<SweptPath>& swept,
                                          double now) {
  // How often the place aside may move while the mover comes: each move turns the robot.
  constexpr double kReplaceAsideS = 0.5;
  // Seen nearer, a mover often comes closer to the place than the line frozen from afar said:
  // further aside then, the same side (the way out of its band is the short one).
  const std::vector<SweptPath> live = live_swept_paths(cfg_.give_way_ttc_s + 2.0, robot);
  for (const auto& sw : live)
    log().trace(
        "repeat t={:.1f}s: giving way; seen now ({:.2f}, {:.2f}) -> ({:.2f}, {:.2f}) "
        "+-{:.2f}: {:.2f} from the place",
        now, sw.from_o.x(), sw.from_o.y(), sw.to_o.x(), sw.to_o.y(), sw.half_width,
        sw.distance(aside_->points_o.back()));
  const bool live_hits = std::any_of(live.begin(), live.end(), [&](const SweptPath& s) {
    return s.contains(robot) || s.contains(aside_->points_o.back());
  });
  if (live_hits && now - timers_.aside_changed >= kReplaceAsideS) {
    std::vector<SweptPath> both = swept;
    both.insert(both.end(), live.begin(), live.end());
    // Never across its path: the robot would meet it in the middle. The side is the one
    // chosen (the robot may still stand on the line, on its way there).
    const Vec2 chosen = aside_->points_o.back();
    auto same_side = [&](const DetourPath& path) {
      return std::all_of(live.begin(), live.end(), [&](const SweptPath& s) {
        const Vec2 dir = s.to_o - s.from_o;
        return cross2d(dir, chosen - s.from_o) * cross2d(dir, path.points_o.back() - s.from_o) > 0;
      });
    };
    auto path = plan_aside(robot, both, now);
    if (!path || !same_side(*path)) {
      // No room for a robot that could turn as it passes: room for one that stands facing
      // along the route (as it does at the place), out of its band by half its width.
      std::vector<SweptPath> narrow = live;
      const double less = give_way_radius() - footprint().side_clearance();
      for (SweptPath& n : narrow) n.half_width -= std::max(0.0, less);
      path = plan_aside(robot, narrow, now);
    }
    if (path && same_side(*path)) {
      log().debug(
          "repeat t={:.1f}s: giving way: it comes nearer than seen from afar: a place "
          "further aside, {:.1f} m away",
          now, path->length_m);
      aside_ = std::move(path);
    } else {
      log().trace("repeat t={:.1f}s: giving way: it comes nearer than seen; {}", now,
                  path ? fmt::format("the place further aside, ({:.2f}, {:.2f}), is across its "
                                     "path: kept where we are",
                                     path->points_o.back().x(), path->points_o.back().y())
                       : std::string("no place further aside"));
    }
    timers_.aside_changed = now;
  }
  return live_hits;
}

bool RepeatController::decide_give_way(const Facts& f, const Pose2& T_o_r, double now) {
  using S = RepeatStatus;
  const Vec2 robot(T_o_r.x, T_o_r.y);
  if (mode_ == S::GivingWay) track_passing(robot, now);
  // A little beyond the warning time: the place aside must stay out of the way while it passes.
  const std::vector<SweptPath> swept = swept_paths(cfg_.give_way_ttc_s + 2.0, now, robot);
  auto swept_at = [&](const Vec2& p) {
    return std::any_of(swept.begin(), swept.end(),
                       [&](const SweptPath& s) { return s.contains(p); });
  };
  if (mode_ == S::GivingWay && aside_) {
    for (const auto& sw : swept)
      log().trace(
          "repeat t={:.1f}s: giving way at ({:.2f}, {:.2f}), place ({:.2f}, {:.2f}); swept "
          "({:.2f}, {:.2f}) -> ({:.2f}, {:.2f}) +-{:.2f}: {:.2f} from us",
          now, robot.x(), robot.y(), aside_->points_o.back().x(), aside_->points_o.back().y(),
          sw.from_o.x(), sw.from_o.y(), sw.to_o.x(), sw.to_o.y(), sw.half_width,
          sw.distance(robot));
    const bool live_hits = move_further_aside(robot, swept, now);
    if (live_hits || swept_at(robot) || swept_at(aside_->points_o.back())) {
      timers_.clear_since = -1;
      if (now - timers_.mode_since > cfg_.max_wait_s) {
        aside_.reset();
        enter(S::Blocked, now, "moving obstacles kept the way blocked: stopped");
        return true;
      }
      // The place is kept: estimates of where the mover will pass wander, and a robot that
      // changes sides as they do ends up in the middle (the place was chosen with a margin).
      enter(S::GivingWay, now, "giving way to a moving obstacle");
      return true;
    }
    if (timers_.clear_since < 0) timers_.clear_since = now;
    if (!passing_.empty() || now - timers_.clear_since < cfg_.wait_clear_s) {
      enter(S::GivingWay, now, "giving way: waiting for it to pass");
      return true;
    }
    aside_.reset();  // it has passed: back to the route
    passing_.clear();
    frozen_.clear();
    timers_.clear_since = -1;
    return false;
  }
  // Someone comes at us, and where we stand is in its way within the warning time.
  double soonest = -1;
  for (size_t i = 0; i < world_.fitted_movers().size(); ++i) {
    const MovingObstacle& m = world_.fitted_movers()[i];
    const Vec2 v = m.velocity_o;
    const double speed = v.norm();
    if (speed < m.min_speed || !swept[i].contains(robot)) continue;
    const double along = (robot - m.position_o).dot(v) / speed;
    if (along <= 0) continue;  // going away from us
    const double t = std::max(0.0, along - swept[i].half_width) / speed;
    if (t < cfg_.give_way_ttc_s && (soonest < 0 || t < soonest)) soonest = t;
  }
  if (soonest < 0) return false;
  auto path = plan_aside(robot, swept, now);
  log().trace("repeat t={:.1f}s: a mover comes at us in {:.1f} s; place aside: {}", now, soonest,
              path ? fmt::format("{:.1f} m", path->length_m) : std::string("none"));
  // No room aside: standing and backing away (Waiting) is all that is left.
  if (!path) return false;
  // Not in time (turning towards the place, driving there, a second for the ramps): part of
  // the way out of its path still beats standing in the middle of it, where a mover that does
  // not yield meets us for sure (`blind-diagonal-206`: a cart seen 3.3 s away, a place 0.6 m
  // aside, and the robot stood until it was hit). Only for a robot that stands (one on its way
  // brakes first, and its own way on may take it out: `-204`), only straight there, forwards
  // or backwards (turning in place in its path is standing there), and not when backing away
  // escapes it or the robot is already backing out of a crossing lane (`-205`).
  const Vec2 first = to_robot_frame(T_o_r, path->points_o.back());
  const double bearing = std::atan2(first.y(), first.x());
  const double need =
      std::abs(bearing) / cfg_.planner.max_w + path->length_m / cfg_.planner.max_v + 1.0;
  bool on_arc = false;
  if (need > soonest) {
    const bool rear = rear_free();
    const bool straight =
        std::abs(bearing) < kStraightRad || (std::abs(bearing) > M_PI - kStraightRad && rear);
    const bool backing_escapes = f.ttc_back < 0 && rear;
    const bool standing = std::abs(last_v_) < 0.05;
    // Driving on, towards it: no braking to turn, an arc to the place, when its own way on
    // meets the mover (else going on may take it out: `-204`) and the place is to the front of
    // the side. Backing at a few tenths of its speed does not escape a mover that comes on.
    on_arc = cfg_.give_way_when_late && cfg_.give_way_late_on_arc && last_v_ > 0.05 &&
             f.ttc_go >= 0 && std::abs(bearing) < kArcRad && escape_v_ == 0;
    if (!on_arc &&
        (!cfg_.give_way_when_late || !standing || !straight || backing_escapes || escape_v_ != 0)) {
      log().trace(
          "repeat t={:.1f}s: the place aside is not reached in time ({:.1f} s, bearing {:.0f} "
          "deg){}{}{}{}",
          now, need, bearing * 180 / M_PI, standing ? "" : ", driving",
          straight ? "" : ", not straight", backing_escapes ? ", backing away escapes" : "",
          escape_v_ != 0 ? ", backing out of a crossing lane" : "");
      return false;
    }
  }
  aside_ = std::move(path);
  aside_late_ = need > soonest;
  aside_on_arc_ = on_arc;
  timers_.aside_changed = now;
  detour_.reset();
  passing_.clear();
  frozen_.clear();
  for (const MovingObstacle& f : world_.fitted_movers())
    if (f.velocity_o.norm() >= f.min_speed) freeze(f);
  track_passing(robot, now);
  ++stats_.give_ways;
  log().debug("repeat t={:.1f}s: giving way: {:.1f} m aside, the mover {:.1f} s away{}", now,
              aside_->length_m, soonest, on_arc ? ", on an arc" : "");
  enter(S::GivingWay, now, "a moving obstacle comes at us: pulling aside");
  return true;
}

void RepeatController::command_giving_way(const Pose2& T_o_r, double now, ControlOutput& out) {
  out.v = out.w = 0;
  // The mover has passed and the place is given up, but the decision kept the mode (people
  // crossing: the way is to be clear for `wait_clear_s` first): stand. (Reading the place
  // after it was dropped read freed memory: found by ASan in
  // GivingWayWaitsForACartItLostSightOfUntilItCanHavePassed.)
  if (!aside_) return;
  const Vec2 robot(T_o_r.x, T_o_r.y);
  const auto swept = give_way_paths(now, robot);
  // At the place, or well out of every swept path already: stand there.
  const bool out_of_the_way = std::all_of(
      swept.begin(), swept.end(), [&](const SweptPath& s) { return s.clearance(robot) > 0.3; });
  const double turn = cfg_.recovery_turn_rate;
  const Vec2 place = aside_->points_o.back();
  if (!out_of_the_way && (place - robot).norm() > 0.08) {
    // A short, sharp move: pursue a point 0.3 m along the path, turning in place first when it
    // lies well to the side (the arc planner's arcs are made for going along, not aside).
    const std::vector<Vec2>& path = aside_->points_o;
    size_t nearest = 0;
    for (size_t k = 1; k < path.size(); ++k)
      if ((path[k] - robot).squaredNorm() < (path[nearest] - robot).squaredNorm()) nearest = k;
    Vec2 target = place;
    for (size_t k = nearest + 1; k < path.size(); ++k)
      if ((path[k] - robot).norm() >= 0.3) {
        target = path[k];
        break;
      }
    const Vec2 t = to_robot_frame(T_o_r, target);
    const double angle = std::atan2(t.y(), t.x());
    // Out of the way fast: the limits of the base, not the repeat's cruising speed.
    const double max_w = cfg_.planner.max_w;
    // No time to turn round to a place behind: back into it, on ground the robot came over
    // (the rear was seen on the way in; limit() keeps the command off what the memory holds).
    const double behind = std::remainder(angle - M_PI, 2 * M_PI);
    const bool back = aside_late_ && std::abs(behind) < kStraightRad && rear_free();
    if (aside_on_arc_ && std::abs(angle) < kArcRad) {
      // On an arc at speed: out of its way in about half the time of stopping to turn.
      out.v = cfg_.planner.max_v * std::max(std::cos(angle), 0.75);
      out.w = std::clamp(2.0 * angle, -max_w, max_w);
      return;
    }
    if (!back && std::abs(angle) > kStraightRad) {
      if (planner_.can_rotate()) out.w = angle > 0 ? max_w : -max_w;
      return;
    }
    const double err = back ? behind : angle;  // of the rear, or of the front, to the target
    out.v = (back ? -1.0 : 1.0) * cfg_.planner.max_v * std::cos(err);
    out.w = std::clamp(2.0 * err, -max_w, max_w);
    return;
  }
  // Aside: face along the route (towards the next goal from the last one passed), so that the
  // cameras see the route again when it has passed.
  const auto& goals = goals_.goals();
  if (goals.empty() || !planner_.can_rotate()) return;
  const Vec2 from = goals_.last_passed().value_or(robot);
  Vec2 dir = goals.front().position_o - from;
  if (dir.norm() < 0.05 && goals.size() > 1) dir = goals[1].position_o - goals.front().position_o;
  if (dir.norm() < 0.05) return;
  const double err = std::remainder(std::atan2(dir.y(), dir.x()) - T_o_r.yaw, 2 * M_PI);
  if (std::abs(err) > 0.1) out.w = std::clamp(1.5 * err, -turn, turn);
}

}  // namespace retrace
