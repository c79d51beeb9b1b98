#include "retrace/repeat/planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace retrace {

OccupancyGrid::OccupancyGrid(double extent, double resolution)
    : extent_(extent), res_(resolution), n_(static_cast<int>(std::ceil(2 * extent / resolution))) {
  raw_.assign(static_cast<size_t>(n_) * n_, 0);
  inflated_ = raw_;
}

int OccupancyGrid::index(const Vec2& p) const {
  const int ix = static_cast<int>(std::floor((p.x() + extent_) / res_));
  const int iy = static_cast<int>(std::floor((p.y() + extent_) / res_));
  if (ix < 0 || iy < 0 || ix >= n_ || iy >= n_) return -1;
  return iy * n_ + ix;
}

void OccupancyGrid::build(const LaserScan& scan, const LaserGeometry& g, double inflation) {
  std::fill(raw_.begin(), raw_.end(), 0);
  std::fill(inflated_.begin(), inflated_.end(), 0);
  const int r = static_cast<int>(std::ceil(inflation / res_));
  const SE3 T_r_l = g.T_robot_laser.to_se3();
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double range = scan.ranges[i];
    if (!std::isfinite(range) || range < g.range_min || range > g.range_max) continue;
    const double a = g.angle_min + static_cast<double>(i) * g.angle_increment;
    const Vec3 p = T_r_l * Vec3(range * std::cos(a), range * std::sin(a), 0);
    const int c = index(p.head<2>());
    if (c < 0) continue;
    raw_[c] = 1;
    // Inflate: every cell within `inflation` of an obstacle is blocked for the robot's centre.
    const int cx = c % n_, cy = c / n_;
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        if (dx * dx + dy * dy > r * r) continue;
        const int x = cx + dx, y = cy + dy;
        if (x >= 0 && y >= 0 && x < n_ && y < n_) inflated_[y * n_ + x] = 1;
      }
  }
}

bool OccupancyGrid::blocked(const Vec2& p) const {
  const int c = index(p);
  return c >= 0 && inflated_[c];
}
bool OccupancyGrid::occupied_raw(const Vec2& p) const {
  const int c = index(p);
  return c >= 0 && raw_[c];
}

namespace {
/// Arc from `start` (pose in the robot frame) at (v, w) for `t` seconds, sampled every ~5 cm.
std::vector<Vec2> arc(const Pose2& start, double v, double w, double t) {
  std::vector<Vec2> out;
  const int n = std::max(2, static_cast<int>(std::ceil(v * t / 0.05)));
  for (int k = 1; k <= n; ++k) {
    const double s = t * k / n;
    double x, y;
    if (std::abs(w) < 1e-6) {
      x = v * s, y = 0;
    } else {
      x = v / w * std::sin(w * s), y = v / w * (1 - std::cos(w * s));
    }
    out.emplace_back(start.x + std::cos(start.yaw) * x - std::sin(start.yaw) * y,
                     start.y + std::sin(start.yaw) * x + std::cos(start.yaw) * y);
  }
  return out;
}
}  // namespace

LocalPlanner::LocalPlanner(PlannerConfig cfg)
    : cfg_(cfg), grid_(cfg.grid_extent, cfg.grid_resolution) {
  if (cfg_.candidates < 1) throw InputError("planner: need at least one candidate");
  // Pre-cache K arcs: orientation angles evenly over [-60, 60] deg reached within the horizon.
  const double amax = cfg_.max_angle_deg * M_PI / 180;
  for (int i = 0; i < cfg_.candidates; ++i) {
    const double a = cfg_.candidates == 1 ? 0.0 : -amax + 2 * amax * i / (cfg_.candidates - 1);
    Candidate c;
    c.omega = a / cfg_.horizon_s;
    c.samples = arc({0, 0, 0}, cfg_.speed, c.omega, cfg_.horizon_s);
    Pose2 end{c.samples.back().x(), c.samples.back().y(), a};
    c.end = c.samples.back();
    if (cfg_.second_stage) {
      // Second stage: from the end point, the straight continuation (the full fan would be
      // evaluated the same way; the straight one keeps K candidates while covering farther).
      const auto more = arc(end, cfg_.speed, 0.0, cfg_.horizon_s);
      c.samples.insert(c.samples.end(), more.begin(), more.end());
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
  // First stage must be free; the second stage only needs to be free up to a blocked point
  // one horizon away (it informs coverage, not the command).
  const size_t first = cached_.front().samples.size() / (cfg_.second_stage ? 2 : 1);
  for (size_t i = 0; i < c.samples.size() && i < first; ++i)
    if (grid_.blocked(c.samples[i])) {
      c.feasible = false;
      c.infeasible_reason = fmt::format("blocked at ({:.2f}, {:.2f})", c.samples[i].x(), c.samples[i].y());
      return;
    }
}

bool LocalPlanner::path_free(const Vec2& from, const Vec2& to) const {
  const double d = (to - from).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(d / (cfg_.grid_resolution * 0.5))));
  for (int k = 1; k <= n; ++k)
    if (grid_.blocked(from + (to - from) * (static_cast<double>(k) / n))) return false;
  return true;
}

PlanResult LocalPlanner::plan(const LaserScan& scan, const LaserGeometry& geom, const std::vector<Vec2>& goals) {
  PlanResult res;
  grid_.build(scan, geom, cfg_.robot_radius + cfg_.inflation_margin);
  cands_ = cached_;
  for (auto& c : cands_) check(c);
  for (const auto& c : cands_) res.feasible += c.feasible;
  if (goals.empty()) {
    res.branch = PlanBranch::Blocked;
    return res;
  }
  const Vec2& g0 = goals.front();
  const double d = g0.norm();
  if (d < cfg_.near_goal_distance) {
    // Near-goal branch: drive straight at the goal if the way is free, else stop.
    res.branch = PlanBranch::NearGoal;
    if (path_free(Vec2::Zero(), g0)) {
      res.v = std::min(d, cfg_.max_v);
      res.w = std::clamp(std::atan2(g0.y(), g0.x()), -cfg_.max_w, cfg_.max_w);
      // Turn first when the goal is well off the heading, so the robot does not spiral.
      if (std::abs(std::atan2(g0.y(), g0.x())) > M_PI / 3) res.v = 0;
    }
    return res;
  }
  double best = -1;
  for (size_t i = 0; i < cands_.size(); ++i) {
    auto& c = cands_[i];
    c.goal_score = c.feasible ? goal_score(c.end, goals) : 0.0;
    if (c.feasible && c.goal_score > best) best = c.goal_score, res.best = static_cast<int>(i);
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
  for (const auto& c : cands_)
    s += fmt::format("omega {:+.3f} end ({:.2f}, {:+.2f}) {} score {:.4f}\n", c.omega, c.end.x(), c.end.y(),
                     c.feasible ? "feasible" : "infeasible: " + c.infeasible_reason, c.goal_score);
  return s;
}

}  // namespace retrace
