#include "retrace/repeat/planner.hpp"

#include "retrace/repeat/distance_transform.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace retrace {

OccupancyGrid::OccupancyGrid(double extent, double resolution, double unknown_gap_rad,
                             double unknown_range, Footprint body)
    : extent_(extent),
      res_(resolution),
      unknown_gap_rad_(unknown_gap_rad),
      unknown_range_(unknown_range),
      body_(body),
      n_(static_cast<int>(std::ceil(2 * extent / resolution))) {
  raw_.assign(static_cast<size_t>(n_) * n_, 0);
  dist_.assign(raw_.size(), 1e3f);
}

int OccupancyGrid::index(const Vec2& p) const {
  const int ix = static_cast<int>(std::floor((p.x() + extent_) / res_));
  const int iy = static_cast<int>(std::floor((p.y() + extent_) / res_));
  if (ix < 0 || iy < 0 || ix >= n_ || iy >= n_) return -1;
  return iy * n_ + ix;
}

std::vector<Vec2> scan_points(const LaserScan& scan, const LaserGeometry& g) {
  std::vector<Vec2> out;
  const SE3 T_r_l = g.T_robot_laser.to_se3();
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double range = scan.ranges[i];
    if (classify_beam(range, g) != Beam::Return) continue;
    const double a = g.angle_min + static_cast<double>(i) * g.angle_increment;
    out.push_back((T_r_l * Vec3(range * std::cos(a), range * std::sin(a), 0)).head<2>());
  }
  return out;
}

void OccupancyGrid::build(const LaserScan& scan, const LaserGeometry& g,
                          const std::vector<Vec2>& extra) {
  std::fill(raw_.begin(), raw_.end(), 0);
  points_.clear();
  auto add = [&](const Vec2& p) {
    const int c = index(p);
    if (c < 0) return;
    raw_[c] = 1;
    points_.push_back(p);
  };
  for (const Vec2& p : scan_points(scan, g)) add(p);
  // What the laser could not see is not free (too-close and unknown beams): a wedge filled out
  // to the grid's corners, one point per cell (the footprint check goes through the points).
  const double corner = std::sqrt(2.0) * extent_ + std::hypot(g.T_robot_laser.x, g.T_robot_laser.y);
  for (const Vec2& p : unseen_points(scan, g, unknown_gap_rad_, unknown_range_, corner, res_)) {
    const int c = index(p);
    if (c >= 0 && !raw_[c] && !body_.contains(p.x(), p.y())) add(p);
  }
  for (const Vec2& p : extra) add(p);
  for (size_t i = 0; i < raw_.size(); ++i) dist_[i] = raw_[i] ? 0.0f : 1.0f;
  distance_transform(dist_, n_, static_cast<float>(res_));
}

double OccupancyGrid::clearance(const Vec2& p) const {
  const int c = index(p);
  return c < 0 ? 1e3 : dist_[c];
}

bool OccupancyGrid::occupied_raw(const Vec2& p) const {
  const int c = index(p);
  return c >= 0 && raw_[c];
}

bool OccupancyGrid::footprint_blocked(const Pose2& pose, double hl, double hw,
                                      double margin) const {
  const double d = clearance({pose.x, pose.y});
  const double outer = std::hypot(hl, hw) + margin + res_, inner = std::min(hl, hw) + margin - res_;
  if (d >= outer) return false;
  if (d < inner) return true;
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  for (const Vec2& p : points_) {
    const double dx = p.x() - pose.x, dy = p.y() - pose.y;
    if (dx * dx + dy * dy > outer * outer) continue;
    const double lx = c * dx + s * dy, ly = -s * dx + c * dy;
    if (std::abs(lx) <= hl + margin && std::abs(ly) <= hw + margin) return true;
  }
  return false;
}

namespace {
/// Arc from `start` (pose in the robot frame) at (v, w) for `t` seconds, sampled every ~5 cm.
std::vector<Pose2> arc(const Pose2& start, double v, double w, double t) {
  std::vector<Pose2> out;
  const int n = std::max(2, static_cast<int>(std::ceil(v * t / 0.05)));
  for (int k = 1; k <= n; ++k) {
    const double s = t * k / n;
    double x, y;
    if (std::abs(w) < 1e-6) {
      x = v * s, y = 0;
    } else {
      x = v / w * std::sin(w * s), y = v / w * (1 - std::cos(w * s));
    }
    out.push_back({start.x + std::cos(start.yaw) * x - std::sin(start.yaw) * y,
                   start.y + std::sin(start.yaw) * x + std::cos(start.yaw) * y, start.yaw + w * s});
  }
  return out;
}
}  // namespace

