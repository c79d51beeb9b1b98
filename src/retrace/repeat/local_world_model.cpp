#include "retrace/repeat/local_world_model.hpp"

#include "retrace/geometry/polyline.hpp"
#include "retrace/repeat/planner.hpp"  // scan_points

#include <cmath>

namespace retrace {

LocalWorldModel::LocalWorldModel(const LaserGeometry& laser, const ObstacleMemoryConfig& obstacles,
                                 const MovingObstacleConfig& movers, double standing_keep_s,
                                 const ParkedConfig& parked, UnseenSpace unseen)
    : laser_(laser),
      unseen_(unseen),
      memory_(obstacles),
      tracker_(movers),
      standing_(standing_keep_s),
      parked_(parked),
      movers_cfg_(movers) {}

void LocalWorldModel::update(const LaserScan& scan, const Pose2& T_o_r, double now) {
  const std::vector<Vec2> pts = scan_points(scan, laser_);
  const std::vector<bool> on_moving = tracker_.update(pts, T_o_r, now, [&](const Vec2& p) {
    return memory_.known_since(p, now, movers_cfg_.static_age_s);
  });
  movers_ = tracker_.moving();
  inherit_parked_size(T_o_r);
  record_movers(now);
  fitted_.clear();
  for (const MovingObstacle& m : movers_) fitted_.push_back(fitted(m));
  // Free where a mover stood: the beam towards its place reaches well beyond it.
  standing_.update(
      movers_, now,
      [&](const Vec2& p_o, double r) {
        const Pose2 T_r_l = laser_.T_robot_laser;
        const Vec2 p_r = to_robot_frame(T_o_r, p_o);
        const Vec2 p_l = to_robot_frame(T_r_l, p_r);
        const long i = beam_towards(laser_, p_l);
        if (i < 0 || i >= static_cast<long>(scan.ranges.size())) return false;
        const double range = scan.ranges[static_cast<size_t>(i)];
        switch (classify_beam(range, laser_)) {
          case Beam::NoReturn:
            return true;
          case Beam::Return:
            return range > p_l.norm() + r + 0.2;
          default:
            return false;  // unknown, or something right at the laser
        }
      },
      [&](const Vec2& p_o) {
        // Well inside the laser's field: at its edge a track is lost as its mover passes by.
        constexpr double kEdgeRad = 20 * M_PI / 180;
        const Vec2 p_l = to_robot_frame(laser_.T_robot_laser, to_robot_frame(T_o_r, p_o));
        const double a = std::atan2(p_l.y(), p_l.x());
        const double last = laser_.angle_min + laser_.angle_increment * (laser_.count - 1);
        return a > laser_.angle_min + kEdgeRad && a < last - kEdgeRad;
      });
  // What the laser could not see ahead (an object that returns nothing: black, glass) is
  // remembered as an obstacle until a beam passes through it, out to 2 m: a robot turning beside
  // it must not sweep into it once it is out of the laser's field. Only ahead of the robot and
  // off its body: a sector the body hides behind it must leave no trail.
  std::vector<Vec2> kept = pts;
  std::vector<bool> skip = on_moving;
  for (const Vec2& p :
       unseen_points(scan, laser_, unseen_.gap_rad, unseen_.range_m, 2.0, memory_.config().cell_m))
    if (p.x() > 0 && !unseen_.body.contains(p.x(), p.y())) kept.push_back(p);
  skip.resize(kept.size(), false);
  memory_.add_scan(scan, laser_, T_o_r, now, kept, skip);
  // What a person left in the map before it was recognised as moving is no obstacle.
  for (const auto& [p, r] : tracker_.moving_trails())
    memory_.forget_recent_near(p, r + 0.15, now, movers_cfg_.window_s + 1.0);
  update_parked(pts, T_o_r, now);
}

void LocalWorldModel::inherit_parked_size(const Pose2& T_o_r) {
  // A mover that sets off beside the robot from where a parked object stood is that object: it
  // keeps the size seen while it stood, from more sides than as it starts (one face, often:
  // smaller than it is, and smaller than a cart, CrossingConfig::min_radius_m), so that its lane
  // counts at once. Only beside the robot, where a second decides: one that sets off ahead or far
  // away is judged as it moves, as before (an attentive person who waited at the wall for the
  // robot is not given a cart's lane). Its position stays the centre of what is seen now, so its
  // radius does too: the size only says what it is.
  constexpr double kBesideAlongM = 0.8, kBesideAcrossM = 2.5;
  std::map<int, double> kept;
  for (MovingObstacle& m : movers_) {
    double r = 0;
    if (const auto it = parked_size_.find(m.id); it != parked_size_.end()) r = it->second;
    for (const ParkedObject& o : parked_now_) {
      const Vec2 p_r = to_robot_frame(T_o_r, o.position_o);
      const bool beside =
          std::abs(p_r.x()) < o.radius + kBesideAlongM && std::abs(p_r.y()) < kBesideAcrossM;
      if (beside && o.set_off_by(m.position_o)) r = std::max(r, o.radius);
    }
    if (r > 0) kept[m.id] = r, m.parked_radius = r;
  }
  parked_size_ = std::move(kept);
}

void LocalWorldModel::update_parked(const std::vector<Vec2>& pts_r, const Pose2& T_o_r,
                                    double now) {
  if (parked_.config().berth_m <= 0) return;
  const Vec2 origin(laser_.T_robot_laser.x, laser_.T_robot_laser.y);
  std::vector<ForegroundBlob> blobs = foreground_blobs(pts_r, origin, parked_.config());
  for (ForegroundBlob& b : blobs) b.centre = to_odom_frame(T_o_r, b.centre);
  std::vector<Vec2> movers;
  for (const MovingObstacle& m : movers_) movers.push_back(m.position_o);
  parked_.update(
      blobs, now, [&](const Vec2& p, double r) { return !memory_.points_odom(p, r + 0.1).empty(); },
      movers);
  parked_now_ = parked_.confirmed();
}

std::optional<double> LocalWorldModel::parked_on_route(const Pose2& T_o_r,
                                                       const std::vector<Vec2>& goals_r,
                                                       double clearance, double check_m) const {
  std::vector<Vec2> route{Vec2::Zero()};
  route.insert(route.end(), goals_r.begin(), goals_r.end());
  std::vector<std::pair<Vec2, double>> objects;
  for (const ParkedObject& o : parked_now_)
    objects.push_back({to_robot_frame(T_o_r, o.position_o), o.radius + clearance});
  return first_inside_along(route, 0.05, check_m, objects);
}

std::vector<Vec2> LocalWorldModel::planner_points(const Pose2& T_o_r, double radius) const {
  std::vector<Vec2> extra = memory_.points_robot(T_o_r, radius);
  for (const auto& m : movers_)
    for (double t : {0.5, 1.0}) {
      const Vec2 c = to_robot_frame(T_o_r, m.position_o + m.velocity_o * t);
      for (int k = 0; k < 12; ++k) {
        const double a = k * M_PI / 6;
        extra.push_back(c + m.radius * Vec2(std::cos(a), std::sin(a)));
      }
    }
  return extra;
}

bool LocalWorldModel::route_blocked(const Pose2& T_o_r, const std::vector<Vec2>& goals_r,
                                    double clearance, double check_m) const {
  // The polyline robot -> g0 -> g1 -> ... sampled every 5 cm up to check_m, each sample with
  // the clearance.
  const std::vector<Vec2> obstacles = memory_.points_robot(T_o_r, check_m + clearance + 0.5);
  if (obstacles.empty()) return false;
  std::vector<Vec2> route{Vec2::Zero()};
  route.insert(route.end(), goals_r.begin(), goals_r.end());
  bool blocked = false;
  walk_polyline(route, 0.05, check_m, [&](double s, const Vec2& p) {
    if (s < 0.2) return true;  // the robot's own place
    for (const Vec2& o : obstacles)
      if ((o - p).squaredNorm() < clearance * clearance) blocked = true;
    return !blocked;
  });
  return blocked;
}

std::vector<MovingObstacle> LocalWorldModel::movers_in_robot_frame(const Pose2& T_o_r) const {
  std::vector<MovingObstacle> out;
  const double c = std::cos(T_o_r.yaw), s = std::sin(T_o_r.yaw);
  for (const auto& m : movers_) {
    MovingObstacle r = m;
    r.position_o = to_robot_frame(T_o_r, m.position_o);
    r.velocity_o = {c * m.velocity_o.x() + s * m.velocity_o.y(),
                    -s * m.velocity_o.x() + c * m.velocity_o.y()};
    out.push_back(r);
  }
  return out;
}

void LocalWorldModel::record_movers(double now) {
  constexpr double kKeep = 3.0;  // seconds of positions the line is fitted to
  for (const auto& m : movers_) {
    auto& h = mover_history_[m.id];
    h.emplace_back(now, m.position_o);
    while (!h.empty() && now - h.front().first > kKeep) h.pop_front();
  }
  for (auto it = mover_history_.begin(); it != mover_history_.end();)
    it = it->second.empty() || now - it->second.back().first > kKeep ? mover_history_.erase(it)
                                                                     : std::next(it);
}

MovingObstacle LocalWorldModel::fitted(const MovingObstacle& m) const {
  const auto it = mover_history_.find(m.id);
  if (it == mover_history_.end() || it->second.size() < 5) return m;
  const auto& h = it->second;
  if (h.back().first - h.front().first < 0.5) return m;
  // Least squares p(t) = a + v t over the recent positions.
  double mt = 0;
  Vec2 mp = Vec2::Zero();
  for (const auto& [t, p] : h) mt += t, mp += p;
  mt /= h.size(), mp /= h.size();
  double var = 0;
  Vec2 cov = Vec2::Zero();
  for (const auto& [t, p] : h) var += (t - mt) * (t - mt), cov += (t - mt) * (p - mp);
  MovingObstacle out = m;
  out.velocity_o = cov / var;
  out.position_o = mp + out.velocity_o * (h.back().first - mt);
  return out;
}

}  // namespace retrace
