#include "retrace/repeat/crossing_lanes.hpp"

#include "retrace/common/log.hpp"
#include "retrace/geometry/polyline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace retrace {
namespace {

constexpr double kStep = 0.05;         // route sampling (m)
constexpr double kStopAfter = 0.3;     // a lane mover not seen moving this long has stopped (s)
constexpr double kMinPause = 1.5;      // shorter stands are the tracker's hesitation, not pauses
constexpr double kEndReach = 0.3;      // a pause counts where it turned: this near a seen end
constexpr double kParallelCos = 0.7;   // within 45 deg of a lane's line: its mover (a start from
                                       // standing gives a heading that is tens of degrees off)
constexpr double kCornerFactor = 1.2;  // the laser sees a face or two, not the far corners

/// Whether the mover's line (through p along unit d) crosses the route ahead steeply enough.
bool crosses_route(const Vec2& p, const Vec2& d, const std::vector<Vec2>& route, double length,
                   double min_sin) {
  bool found = false;
  double along = 0;
  for (size_t i = 0; i + 1 < route.size() && along < length && !found; ++i) {
    const Vec2 e = route[i + 1] - route[i];
    const double len = e.norm();
    if (len > 1e-6) {
      const double side_a = cross2d(d, route[i] - p), side_b = cross2d(d, route[i + 1] - p);
      found = side_a * side_b <= 0 && std::abs(cross2d(d, e / len)) >= min_sin;
    }
    along += len;
  }
  return found;
}
}  // namespace

void CrossingLanes::update(const std::vector<MovingObstacle>& movers,
                           const std::vector<Vec2>& route_o, double now) {
  if (!cfg_.enabled) return;
  std::vector<bool> seen(lanes_.size(), false);
  const double min_sin = std::sin(cfg_.min_angle_deg * M_PI / 180);
  for (const MovingObstacle& m : movers) {
    const double speed = m.velocity_o.norm();
    if (speed < 1e-3) continue;
    const Vec2 dir = m.velocity_o / speed;
    // Its lane: the nearest remembered one it moves along.
    int best = -1;
    double best_d = cfg_.lane_match_m;
    for (size_t k = 0; k < lanes_.size(); ++k) {
      const CrossingLane& l = lanes_[k];
      const double off = std::abs(cross2d(l.dir_o, m.position_o - l.point_o));
      if (std::abs(dir.dot(l.dir_o)) >= kParallelCos && off < best_d) best_d = off, best = int(k);
    }
    if (best < 0) {
      if (!crosses_route(m.position_o, dir, route_o, cfg_.look_ahead_m + 2.0, min_sin)) continue;
      CrossingLane l;
      l.point_o = m.position_o;
      l.dir_o = dir;
      lanes_.push_back(l);
      log().trace(
          "crossing lanes t={:.1f}s: new lane {} at ({:.2f}, {:.2f}) along ({:.2f}, {:.2f})", now,
          lanes_.size() - 1, l.point_o.x(), l.point_o.y(), dir.x(), dir.y());
      seen.push_back(false);
      best = static_cast<int>(lanes_.size() - 1);
    }
    CrossingLane& l = lanes_[static_cast<size_t>(best)];
    const double at = (m.position_o - l.point_o).dot(l.dir_o);
    // A pause is what it stood at an end before turning back; a stop on the way (the tracker
    // losing it for a moment) says nothing of how long it stands at the walls.
    const bool at_end =
        std::min(std::abs(l.position - l.lo), std::abs(l.position - l.hi)) < kEndReach;
    const bool turned = l.velocity_before_stop * m.velocity_o.dot(l.dir_o) < 0;
    if (!l.moving && l.stopped_since >= 0 && now - l.stopped_since >= kMinPause && at_end &&
        turned) {
      const double pause = now - l.stopped_since;
      l.min_pause_s = l.min_pause_s < 0 ? pause : std::min(l.min_pause_s, pause);
      log().trace("crossing lanes t={:.1f}s: lane {} paused {:.1f} s", now, best, pause);
    }
    l.lo = std::min(l.lo, at);  // a new lane starts at its mover (at = lo = hi = 0)
    l.hi = std::max(l.hi, at);
    l.position = at;
    l.velocity = m.velocity_o.dot(l.dir_o);
    l.speed = std::max(l.speed, std::abs(l.velocity));
    l.radius = std::max(l.radius, kCornerFactor * m.size_radius());
    l.seen_radius = (l.seen_radius * l.sightings + m.size_radius()) / (l.sightings + 1);
    ++l.sightings;
    l.moving = true;
    l.last_moving_s = now;
    l.stopped_since = -1;
    seen[static_cast<size_t>(best)] = true;
  }
  for (size_t k = 0; k < lanes_.size(); ++k) {
    CrossingLane& l = lanes_[k];
    if (seen[k] || !l.moving || now - l.last_moving_s < kStopAfter) continue;
    // It stopped (or left the view) where it was last seen moving, a little on.
    l.moving = false;
    l.stopped_since = l.last_moving_s;
    l.velocity_before_stop = l.velocity;
    l.position = std::clamp(l.position + l.velocity * (now - l.last_moving_s), l.lo, l.hi);
    l.velocity = 0;
  }
  lanes_.erase(
      std::remove_if(lanes_.begin(), lanes_.end(),
                     [&](const CrossingLane& l) { return now - l.last_moving_s > cfg_.memory_s; }),
      lanes_.end());
}