LocalPlanner::LocalPlanner(PlannerConfig cfg)
    : cfg_(cfg),
      grid_(cfg.grid_extent, cfg.grid_resolution, cfg.unknown_gap_deg * M_PI / 180,
            cfg.unknown_range_m, cfg.footprint()),
      critics_(make_critics(cfg)) {
  if (cfg_.candidates < 1) throw InputError("planner: need at least one candidate");
  // Pre-cache K arcs: orientation angles evenly over [-60, 60] deg reached within the horizon.
  const double amax = cfg_.max_angle_deg * M_PI / 180;
  for (int i = 0; i < cfg_.candidates; ++i) {
    const double a = cfg_.candidates == 1 ? 0.0 : -amax + 2 * amax * i / (cfg_.candidates - 1);
    Candidate c;
    c.omega = a / cfg_.horizon_s;
    c.samples = arc({0, 0, 0}, cfg_.speed, c.omega, cfg_.horizon_s);
    const Pose2 end = c.samples.back();
    c.end = Vec2(end.x, end.y);
    if (cfg_.second_stage) {
      // Second stage (paper figure): the same fan of arcs from the end point. A candidate is
      // feasible when its first stage and at least one continuation are free, so the planner
      // sees obstacles two horizons ahead while it still scores the first stage.
      for (int k = 0; k < cfg_.candidates; ++k) {
        const double b = cfg_.candidates == 1 ? 0.0 : -amax + 2 * amax * k / (cfg_.candidates - 1);
        c.continuations.push_back(arc(end, cfg_.speed, b / cfg_.horizon_s, cfg_.horizon_s));
      }
    }
    cached_.push_back(std::move(c));
  }
}

double LocalPlanner::goal_score(const Vec2& end, const std::vector<Vec2>& goals) {
  // s_i = 1/3 sum_{m=0}^{2} (1 - (0.005 * Theta(t_e - x, t_gm - x))^(1/2)), Theta in degrees.
  if (goals.empty()) return 0;
  const size_t n = std::min<size_t>(3, goals.size());
  double s = 0;
  for (size_t m = 0; m < n; ++m) {
    const double dot = end.normalized().dot(goals[m].normalized());
    const double theta = std::acos(std::clamp(dot, -1.0, 1.0)) * 180 / M_PI;
    s += 1 - std::sqrt(0.005 * theta);
  }
  return s / static_cast<double>(n);
}

void LocalPlanner::check(Candidate& c) const {
  c.feasible = true;
  c.infeasible_reason.clear();
  for (const Pose2& p : c.samples)
    if (pose_blocked(p)) {
      c.feasible = false;
      c.infeasible_reason = fmt::format("blocked at ({:.2f}, {:.2f})", p.x, p.y);
      return;
    }
  if (c.continuations.empty()) return;
  for (const auto& cont : c.continuations)
    if (std::none_of(cont.begin(), cont.end(), [&](const Pose2& p) { return pose_blocked(p); }))
      return;
  c.feasible = false;
  c.infeasible_reason = "every second-stage continuation is blocked";
}

bool LocalPlanner::pose_blocked(const Pose2& p) const {
  const Footprint fp = cfg_.footprint();
  return grid_.footprint_blocked(p, fp.half_length(), fp.half_width(), fp.margin);
}

bool LocalPlanner::can_rotate() const {
  return grid_.clearance(Vec2::Zero()) > cfg_.footprint().rotate_now_clearance();
}

bool LocalPlanner::path_free(const Vec2& from, const Vec2& to) const {
  const double d = (to - from).norm();
  const double yaw = std::atan2(to.y() - from.y(), to.x() - from.x());
  const int n = std::max(1, static_cast<int>(std::ceil(d / 0.05)));
  for (int k = 1; k <= n; ++k) {
    const Vec2 p = from + (to - from) * (static_cast<double>(k) / n);
    if (pose_blocked({p.x(), p.y(), yaw})) return false;
  }
  return true;
}

bool LocalPlanner::goal_unreachable(const Vec2& g) const {
  return grid_.clearance(g) < cfg_.footprint().side_clearance();
}

void LocalPlanner::prepare(const LaserScan& scan, const LaserGeometry& geom,
                           const std::vector<Vec2>& remembered) {
  grid_.build(scan, geom, remembered);
  cands_ = cached_;
  for (auto& c : cands_) check(c);
}

PlanResult LocalPlanner::plan(const LaserScan& scan, const LaserGeometry& geom,
                              const std::vector<Vec2>& goals, bool final_goal) {
  prepare(scan, geom);
  return select(goals, final_goal);
}

