#include "sim/closed_loop.hpp"
#include "sim/generator.hpp"
#include "sim/mission_cases.hpp"

#include <gtest/gtest.h>

#include <set>

using namespace retrace;
using namespace retrace::sim;

TEST(SimGenerator, WorldsAreValidVariedAndReproducible) {
  std::set<std::string> layouts;
  int blocked = 0, with_obstacle = 0, with_people = 0, laps = 0;
  for (uint64_t seed = 1; seed <= 200; ++seed) {
    const Scenario s = generate_scenario(seed);
    SCOPED_TRACE(s.name);
    layouts.insert(s.name.substr(0, s.name.rfind('-')));
    EXPECT_GE(s.route_length(), 20.0);
    EXPECT_LE(s.route_length(), 80.0);
    // The start (with its offset) stands clear of walls and furniture.
    const Pose2 st = s.start_pose();
    const Pose2 o = s.repeat.start_offset;
    const Vec2 start(st.x + std::cos(st.yaw) * o.x - std::sin(st.yaw) * o.y,
                     st.y + std::sin(st.yaw) * o.x + std::cos(st.yaw) * o.y);
    EXPECT_LE(std::hypot(o.x, o.y), 0.6);
    EXPECT_LE(std::abs(o.yaw), 15.01 * M_PI / 180);
    for (int k = 0; k < 8; ++k) {
      const double a = k * M_PI / 4;
      EXPECT_GT(free_distance(s, start, {std::cos(a), std::sin(a)}, 5, true), 0.4);
    }
    blocked += s.repeat.expect_blocked;
    with_obstacle += !s.repeat.obstacles.empty() && !s.repeat.expect_blocked;
    with_people += !s.repeat.movers.empty();
    const auto& r = s.teach_route;
    for (size_t i = 2; i < r.size(); ++i)
      for (size_t j = 0; j + 1 < i - 1; ++j)
        laps += (r[i] - r[j]).norm() < 0.5 && i == r.size() - 1;
    // Obstacles leaving a gap leave at least 0.9 m of it beside them.
    for (const auto& b : s.repeat.obstacles) {
      if (s.repeat.expect_blocked) continue;
      const Vec2 side(-std::sin(b.yaw), std::cos(b.yaw));
      const double room =
          std::max(free_distance(s, b.center + side * (b.size.y() / 2 + 0.01), side, 5),
                   free_distance(s, b.center - side * (b.size.y() / 2 + 0.01), -side, 5));
      EXPECT_GE(room, 0.85) << b.name;
    }
  }
  EXPECT_EQ(layouts.size(), 3u);
  EXPECT_GT(blocked, 10);
  EXPECT_GT(with_obstacle, 30);
  EXPECT_GT(with_people, 30);
  // The same seed, the same world.
  const Scenario a = generate_scenario(42), b = generate_scenario(42);
  EXPECT_EQ(a.walls.size(), b.walls.size());
  EXPECT_EQ(a.teach_route.back(), b.teach_route.back());
  EXPECT_EQ(a.repeat.obstacles.size(), b.repeat.obstacles.size());
}

namespace {

/// The place names of a scenario's routes, as the taught network lists them.
std::vector<std::string> places_of(const Scenario& s) {
  std::vector<std::string> out;
  for (const std::string& p : {s.start_place, s.end_place})
    if (!p.empty()) out.push_back(p);
  for (const TeachRoute& r : s.more_routes)
    for (const std::string& p : {r.start_place, r.end_place})
      if (!p.empty()) out.push_back(p);
  return out;
}

/// Whether the first (or last) `metres` of `line` run along a segment of `other` in the same
/// direction, within 5 cm of it.
bool runs_along(const std::vector<Vec2>& line, bool at_start, double metres,
                const std::vector<Vec2>& other) {
  const Vec2 a = at_start ? line[0] : line[line.size() - 1];
  const Vec2 b = at_start ? line[1] : line[line.size() - 2];
  const Vec2 u = (b - a).normalized() * (at_start ? 1.0 : -1.0);  // the way the route drives
  if ((b - a).norm() < metres) return false;
  for (size_t i = 0; i + 1 < other.size(); ++i) {
    const Vec2 p = other[i], q = other[i + 1], v = (q - p).normalized();
    if (u.dot(v) < 0.999) continue;
    auto on = [&](const Vec2& x) {
      const double t = (x - p).dot(v);
      return t >= -0.01 && t <= (q - p).norm() + 0.01 &&
             std::abs(v.x() * (x - p).y() - v.y() * (x - p).x()) < 0.05;
    };
    if (on(a) && on(a + (at_start ? 1.0 : -1.0) * u * metres)) return true;
  }
  return false;
}

}  // namespace

