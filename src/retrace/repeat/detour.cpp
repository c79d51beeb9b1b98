#include "retrace/repeat/detour.hpp"

#include "retrace/repeat/distance_transform.hpp"

#include <algorithm>
#include <cmath>
#include <queue>

namespace retrace {
namespace {

/// Square grid of n x n cells of size `res` centred on `centre`.
struct Grid {
  Vec2 origin;
  double res;
  int n;
  int cell(const Vec2& p) const {
    const int ix = static_cast<int>(std::floor((p.x() - origin.x()) / res));
    const int iy = static_cast<int>(std::floor((p.y() - origin.y()) / res));
    return ix < 0 || iy < 0 || ix >= n || iy >= n ? -1 : iy * n + ix;
  }
  Vec2 centre_of(int c) const { return origin + Vec2((c % n + 0.5) * res, (c / n + 0.5) * res); }
};

/// Distance of every cell to the nearest of the given points.
std::vector<float> distances_to(const Grid& g, const std::vector<Vec2>& pts) {
  std::vector<float> d(static_cast<size_t>(g.n) * g.n, 1.0f);
  for (const Vec2& p : pts)
    if (const int c = g.cell(p); c >= 0) d[c] = 0;
  distance_transform(d, g.n, static_cast<float>(g.res));
  return d;
}

/// The route polyline sampled densely (for its distance field).
std::vector<Vec2> sample_polyline(const std::vector<Vec2>& line, double step) {
  std::vector<Vec2> out;
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    const double len = (line[i + 1] - line[i]).norm();
    const int k = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int j = 0; j < k; ++j) out.push_back(line[i] + (line[i + 1] - line[i]) * (double(j) / k));
  }
  if (!line.empty()) out.push_back(line.back());
  return out;
}

/// Dijkstra over the grid's 8-neighbourhood from `start`; stops early at the first settled cell
/// for which `stop` holds and returns it (else -1 after the whole reachable set).
template <class Traversable, class StepCost, class Stop>
int dijkstra(const Grid& g, int start, Traversable traversable, StepCost step_cost, Stop stop,
             std::vector<double>& cost, std::vector<int>& parent) {
  const int n = g.n;
  cost.assign(static_cast<size_t>(n) * n, 1e18);
  parent.assign(cost.size(), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  cost[start] = 0;
  open.push({0, start});
  const int dx[8] = {1, -1, 0, 0, 1, 1, -1, -1}, dy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    const auto [c0, c] = open.top();
    open.pop();
    if (c0 > cost[c]) continue;
    if (stop(c)) return c;
    const int x = c % n, y = c / n;
    for (int k = 0; k < 8; ++k) {
      const int nx = x + dx[k], ny = y + dy[k];
      if (nx < 0 || ny < 0 || nx >= n || ny >= n) continue;
      const int nc = ny * n + nx;
      if (!traversable(nc)) continue;
      const double nc0 = c0 + step_cost(nc, (k < 4 ? 1.0 : M_SQRT2) * g.res);
      if (nc0 < cost[nc]) cost[nc] = nc0, parent[nc] = c, open.push({nc0, nc});
    }
  }
  return -1;
}

DetourPath path_to(const Grid& g, const std::vector<int>& parent, int target, const Vec2& start_o) {
  DetourPath p;
  for (int c = target; c >= 0; c = parent[c]) p.points_o.push_back(g.centre_of(c));
  std::reverse(p.points_o.begin(), p.points_o.end());
  p.points_o.front() = start_o;
  return p;
}

void measure(DetourPath& p) {
  p.length_m = 0;
  for (size_t k = 1; k < p.points_o.size(); ++k)
    p.length_m += (p.points_o[k] - p.points_o[k - 1]).norm();
}

}  // namespace

double SweptPath::distance(const Vec2& p) const {
  const Vec2 d = to_o - from_o;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - from_o).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (p - (from_o + t * d)).norm();
}

double SweptPath::clearance(const Vec2& p) const {
  const Vec2 d = to_o - from_o;
  const double len = d.norm();
  const double along = len > 0 ? std::clamp((p - from_o).dot(d) / len, 0.0, len) : 0.0;
  return distance(p) - (half_width + spread * along);
}

