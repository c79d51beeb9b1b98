#include "sim/mission_cases.hpp"

#include "retrace/common/config.hpp"
#include "sim/closed_loop.hpp"
#include "sim/generator.hpp"
#include "sim/metrics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <random>

namespace retrace::sim {
namespace {

struct Line {
  std::string name;
  const std::vector<Vec2>* points;
  double length = 0;
};

std::vector<Line> taught_lines(const Scenario& s) {
  std::vector<Line> out{{s.route_name, &s.teach_route}};
  for (const TeachRoute& t : s.more_routes) out.push_back({t.name, &t.waypoints});
  for (Line& l : out)
    for (size_t i = 0; i + 1 < l.points->size(); ++i)
      l.length += ((*l.points)[i + 1] - (*l.points)[i]).norm();
  return out;
}

/// Cells of a `step` grid reachable from `from` through free space at least `clear` from
/// walls: where the robot could stand without being carried there through a wall.
std::vector<Vec2> reachable_cells(const Scenario& s, const Vec2& from, double clear, double step) {
  double x0 = from.x(), x1 = from.x(), y0 = from.y(), y1 = from.y();
  for (const Wall& w : s.walls)
    for (const Vec2& q : {w.a, w.b})
      x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), y0 = std::min(y0, q.y()),
      y1 = std::max(y1, q.y());
  const int nx = static_cast<int>((x1 - x0) / step) + 1,
            ny = static_cast<int>((y1 - y0) / step) + 1;
  if (nx <= 0 || ny <= 0 || static_cast<int64_t>(nx) * ny > 4'000'000) return {};
  auto centre = [&](int i, int j) { return Vec2(x0 + (i + 0.5) * step, y0 + (j + 0.5) * step); };
  std::vector<int8_t> state(static_cast<size_t>(nx) * ny, -1);  // -1 unknown, 0 blocked, 1 free
  auto free_cell = [&](int i, int j) {
    int8_t& st = state[static_cast<size_t>(j) * nx + i];
    if (st < 0) st = clearance(s, centre(i, j), clear + step) >= clear;
    return st == 1;
  };
  std::vector<char> seen(state.size(), 0);
  std::deque<std::pair<int, int>> todo;
  const int si = std::clamp(static_cast<int>((from.x() - x0) / step), 0, nx - 1),
            sj = std::clamp(static_cast<int>((from.y() - y0) / step), 0, ny - 1);
  if (!free_cell(si, sj)) return {};
  todo.emplace_back(si, sj);
  seen[static_cast<size_t>(sj) * nx + si] = 1;
  std::vector<Vec2> out;
  while (!todo.empty()) {
    const auto [i, j] = todo.front();
    todo.pop_front();
    out.push_back(centre(i, j));
    for (const auto& [di, dj] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
      const int a = i + di, b = j + dj;
      if (a < 0 || b < 0 || a >= nx || b >= ny || seen[static_cast<size_t>(b) * nx + a]) continue;
      // Clearance above the step: a wall between neighbours leaves one of them blocked (the
      // step's direction is one of clearance()'s).
      if (!free_cell(a, b)) continue;
      seen[static_cast<size_t>(b) * nx + a] = 1;
      todo.emplace_back(a, b);
    }
  }
  return out;
}

}  // namespace

double clearance(const Scenario& s, const Vec2& p, double cap) {
  double best = cap;
  for (int k = 0; k < 16; ++k) {
    const double a = k * M_PI / 8;
    best = std::min(best, free_distance(s, p, {std::cos(a), std::sin(a)}, cap));
  }
  return best;
}

bool off_the_routes(const Scenario& s, const Vec2& p, double yaw, double distance_m) {
  const Vec2 heading(std::cos(yaw), std::sin(yaw));
  for (const Line& l : taught_lines(s))
    for (size_t i = 0; i + 1 < l.points->size(); ++i) {
      const Vec2 a = (*l.points)[i], b = (*l.points)[i + 1];
      if ((b - a).norm() < 1e-9 || distance_to_polyline(p, {a, b}) >= distance_m) continue;
      if ((b - a).normalized().dot(heading) > std::cos(120 * M_PI / 180)) return false;
    }
  return true;
}