double CrossingLanes::mover_in(const CrossingLane& l, double at, double zone, double now) const {
  const double speed = std::max(l.speed, 0.05);
  const double pause = l.min_pause_s > 0 ? cfg_.pause_trust * l.min_pause_s : 0.0;
  if (!l.moving) {
    // Standing: it may start towards us once the shortest pause seen has run.
    const double left = std::max(0.0, pause - (now - l.stopped_since));
    return left + std::max(0.0, std::abs(at - l.position) - zone) / speed;
  }
  const double p = l.position + l.velocity * (now - l.last_moving_s);
  const double gap = std::abs(at - p) - zone;
  if (gap <= 0) return 0;
  const bool towards = (at - p) * l.velocity > 0;
  if (towards) return gap / speed;
  // Going away: on to the end it turned at before (or here, if it never turned), then back.
  const double end = l.velocity > 0 ? std::max(l.hi, p) : std::min(l.lo, p);
  return (std::abs(end - p) + std::abs(end - at) - zone) / speed + pause;
}

std::optional<CrossingHold> CrossingLanes::check(const std::vector<Vec2>& route_o,
                                                 double robot_radius, double speed,
                                                 double now) const {
  if (!cfg_.enabled || route_o.empty()) return std::nullopt;
  std::optional<CrossingHold> nearest;
  for (size_t k = 0; k < lanes_.size(); ++k) {
    const CrossingLane& l = lanes_[k];
    if (l.seen_radius < cfg_.min_radius_m) continue;  // a person's size
    const double band = l.radius + robot_radius + cfg_.margin_m;
    // Where the route enters the lane's band and leaves it again.
    double entry = -1, exit = -1;
    Vec2 entry_p = Vec2::Zero(), exit_p = Vec2::Zero();
    walk_polyline(route_o, kStep, cfg_.look_ahead_m + 2 * band, [&](double s, const Vec2& q) {
      const bool inside = std::abs(cross2d(l.dir_o, q - l.point_o)) < band;
      if (entry < 0 && inside) entry = s, entry_p = q;
      if (entry >= 0 && !inside) {
        exit = s, exit_p = q;
        return false;
      }
      return true;
    });
    if (entry <= 0 || entry > cfg_.look_ahead_m) continue;  // none ahead, or we are in it
    if (exit < 0) exit = entry + 2 * band, exit_p = entry_p;
    const double at = ((entry_p + exit_p) / 2 - l.point_o).dot(l.dir_o);
    CrossingHold h;
    h.lane = k;
    h.entry_m = entry;
    h.need_s = exit / std::max(speed, 0.05) + cfg_.time_margin_s;
    h.mover_in_s = mover_in(l, at, band, now);
    if (h.mover_in_s >= h.need_s) continue;
    if (!nearest || h.entry_m < nearest->entry_m) nearest = h;
  }
  return nearest;
}

std::optional<CrossingEscape> CrossingLanes::escape(const std::vector<Vec2>& route_o, double yaw,
                                                    double robot_radius, double horizon_s,
                                                    double now) const {
  if (!cfg_.enabled || route_o.empty()) return std::nullopt;
  const Vec2 robot = route_o.front(), heading(std::cos(yaw), std::sin(yaw));
  std::optional<CrossingEscape> worst;
  for (size_t k = 0; k < lanes_.size(); ++k) {
    const CrossingLane& l = lanes_[k];
    if (!l.moving) continue;  // any size: getting out of the way of a person does no harm
    const double band = l.radius + robot_radius + cfg_.margin_m;
    const double e = cross2d(l.dir_o, robot - l.point_o);
    if (std::abs(e) >= band) continue;
    const double at = (robot - l.point_o).dot(l.dir_o);
    const double t = mover_in(l, at, band, now);
    if (t > horizon_s) continue;
    // Driving d along the heading changes the offset from the lane's line by d * rate.
    const double rate = cross2d(l.dir_o, heading);
    if (std::abs(rate) < 0.2) continue;  // driving along the lane: no way out by going on
    const double ahead = (rate > 0 ? band - e : band + e) / std::abs(rate);
    const double behind = (rate > 0 ? band + e : band - e) / std::abs(rate);
    CrossingEscape x{k, ahead, behind, t};
    if (!worst || t < worst->mover_in_s) worst = x;
  }
  return worst;
}

void CrossingConfig::validate(const ConfigCheck& c) const {
  c.in_range("min_angle_deg", min_angle_deg, 0, 90);
  c.in_range("lane_match_m", lane_match_m, 0.01, 10);
  c.in_range("memory_s", memory_s, 0, 1e6);
  c.in_range("margin_m", margin_m, 0, 10);
  c.in_range("time_margin_s", time_margin_s, 0, 1000);
  c.in_range("pause_trust", pause_trust, 0, 1);
  c.in_range("look_ahead_m", look_ahead_m, 0.1, 100);
  c.in_range("min_radius_m", min_radius_m, 0, 10);
}

}  // namespace retrace
