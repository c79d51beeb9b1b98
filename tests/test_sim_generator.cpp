#include "sim/generator.hpp"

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