TEST(SimGenerator, NetworkWorldsAreLinkedClearOfWallsHalfAliasedAndReproducible) {
  int aliased = 0;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    const Scenario s = generate_network_scenario(seed);
    SCOPED_TRACE(s.name);
    ASSERT_TRUE(s.is_network());
    ASSERT_EQ(s.more_routes.size(), 2u);
    EXPECT_EQ(places_of(s).size(), 5u);
    aliased += s.description.find("aliased") != std::string::npos;
    // Every route on a corridor's centreline, clear of walls and furniture.
    std::vector<std::vector<Vec2>> lines{s.teach_route};
    for (const TeachRoute& r : s.more_routes) lines.push_back(r.waypoints);
    for (const auto& line : lines)
      for (size_t i = 0; i + 1 < line.size(); ++i)
        for (double t = 0; t <= 1; t += 0.05)
          EXPECT_GT(clearance(s, line[i] + t * (line[i + 1] - line[i])), 0.7);
    // The later routes start and end running along main, the way it drives: where the teach
    // links them by junctions.
    const auto& shortcut = s.more_routes[0].waypoints;
    const auto& closing = s.more_routes[1].waypoints;
    EXPECT_TRUE(runs_along(shortcut, true, 2.4, s.teach_route));
    EXPECT_TRUE(runs_along(shortcut, false, 2.4, s.teach_route));
    EXPECT_TRUE(runs_along(closing, true, 2.9, s.teach_route));
    EXPECT_TRUE(runs_along(closing, false, 2.9, s.teach_route));
  }
  EXPECT_GT(aliased, 10);
  EXPECT_LT(aliased, 30);
  const Scenario a = generate_network_scenario(7), b = generate_network_scenario(7);
  EXPECT_EQ(a.description, b.description);
  EXPECT_EQ(a.more_routes[1].waypoints.back(), b.more_routes[1].waypoints.back());
  EXPECT_EQ(load_scenario("random-network:7").description, a.description);
  EXPECT_NE(generate_network_scenario(8).description, a.description);
}

TEST(MissionCases, PairsStartsAlongAndStartsOffTheRoutesAreWhereTheyShouldBe) {
  for (const std::string name : {"office-network", "random-network:3", "random-network:4"}) {
    SCOPED_TRACE(name);
    const Scenario s = load_scenario(name);
    const std::vector<std::string> places = places_of(s);
    MissionCaseOptions opt;
    opt.along_starts = 12, opt.off_map_starts = 6, opt.seed = 5;
    const std::vector<MissionCase> cases = mission_cases(s, places, opt);
    size_t pairs = 0, along = 0, off = 0;
    for (const MissionCase& c : cases) {
      SCOPED_TRACE(c.from + " -> " + c.to);
      const std::optional<Pose2> p = mission_start_pose(s, c.from);
      if (c.kind == "pair") {
        ++pairs;
        EXPECT_FALSE(p);  // a place: the network resolves it
        EXPECT_NE(c.from, c.to);
        continue;
      }
      ASSERT_TRUE(p);
      EXPECT_GE(clearance(s, {p->x, p->y}), opt.wall_clearance_m);
      if (c.kind == "along") {
        ++along;
        // On its route: within the offset of it, heading within 30 deg of the way it drives.
        const std::string route = c.from.substr(0, c.from.find('@'));
        EXPECT_EQ(c.to, "end:" + route);
        const std::optional<Pose2> on = mission_start_pose(s, c.from.substr(0, c.from.find(',')));
        ASSERT_TRUE(on);
        EXPECT_LE(std::hypot(p->x - on->x, p->y - on->y), opt.along_offset_m + 1e-6);
        EXPECT_LE(std::abs(std::remainder(p->yaw - on->yaw, 2 * M_PI)), 30.01 * M_PI / 180);
        EXPECT_FALSE(off_the_routes(s, {p->x, p->y}, p->yaw, opt.off_map_distance_m));
      } else {
        ASSERT_EQ(c.kind, "off-map");
        ++off;
        EXPECT_TRUE(off_the_routes(s, {p->x, p->y}, p->yaw, opt.off_map_distance_m));
        // Inside the world's outer walls and never inside a closed block (reachable from the
        // start): some direction has more than a block's width of free space, or a door.
        double longest = 0;
        for (int k = 0; k < 16; ++k)
          longest = std::max(
              longest,
              free_distance(s, {p->x, p->y}, {std::cos(k * M_PI / 8), std::sin(k * M_PI / 8)}, 30));
        EXPECT_GT(longest, 2.5);
      }
    }
    EXPECT_EQ(pairs, places.size() * (places.size() - 1));
    EXPECT_EQ(along, 12u);
    EXPECT_EQ(off, 6u);
    // Seeded: the same cases again, others for another seed; a subset of pairs on request.
    EXPECT_EQ(mission_cases(s, places, opt)[pairs + 3].from, cases[pairs + 3].from);
    MissionCaseOptions other = opt;
    other.seed = 6, other.pairs = 3;
    const auto few = mission_cases(s, places, other);
    EXPECT_EQ(few.size(), 3u + 12 + 6);
    EXPECT_NE(few[3].from, cases[pairs].from);
  }
}