std::vector<MissionCase> mission_cases(const Scenario& s, const std::vector<std::string>& places,
                                       const MissionCaseOptions& opt) {
  std::mt19937_64 rng(opt.seed * 0x9E3779B97F4A7C15ULL + 77);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<>(a, b)(rng); };
  std::vector<MissionCase> out;
  std::vector<MissionCase> pairs;
  for (const auto& a : places)
    for (const auto& b : places)
      if (a != b) pairs.push_back({"pair", a, b});
  if (opt.pairs > 0 && static_cast<size_t>(opt.pairs) < pairs.size()) {
    for (size_t i = pairs.size() - 1; i > 0; --i)  // Fisher-Yates, then the first ones
      std::swap(pairs[i], pairs[std::uniform_int_distribution<size_t>(0, i)(rng)]);
    pairs.resize(static_cast<size_t>(opt.pairs));
  }
  out.insert(out.end(), pairs.begin(), pairs.end());

  // Along the taught routes, a route drawn by its length; 0.5 m past its start to 2 m before
  // its end (a mission to the route's end needs a way to go).
  const std::vector<Line> lines = taught_lines(s);
  double total = 0;
  for (const Line& l : lines) total += std::max(0.0, l.length - 2.5);
  for (int n = 0, tries = 0; n < opt.along_starts; ++tries) {
    if (total <= 0 || tries > 1000 * std::max(1, opt.along_starts))
      throw InputError("scenario " + s.name + ": no room for starts along its routes (" +
                       std::to_string(n) + " of " + std::to_string(opt.along_starts) + " found)");
    double pick = uniform(0, total);
    const Line* line = &lines.back();
    for (const Line& l : lines) {
      const double len = std::max(0.0, l.length - 2.5);
      if (pick < len) {
        line = &l;
        break;
      }
      pick -= len;
    }
    if (line->length < 2.5) continue;
    const std::string from =
        fmt::format("{}@{:.2f},{:.2f},{:.1f}", line->name, uniform(0.5, line->length - 2.0),
                    uniform(-opt.along_offset_m, opt.along_offset_m),
                    uniform(-opt.along_yaw_deg, opt.along_yaw_deg));
    const Pose2 p = *mission_start_pose(s, from);
    if (clearance(s, {p.x, p.y}) < opt.wall_clearance_m) continue;
    out.push_back({"along", from, "end:" + line->name});
    ++n;
  }

  // Off the map: anywhere the robot could stand, facing where nothing was taught that way.
  if (opt.off_map_starts > 0) {
    const Pose2 st = s.start_pose();
    const std::vector<Vec2> cells = reachable_cells(s, {st.x, st.y}, opt.wall_clearance_m, 0.2);
    const std::string goal = "end:" + s.route_name;
    for (int n = 0, tries = 0; n < opt.off_map_starts; ++tries) {
      if (cells.empty() || tries > 2000 * opt.off_map_starts)
        throw InputError("scenario " + s.name + ": no room off its routes for starts (" +
                         std::to_string(n) + " of " + std::to_string(opt.off_map_starts) +
                         " found)");
      const Vec2 c = cells[std::uniform_int_distribution<size_t>(0, cells.size() - 1)(rng)];
      const double yaw_deg = std::round(uniform(-180, 180));
      const std::string from = fmt::format("pose:{:.2f},{:.2f},{:.0f}", c.x(), c.y(), yaw_deg);
      const Pose2 p = *mission_start_pose(s, from);
      if (!off_the_routes(s, {p.x, p.y}, p.yaw, opt.off_map_distance_m)) continue;
      out.push_back({"off-map", from, goal});
      ++n;
    }
  }
  return out;
}

}  // namespace retrace::sim
