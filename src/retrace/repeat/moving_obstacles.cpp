#include "retrace/repeat/moving_obstacles.hpp"

#include "retrace/repeat/obstacle_memory.hpp"

#include <algorithm>
#include <cmath>

namespace retrace {
namespace {

struct Cluster {
  size_t first, last;  ///< point index range, inclusive
  Vec2 centre_o;
  double radius;
  double extent;  ///< from its first point to its last
};

/// A point whose surface the beam meets at a grazing angle (or that has no neighbour to tell):
/// along a wall seen edge-on, successive beams slide along the surface, and the points would
/// look like small objects on the move.
/// Sine of the angle below which a beam grazes a surface (20 deg): such returns are unreliable.
constexpr double kGrazingSine = 0.34;

std::vector<bool> grazing(const std::vector<Vec2>& pts, double gap) {
  std::vector<bool> out(pts.size(), true);
  for (size_t i = 0; i < pts.size(); ++i) {
    const bool has_prev = i > 0 && (pts[i] - pts[i - 1]).norm() < 2 * gap;
    const bool has_next = i + 1 < pts.size() && (pts[i + 1] - pts[i]).norm() < 2 * gap;
    if (!has_prev && !has_next) continue;
    const Vec2 tangent = (has_next ? pts[i + 1] : pts[i]) - (has_prev ? pts[i - 1] : pts[i]);
    const Vec2 beam = pts[i].normalized();
    const double s =
        std::abs(tangent.normalized().x() * beam.y() - tangent.normalized().y() * beam.x());
    out[i] = s < kGrazingSine;
  }
  return out;
}

std::vector<Cluster> clusters_of(const std::vector<Vec2>& pts_r, const Pose2& T_o_r,
                                 const MovingObstacleConfig& cfg) {
  // Neighbouring points closer than the gap form one object. An object must show a face to the
  // laser (enough points met at a good angle): the fragments of a wall seen edge-on are all
  // grazing points and never count.
  std::vector<Cluster> out;
  const std::vector<bool> bad = grazing(pts_r, cfg.cluster_gap_m);
  size_t start = 0;
  for (size_t i = 1; i <= pts_r.size(); ++i) {
    if (i < pts_r.size() && (pts_r[i] - pts_r[i - 1]).norm() < cfg.cluster_gap_m) continue;
    const double extent = (pts_r[i - 1] - pts_r[start]).norm();
    const auto facing = std::count(bad.begin() + start, bad.begin() + i, false);
    if (facing >= cfg.min_points && extent <= std::max(cfg.max_size_m, cfg.max_large_size_m)) {
      Vec2 c = Vec2::Zero();
      for (size_t k = start; k < i; ++k) c += pts_r[k];
      c /= static_cast<double>(i - start);
      out.push_back({start, i - 1, to_odom_frame(T_o_r, c), std::max(0.1, extent / 2), extent});
    }
    start = i;
  }
  return out;
}

/// Distance from `p` to the polyline through `face` (points in beam order; a step longer than
/// `gap` is not a segment), its end segments extended as lines: a wall whose visible part grows
/// along itself keeps its new points on it.
double distance_to_face(const Vec2& p, const std::vector<Vec2>& face, double gap) {
  double best = (p - face.front()).norm();
  for (size_t i = 0; i + 1 < face.size(); ++i) {
    const Vec2 d = face[i + 1] - face[i];
    const double len2 = d.squaredNorm();
    if (len2 < 1e-12 || len2 > gap * gap) continue;
    double s = (p - face[i]).dot(d) / len2;
    if (i > 0) s = std::max(s, 0.0);
    if (i + 2 < face.size()) s = std::min(s, 1.0);
    best = std::min(best, (p - face[i] - s * d).norm());
  }
  return best;
}

double median_distance(const std::vector<Vec2>& from, const std::vector<Vec2>& face, double gap) {
  std::vector<double> d;
  for (const Vec2& p : from) d.push_back(distance_to_face(p, face, gap));
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

}  // namespace

double MovingObstacleTracker::face_speed(Track& t, std::vector<Vec2> face, double time_s) const {
  t.faces.push_back({time_s, std::move(face)});
  while (t.faces.size() > 2 && time_s - t.faces[1].first >= cfg_.window_s) t.faces.pop_front();
  const auto& [then, old] = t.faces.front();
  const double span = time_s - then;
  if (span < 0.4 * cfg_.window_s) return -1;
  // Both ways: a face that merged with a piece of wall beside it (or split from one) keeps
  // its points on the other face in one of them.
  const std::vector<Vec2>& now = t.faces.back().second;
  const double gap = 2 * cfg_.cluster_gap_m;
  return std::min(median_distance(now, old, gap), median_distance(old, now, gap)) / span;
}

double MovingObstacleTracker::speed_over(const Track& t, double window) const {
  // The newest position at least `window` old (or the oldest kept).
  const std::pair<double, Vec2>* from = nullptr;
  for (auto it = t.history.rbegin(); it != t.history.rend(); ++it)
    if (t.last_s - it->first >= window || std::next(it) == t.history.rend()) {
      from = &*it;
      break;
    }
  if (!from || t.history.size() < 2) return -1;
  const double span = t.last_s - from->first;
  return span >= 0.8 * window ? (t.position_o - from->second).norm() / span : -1;
}

bool MovingObstacleTracker::just_set_off(const Track& t) const {
  return t.left_structure_s >= 0 && t.last_s - t.left_structure_s <= cfg_.window_s &&
         speed_over(t, cfg_.start_window_s) > cfg_.start_speed;
}

double MovingObstacleTracker::min_speed(const Track& t) const {
  if (t.large) return t.large_min_speed;
  return t.seen_moving_at >= 0 ? std::min(cfg_.min_speed, t.seen_moving_at) : cfg_.min_speed;
}

double MovingObstacleTracker::low_threshold(const Track& t, const Pose2& T_o_r, bool still) const {
  if (still) return cfg_.min_speed_still;
  if (t.history.size() < 2) return -1;
  const Vec2 p_r = to_robot_frame(T_o_r, t.position_o);
  const double cone = cfg_.ahead_cone_deg * M_PI / 180;
  if (p_r.x() <= 0 || p_r.norm() > cfg_.ahead_range_m ||
      std::abs(std::atan2(p_r.y(), p_r.x())) > cone)
    return -1;
  // Along the line of sight (towards or away from the robot): a face seen square-on keeps its
  // place as the robot nears it, and its points slide sideways, not along the beam, as the
  // viewpoint turns.
  const Vec2 moved = t.position_o - t.history.front().second;
  const Vec2 sight = (t.position_o - Vec2(T_o_r.x, T_o_r.y)).normalized();
  if (moved.norm() < 1e-6 || std::abs(moved.normalized().dot(sight)) < std::cos(cone)) return -1;
  return cfg_.min_speed_ahead;
}

bool MovingObstacleTracker::is_moving(const Track& t) const {
  // Moving: displaced consistently over the window (centroid jitter of a static object seen
  // from a moving robot stays below that), or just set off from where it stood; and not lying
  // on long-known structure, unless it was moving already or the robot stands still: a face
  // that slides along itself (a cart crossing broadside in front of the robot) keeps covering
  // cells known for long, and without the robot's own motion a static object's centroid does
  // not wander at all.
  const double speed = speed_over_window(t);
  if (t.large) return t.face_speed > 0.5 * min_speed(t) && speed > min_speed(t);
  const bool structure = t.on_structure && !t.moving && !(still_ && speed > cfg_.min_speed);
  return !structure && (speed > min_speed(t) || just_set_off(t));
}

bool MovingObstacleTracker::robot_still() const {
  // Odometry's own noise at a standstill is far below these.
  constexpr double kStillM = 0.02, kStillRad = 0.02;
  if (robot_poses_.size() < 2) return false;
  const auto& [t0, first] = robot_poses_.front();
  if (robot_poses_.back().first - t0 < 0.8 * cfg_.window_s) return false;
  return std::all_of(robot_poses_.begin(), robot_poses_.end(), [&](const auto& tp) {
    const Pose2& p = tp.second;
    return std::hypot(p.x - first.x, p.y - first.y) < kStillM &&
           std::abs(std::remainder(p.yaw - first.yaw, 2 * M_PI)) < kStillRad;
  });
}

std::vector<bool> MovingObstacleTracker::update(
    const std::vector<Vec2>& points_r, const Pose2& T_o_r, double time_s,
    const std::function<bool(const Vec2&)>& on_structure) {
  std::vector<bool> on_moving(points_r.size(), false);
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) { return time_s - t.last_s > cfg_.forget_s; }),
                tracks_.end());
  robot_poses_.push_back({time_s, T_o_r});
  while (robot_poses_.size() > 2 && time_s - robot_poses_[1].first >= cfg_.window_s)
    robot_poses_.pop_front();
  still_ = robot_still();
  const auto clusters = clusters_of(points_r, T_o_r, cfg_);
  std::vector<bool> used(tracks_.size(), false);
  std::vector<Track> born;
  for (const Cluster& c : clusters) {
    // Nearest free track of its size class by its predicted position: a small object's cluster
    // that merges with a piece of wall for a scan must not move its track's centre.
    const bool large = c.extent > cfg_.max_size_m;
    const auto face_of = [&] {
      std::vector<Vec2> face;
      for (size_t i = c.first; i <= c.last; ++i) face.push_back(to_odom_frame(T_o_r, points_r[i]));
      return face;
    };
    int best = -1;
    double bd = cfg_.associate_m;
    for (size_t k = 0; k < tracks_.size(); ++k) {
      if (used[k] || tracks_[k].large != large) continue;
      const Track& t = tracks_[k];
      const Vec2 pred = t.position_o + t.velocity_o * (time_s - t.last_s);
      const double d = (pred - c.centre_o).norm();
      if (d < bd) bd = d, best = static_cast<int>(k);
    }
    if (best < 0) {
      Track t;
      t.id = next_id_++;
      t.position_o = c.centre_o;
      t.radius = c.radius;
      t.last_s = time_s;
      t.history.push_back({time_s, c.centre_o});
      t.large = large;
      if (large) t.faces.push_back({time_s, face_of()});
      born.push_back(std::move(t));
      continue;
    }
    used[best] = true;
    Track& t = tracks_[best];
    const double dt = time_s - t.last_s;
    if (dt > 1e-3) {
      const Vec2 v = (c.centre_o - t.position_o) / dt;
      t.velocity_o = t.updates == 0 ? v : (1 - cfg_.smoothing) * t.velocity_o + cfg_.smoothing * v;
      ++t.updates;
    }
    t.position_o = c.centre_o;
    t.radius = 0.7 * t.radius + 0.3 * c.radius;
    t.last_s = time_s;
    t.history.push_back({time_s, c.centre_o});
    while (t.history.size() > 2 && time_s - t.history[1].first >= cfg_.window_s)
      t.history.pop_front();
    if (on_structure) {
      size_t known = 0;
      for (size_t i = c.first; i <= c.last; ++i)
        known += on_structure(to_odom_frame(T_o_r, points_r[i]));
      const bool was = t.on_structure;
      t.on_structure = known >= cfg_.min_static_share * static_cast<double>(c.last - c.first + 1);
      if (was && !t.on_structure) t.left_structure_s = time_s;
    }
    if (t.large) {
      // Its face does not blur with the robot's motion: the lowered thresholds apply while
      // they apply, never kept.
      t.face_speed = face_speed(t, face_of(), time_s);
      const double low = low_threshold(t, T_o_r, still_);
      t.large_min_speed = low >= 0 ? std::min(cfg_.min_speed, low) : cfg_.min_speed;
    } else if (!t.on_structure) {
      // Kept for the track's life: once the robot drives again or the track is beside it,
      // ego-motion hides slow motion.
      const double low = low_threshold(t, T_o_r, still_);
      const double speed = speed_over_window(t);
      if (low >= 0 && speed > low && (t.seen_moving_at < 0 || low < t.seen_moving_at))
        t.seen_moving_at = low;
    }
    t.moving = is_moving(t);
    if (t.moving)
      for (size_t i = c.first; i <= c.last; ++i) on_moving[i] = true;
  }
  tracks_.insert(tracks_.end(), born.begin(), born.end());
  return on_moving;
}