DetourPlanner::DetourPlanner(DetourConfig cfg, const Footprint& footprint)
    : cfg_(cfg),
      min_clearance_(footprint.touch_clearance()),
      turn_clearance_(footprint.turn_clearance()) {}

std::optional<DetourPath> DetourPlanner::plan(const std::vector<Vec2>& obstacles_o,
                                              const Vec2& start_o, const std::vector<Vec2>& route_o,
                                              const std::vector<Vec2>& goals_o, size_t first,
                                              const Berth& berth) const {
  const int n = static_cast<int>(std::ceil(2 * cfg_.extent_m / cfg_.resolution_m));
  const Grid g{start_o - Vec2::Constant(cfg_.extent_m), cfg_.resolution_m, n};
  const std::vector<float> clear = distances_to(g, obstacles_o);
  const std::vector<float> off_route = distances_to(g, sample_polyline(route_o, g.res / 2));
  const int start = g.cell(start_o);
  if (start < 0) return std::nullopt;
  // Near the start the robot may already be closer to something than the minimum (it stopped in
  // front of it): there it may move through cells no worse than where it stands.
  const double start_clear = std::min<double>(clear[start], min_clearance_) - 0.02;
  auto traversable = [&](int c) {
    if (off_route[c] > cfg_.max_route_distance_m) return false;
    if (clear[c] >= min_clearance_) return true;
    return (g.centre_of(c) - start_o).norm() < 0.4 && clear[c] >= start_clear;
  };
  const bool berthed = berth.margin_m > 0 && berth.weight > 0 && !berth.points_o.empty();
  const std::vector<float> berth_clear =
      berthed ? distances_to(g, berth.points_o) : std::vector<float>{};
  auto step_cost = [&](int c, double len) {
    const double lack =
        std::clamp((min_clearance_ + cfg_.comfort_m - clear[c]) / cfg_.comfort_m, 0.0, 1.0);
    const double near_berth =
        berthed ? std::clamp((min_clearance_ + berth.margin_m - berth_clear[c]) / berth.margin_m,
                             0.0, 1.0)
                : 0.0;
    return len * (1 + cfg_.comfort_weight * lack + berth.weight * near_berth);
  };
  // Dijkstra over the reachable band (one search serves every candidate target).
  std::vector<double> cost;
  std::vector<int> parent;
  dijkstra(
      g, start, traversable, step_cost, [](int) { return false; }, cost, parent);
  const size_t last = std::min(goals_o.size(), first + static_cast<size_t>(cfg_.max_targets));
  for (size_t i = first; i < last; ++i) {
    const int t = g.cell(goals_o[i]);
    // A target hard by an obstacle would leave the robot unable to turn on towards the next one.
    if (t < 0 || cost[t] >= 1e18 || clear[t] < turn_clearance_) continue;
    DetourPath p = path_to(g, parent, t, start_o);
    p.target = i;
    p.points_o.back() = goals_o[i];
    measure(p);
    if (p.length_m > cfg_.max_length_factor * (goals_o[i] - start_o).norm() + 2.0) continue;
    return p;
  }
  return std::nullopt;
}