PlanResult LocalPlanner::select(const std::vector<Vec2>& goals, bool final_goal) {
  PlanResult res;
  for (const auto& c : cands_) res.feasible += c.feasible;
  if (goals.empty()) {
    res.branch = PlanBranch::Blocked;
    return res;
  }
  const Vec2& g0 = goals.front();
  const double d = g0.norm();
  const bool free = path_free(Vec2::Zero(), g0);
  if (d < cfg_.near_goal_distance && (free || final_goal)) {
    // Near-goal branch: drive straight at the goal if the way is free, else stop.
    res.branch = PlanBranch::NearGoal;
    res.way_free = free;
    if (free) {
      res.v = std::min(d, cfg_.max_v);
      res.w = std::clamp(std::atan2(g0.y(), g0.x()), -cfg_.max_w, cfg_.max_w);
      // Turn first when the goal is well off the heading, so the robot does not spiral.
      if (std::abs(std::atan2(g0.y(), g0.x())) > M_PI / 3) res.v = 0;
    }
    return res;
  }
  const CriticContext ctx{goals, grid_, movers_, cfg_.horizon_s};
  for (auto& [critic, weight] : critics_) critic->prepare(ctx);
  double best = -1e9;
  for (size_t i = 0; i < cands_.size(); ++i) {
    auto& c = cands_[i];
    c.scores.clear(), c.rejected.clear();
    if (!c.feasible) continue;
    c.total = 0;
    for (auto& [critic, weight] : critics_) {
      const CriticVerdict v = critic->score(c, ctx);
      if (!v.rejected.empty()) {
        c.rejected = fmt::format("{}: {}", critic->name(), v.rejected);
        break;
      }
      c.scores.push_back(v.score);
      c.total += weight * v.score;
    }
    if (c.rejected.empty() && c.total > best) best = c.total, res.best = static_cast<int>(i);
  }
  if (res.best < 0) {
    res.branch = PlanBranch::Blocked;
    return res;
  }
  res.branch = PlanBranch::Candidates;
  res.v = cfg_.speed;
  res.w = cands_[res.best].omega;
  return res;
}

std::string LocalPlanner::dump() const {
  std::string s;
  for (const auto& c : cands_) {
    s += fmt::format("omega {:+.3f} end ({:.2f}, {:+.2f}) ", c.omega, c.end.x(), c.end.y());
    if (!c.feasible) {
      s += "infeasible: " + c.infeasible_reason + "\n";
      continue;
    }
    s += "feasible";
    for (size_t k = 0; k < c.scores.size(); ++k)
      s += fmt::format(" {} {:.4f}", critics_[k].first->name(), c.scores[k]);
    s += c.rejected.empty() ? fmt::format(" total {:.4f}\n", c.total)
                            : " rejected by " + c.rejected + "\n";
  }
  return s;
}

void PlannerConfig::validate(const ConfigCheck& c) const {
  // Each candidate carries the whole fan again as its second stage: candidates^2 arcs.
  c.in_range("candidates", candidates, 1, 201);
  c.in_range("max_angle_deg", max_angle_deg, 0, 180);
  c.in_range("speed", speed, 0.01, 10);
  c.in_range("horizon_s", horizon_s, 0.05, 30);
  c.in_range("grid_resolution", grid_resolution, 0.005, 1);
  c.in_range("grid_extent", grid_extent, 0.5, 100);
  if (grid_extent / grid_resolution > 2000)
    c.fail("grid_extent", "(" + shortest_decimal(grid_extent) +
                              ") must be at most 2000 cells of '" + c.name("grid_resolution") +
                              "' (" + shortest_decimal(grid_resolution) + ")");
  c.in_range("robot_length", robot_length, 0.01, 20);
  c.in_range("robot_width", robot_width, 0.01, 20);
  c.in_range("inflation_margin", inflation_margin, 0, 5);
  c.in_range("near_goal_distance", near_goal_distance, 0, 100);
  c.in_range("max_v", max_v, 0.01, 10);
  c.in_range("max_w", max_w, 0.01, 20);
  c.in_range("max_accel", max_accel, 0.01, 100);
  c.in_range("max_angular_accel", max_angular_accel, 0.01, 1000);
  c.in_range("arrival_tolerance", arrival_tolerance, 0.001, 10);
  c.in_range("clearance_saturation", clearance_saturation, 0.01, 100);
  c.in_range("unknown_gap_deg", unknown_gap_deg, 0, 360);
  c.in_range("unknown_range_m", unknown_range_m, 0, 100);
}

}  // namespace retrace