std::vector<MovingObstacle> MovingObstacleTracker::moving() const {
  std::vector<MovingObstacle> out;
  for (const Track& t : tracks_)
    if (is_moving(t)) out.push_back({t.id, t.position_o, t.velocity_o, t.radius, min_speed(t)});
  return out;
}

std::vector<std::pair<Vec2, double>> MovingObstacleTracker::moving_trails() const {
  std::vector<std::pair<Vec2, double>> out;
  for (const Track& t : tracks_)
    if (is_moving(t))
      for (const auto& h : t.history) out.push_back({h.second, t.radius});
  return out;
}

double time_to_conflict(const MovingObstacle& o, double v, double w, double clearance,
                        double horizon_s, double step_s) {
  for (double t = 0; t <= horizon_s + 1e-9; t += step_s) {
    Vec2 robot(v * t, 0);
    if (std::abs(w) > 1e-6) robot = {v / w * std::sin(w * t), v / w * (1 - std::cos(w * t))};
    const Vec2 obs = o.position_o + o.velocity_o * t;
    if ((obs - robot).norm() < clearance + o.radius) return t;
  }
  return -1;
}

void MovingObstacleConfig::validate(const ConfigCheck& c) const {
  c.in_range("cluster_gap_m", cluster_gap_m, 0.001, 100);
  c.in_range("max_size_m", max_size_m, 0.01, 100);
  c.in_range("min_points", min_points, 1, 100000);
  c.in_range("associate_m", associate_m, 0.001, 100);
  c.in_range("min_speed", min_speed, 0, 100);
  c.in_range("min_speed_still", min_speed_still, 0, 100);
  c.in_range("min_speed_ahead", min_speed_ahead, 0, 100);
  c.in_range("ahead_cone_deg", ahead_cone_deg, 0, 90);
  c.in_range("ahead_range_m", ahead_range_m, 0, 1000);
  c.in_range("start_window_s", start_window_s, 0.01, 1000);
  c.in_range("start_speed", start_speed, 0, 100);
  c.in_range("window_s", window_s, 0.01, 1000);
  c.in_range("min_static_share", min_static_share, 0, 1);
  c.in_range("static_age_s", static_age_s, 0, 1e6);
  c.in_range("smoothing", smoothing, 0.001, 1);
  c.in_range("forget_s", forget_s, 0.01, 1e6);
  c.in_range("max_large_size_m", max_large_size_m, 0, 100);
}

}  // namespace retrace