std::optional<DetourPath> DetourPlanner::pull_aside(const std::vector<Vec2>& obstacles_o,
                                                    const Vec2& start_o,
                                                    const std::vector<Vec2>& route_o,
                                                    const std::vector<SweptPath>& swept,
                                                    double max_length_m) const {
  // A small grid: a place aside is near, and this runs while something comes at the robot.
  const double extent = std::min(cfg_.extent_m, max_length_m + 0.5);
  const int n = static_cast<int>(std::ceil(2 * extent / cfg_.resolution_m));
  const Grid g{start_o - Vec2::Constant(extent), cfg_.resolution_m, n};
  const std::vector<float> clear = distances_to(g, obstacles_o);
  const std::vector<float> off_route = distances_to(g, sample_polyline(route_o, g.res / 2));
  const int start = g.cell(start_o);
  if (start < 0) return std::nullopt;
  const double start_clear = std::min<double>(clear[start], min_clearance_) - 0.02;
  auto in_swept = [&](const Vec2& p) {
    return std::any_of(swept.begin(), swept.end(),
                       [&](const SweptPath& s) { return s.contains(p); });
  };
  auto traversable = [&](int c) {
    if (off_route[c] > cfg_.max_route_distance_m) return false;
    if ((g.centre_of(c) - start_o).norm() > max_length_m) return false;
    if (clear[c] >= min_clearance_) return true;
    return (g.centre_of(c) - start_o).norm() < 0.4 && clear[c] >= start_clear;
  };
  // Inside a swept path each metre counts thrice: the robot leaves it the shortest way.
  auto step_cost = [&](int c, double len) { return len * (in_swept(g.centre_of(c)) ? 3.0 : 1.0); };
  // Out of every swept path widened by its heading's error, by a few centimetres more than
  // needed, and the further out the better (up to 0.4 m, worth 2 m of driving): estimates of
  // where a mover will pass wander by tenths of a metre. In a corridor the widened paths fill,
  // out of them at their own width.
  auto margin = [&](const Vec2& p, bool widened) {
    double m = 1e9;
    for (const SweptPath& s : swept)
      m = std::min(m, widened ? s.clearance(p) : s.distance(p) - s.half_width);
    return m;
  };
  std::vector<double> cost;
  std::vector<int> parent;
  dijkstra(
      g, start, traversable, step_cost, [](int) { return false; }, cost, parent);
  int t = -1;
  const bool widens =  // else the widened search is the plain one
      std::any_of(swept.begin(), swept.end(), [](const SweptPath& s) { return s.spread > 0; });
  for (const bool widened : {true, false}) {
    if (widened && !widens) continue;
    double best = 1e18;
    for (int c = 0; c < n * n; ++c) {
      if (cost[c] >= 1e18 || clear[c] < turn_clearance_) continue;
      const double m = margin(g.centre_of(c), widened);
      if (m < 0.05) continue;
      const double score = cost[c] - 2.0 * std::min(m, 0.4);
      if (score < best) best = score, t = c;
    }
    if (t >= 0) break;
  }
  if (t < 0) return std::nullopt;
  DetourPath p = path_to(g, parent, t, start_o);
  measure(p);
  if (p.length_m > max_length_m) return std::nullopt;
  return p;
}

std::vector<Vec2> DetourPlanner::carrots(const DetourPath& path, const Vec2& robot_o,
                                         size_t n) const {
  std::vector<Vec2> out;
  if (path.points_o.empty()) return out;
  size_t nearest = 0;
  double bd = 1e18;
  for (size_t k = 0; k < path.points_o.size(); ++k)
    if (const double d = (path.points_o[k] - robot_o).squaredNorm(); d < bd) bd = d, nearest = k;
  double along = 0, next = cfg_.carrot_m;
  for (size_t k = nearest + 1; k < path.points_o.size() && out.size() < n; ++k) {
    along += (path.points_o[k] - path.points_o[k - 1]).norm();
    if (along >= next) out.push_back(path.points_o[k]), next += cfg_.carrot_m;
  }
  if (out.size() < n && (out.empty() || out.back() != path.points_o.back()))
    out.push_back(path.points_o.back());
  return out;
}

void DetourConfig::validate(const ConfigCheck& c) const {
  c.in_range("resolution_m", resolution_m, 0.005, 1);
  c.in_range("extent_m", extent_m, 0.5, 100);
  if (extent_m / resolution_m > 2000)
    c.fail("extent_m", "(" + shortest_decimal(extent_m) + ") must be at most 2000 cells of '" +
                           c.name("resolution_m") + "' (" + shortest_decimal(resolution_m) + ")");
  c.in_range("max_route_distance_m", max_route_distance_m, 0.01, 100);
  c.in_range("max_duration_s", max_duration_s, 0.1, 1e6);
  c.in_range("comfort_m", comfort_m, 0.001, 100);
  c.in_range("comfort_weight", comfort_weight, 0, 1000);
  c.in_range("replan_period_s", replan_period_s, 0.01, 1000);
  c.in_range("carrot_m", carrot_m, 0.01, 100);
  c.in_range("max_targets", max_targets, 1, 1000);
  c.in_range("max_length_factor", max_length_factor, 1, 1000);
}

}  // namespace retrace
