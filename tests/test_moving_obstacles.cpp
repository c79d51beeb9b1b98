#include "retrace/repeat/moving_obstacles.hpp"
#include "retrace/repeat/obstacle_memory.hpp"
#include "retrace/repeat/planner.hpp"
#include "retrace/repeat/standing_movers.hpp"
#include "support/scripted_world.hpp"

#include <gtest/gtest.h>

#include <algorithm>

using namespace retrace;
using retrace::test::ScriptedWorld;

namespace {

/// Runs the tracker (with the obstacle memory's structure test, as the repeater does) over a
/// scripted drive; returns the moving obstacles seen at each step.
struct TrackerRun {
  std::vector<std::vector<MovingObstacle>> seen;
  std::vector<Pose2> poses;
};

TrackerRun run(ScriptedWorld& w, double v, double seconds, double w_turn = 0,
               MovingObstacleConfig cfg = {}) {
  MovingObstacleTracker tracker(cfg);
  ObstacleMemory memory;
  TrackerRun out;
  const LaserGeometry g = w.laser();
  for (double t = 0; t < seconds; t += 0.1) {
    const Pose2 robot{v * t, 0, w_turn * t};
    const LaserScan s = w.scan(robot, t);
    const auto pts = scan_points(s, g);
    const auto moving = tracker.update(pts, robot, t, [&](const Vec2& p) {
      return memory.known_since(p, t, MovingObstacleConfig{}.static_age_s);
    });
    memory.add_scan(s, g, robot, t, pts, moving);
    out.seen.push_back(tracker.moving());
    out.poses.push_back(robot);
  }
  return out;
}

/// Whether no step of the run saw a mover; names the first that did, and where.
::testing::AssertionResult no_movers(const TrackerRun& r) {
  for (size_t k = 0; k < r.seen.size(); ++k)
    if (!r.seen[k].empty())
      return ::testing::AssertionFailure() << "judged moving at t = " << k * 0.1 << " s, at ("
                                           << r.seen[k][0].position_o.transpose() << ")";
  return ::testing::AssertionSuccess();
}

/// The first step that saw a mover, or -1.
int first_moving(const TrackerRun& r) {
  for (size_t k = 0; k < r.seen.size(); ++k)
    if (!r.seen[k].empty()) return static_cast<int>(k);
  return -1;
}

/// Steps from `from` on that saw a mover.
size_t steps_moving(const TrackerRun& r, size_t from) {
  size_t n = 0;
  for (size_t k = from; k < r.seen.size(); ++k) n += !r.seen[k].empty();
  return n;
}

/// The controls of the large movers' tests: only clusters up to max_size_m are tracked.
MovingObstacleConfig small_movers_only() {
  MovingObstacleConfig cfg;
  cfg.max_large_size_m = 0;
  return cfg;
}

}  // namespace

TEST(MovingObstacles, PersonCrossingACorridorIsTrackedWithItsVelocity) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 1.9);
  // A 0.4 m person crossing 3 m ahead at 0.5 m/s, from the right wall to the left.
  w.boxes.push_back(
      {{3, -0.7}, {0.2, 0.2}, [](double t) { return Vec2(3.0, std::min(0.7, -0.7 + 0.5 * t)); }});
  const TrackerRun r = run(w, 0.0, 2.5);
  int first = -1;
  for (size_t k = 0; k < r.seen.size(); ++k)
    if (!r.seen[k].empty() && first < 0) first = static_cast<int>(k);
  ASSERT_GE(first, 0) << "the crossing person was never judged to be moving";
  EXPECT_LE(first, 15) << "recognised only after " << first * 0.1 << " s";
  const MovingObstacle& m = r.seen[first + 3].at(0);
  EXPECT_NEAR(m.velocity_o.x(), 0.0, 0.15);
  EXPECT_NEAR(m.velocity_o.y(), 0.5, 0.15);
  EXPECT_NEAR(m.position_o.x(), 3.0 - 0.2, 0.15);  // its visible face
}

TEST(MovingObstacles, StaticWorldSeenFromADrivingRobotHasNoMovers) {
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-2, 14, 3.0);
  // Grazing walls, a box and a pillar-like post beside the way.
  w.boxes.push_back({{5, -1.0}, {0.3, 0.3}, {}});
  w.boxes.push_back({{8, 1.2}, {0.1, 0.1}, {}});
  w.boxes.push_back({{10, 0}, {0.2, 0.6}, {}});
  const TrackerRun r = run(w, 0.3, 25);
  EXPECT_TRUE(no_movers(r));
}

TEST(MovingObstacles, RotatingInFrontOfABarrierSeesNoMovers) {
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-3, 6, 3.0);
  w.walls.push_back({{0.9, -1.5}, {0.9, 1.5}});  // wall to wall, 0.9 m ahead
  w.boxes.push_back({{-1.0, 1.2}, {0.2, 0.2}, {}});
  const TrackerRun r = run(w, 0.0, 20, 0.4);
  EXPECT_TRUE(no_movers(r));
}

TEST(MovingObstacles, TimeToConflictOfACrossingAndAnOncomingObstacle) {
  MovingObstacle crossing;
  crossing.position_o = {1.2, -1.0};
  crossing.velocity_o = {0, 0.5};
  crossing.radius = 0.2;
  // Driving at 0.3 m/s we come near x = 1.2 about when it reaches y = 0: a conflict.
  const double t = time_to_conflict(crossing, 0.3, 0, 0.6, 5);
  EXPECT_GT(t, 1.0);
  EXPECT_LT(t, 3.0);
  // Standing still it passes 1.2 m ahead of us, further than 0.8 m: no conflict.
  EXPECT_LT(time_to_conflict(crossing, 0, 0, 0.6, 5), 0);
  MovingObstacle oncoming;
  oncoming.position_o = {3.0, 0};
  oncoming.velocity_o = {-0.5, 0};
  // Closing at 0.5 m/s from 3 m with 0.8 m clearance: (3 - 0.8) / 0.5 = 4.4 s standing.
  EXPECT_NEAR(time_to_conflict(oncoming, 0, 0, 0.6, 6, 0.01), 4.4, 0.02);
  // Backing away at 0.15 m/s delays it to (3 - 0.8) / 0.35 = 6.3 s.
  EXPECT_NEAR(time_to_conflict(oncoming, -0.15, 0, 0.6, 8, 0.01), 2.2 / 0.35, 0.02);
  EXPECT_LT(time_to_conflict(oncoming, -0.15, 0, 0.6, 6, 0.01), 0);  // beyond the horizon
}

TEST(StandingMovers, AMoverThatStopsOnTheRouteIsRememberedUntilItSetsOffOrIsSeenGone) {
  auto cart = [](int id, double x, double y) {
    MovingObstacle m;
    m.id = id, m.position_o = {x, y}, m.radius = 0.3, m.velocity_o = {0.2, 0};
    return m;
  };
  const std::vector<Vec2> route = {{0, 0}, {2, 0}, {6, 0}};  // from the robot, along +x
  StandingMovers s(20);
  s.update({cart(1, 3.0, 0.05)}, 0.0);
  EXPECT_FALSE(s.first_on_route(route, 0.3, 5));  // moving: not standing
  s.update({}, 0.1);                              // it stopped at 3 m
  const auto at = s.first_on_route(route, 0.3, 5);
  ASSERT_TRUE(at);
  EXPECT_NEAR(*at, 3.0 - 0.6, 0.06);  // where the robot, 0.3 m each side, would touch it
  EXPECT_FALSE(s.first_on_route(route, 0.3, 2.0));  // beyond the reach asked
  // Beside the route by more than both widths: not in the way.
  EXPECT_FALSE(s.first_on_route({{0, 0}, {2, 0.8}, {6, 0.8}}, 0.3, 5));
  // Behind the robot: not in the way either.
  EXPECT_FALSE(s.first_on_route({{4, 0}, {8, 0}}, 0.3, 5));
  // A new track where it stood: it set off; forgotten.
  s.update({cart(7, 2.8, 0.05)}, 2.0);
  EXPECT_TRUE(s.standing().empty());
  // Stopped again; the laser then sees through its place: it has gone.
  s.update({}, 3.0);
  ASSERT_EQ(s.standing().size(), 1u);
  s.update({}, 3.1, [](const Vec2&, double) { return true; });
  EXPECT_TRUE(s.standing().empty());
  // Stopped and kept standing longer than keep_s: an obstacle as any.
  s.update({cart(9, 3.0, 0)}, 4.0);
  s.update({}, 4.1);
  s.update({}, 24.0);
  EXPECT_EQ(s.standing().size(), 1u);
  s.update({}, 24.2);
  EXPECT_TRUE(s.standing().empty());
}

TEST(MovingObstacles, ASlowCartComingAtAStandingRobotIsAMover) {
  // A cart pushed at 0.12 m/s, below min_speed (0.2): from a robot that stands still there is
  // no ego-motion to blur it, and it is judged moving; a static box beside it never is.
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-2, 12, 2.6);
  w.boxes.push_back({{4, 0}, {0.3, 0.25}, [](double t) { return Vec2(4 - 0.12 * t, 0.0); }});
  w.boxes.push_back({{3, -1.0}, {0.2, 0.2}, {}});
  const TrackerRun r = run(w, 0.0, 12);
  size_t moving_steps = 0;
  for (size_t k = 0; k < r.seen.size(); ++k) {
    for (const MovingObstacle& m : r.seen[k]) {
      ASSERT_GT(m.position_o.y(), -0.6) << "the static box judged moving at t = " << k * 0.1;
      EXPECT_LT(m.min_speed, MovingObstacleConfig{}.min_speed);
    }
    moving_steps += !r.seen[k].empty();
  }
  // Judged moving within the first few seconds, and from then on.
  EXPECT_GT(moving_steps, r.seen.size() * 3 / 4);
  const MovingObstacle& last = r.seen.back().at(0);
  EXPECT_NEAR(last.velocity_o.x(), -0.12, 0.05);
}

TEST(MovingObstacles, TheSlowCartSeenFromADrivingRobotIsNotAMover) {
  // The control case: the same cart, the robot driving at 0.3 m/s: its speed is below
  // min_speed and the lower threshold needs a robot standing still.
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-2, 30, 2.6);
  w.boxes.push_back({{8, 0}, {0.3, 0.25}, [](double t) { return Vec2(8 + 0.12 * t, 0.0); }});
  const TrackerRun r = run(w, 0.3, 12);
  EXPECT_TRUE(no_movers(r));
}

TEST(MovingObstacles, AStandingRobotSeesNoMoversInANoisyStaticWorld) {
  // The lower threshold must not make laser noise into movers.
  ScriptedWorld w;
  w.noise_m = 0.02;
  w.walls = retrace::test::corridor(-2, 12, 2.6);
  w.boxes.push_back({{2, -0.8}, {0.2, 0.2}, {}});
  w.boxes.push_back({{4, 0.3}, {0.3, 0.25}, {}});
  w.boxes.push_back({{6, 0.9}, {0.1, 0.1}, {}});
  const TrackerRun r = run(w, 0.0, 30);
  EXPECT_TRUE(no_movers(r));
}

TEST(MovingObstacles, ASlowCartPushedAheadOnTheWayIsAMover) {
  // A cart pushed at 0.12 m/s straight ahead of a robot driving at 0.3 m/s: its face is seen
  // square-on, so min_speed_ahead applies and it is a mover (that keeps its lower threshold).
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-2, 30, 2.6);
  w.boxes.push_back({{3, 0}, {0.3, 0.25}, [](double t) { return Vec2(3 + 0.12 * t, 0.0); }});
  const TrackerRun r = run(w, 0.3, 8);
  size_t moving_steps = 0;
  for (size_t k = 20; k < r.seen.size(); ++k) {
    moving_steps += !r.seen[k].empty();
    for (const MovingObstacle& m : r.seen[k])
      EXPECT_LE(m.min_speed, MovingObstacleConfig{}.min_speed_ahead);
  }
  EXPECT_GT(moving_steps, (r.seen.size() - 20) * 9 / 10);
  ASSERT_FALSE(r.seen.back().empty());
  EXPECT_NEAR(r.seen.back().at(0).velocity_o.x(), 0.12, 0.05);
  // The control case: with the cone closed, the same cart is below min_speed.
  MovingObstacleConfig closed;
  closed.ahead_cone_deg = 0;
  const TrackerRun c = run(w, 0.3, 8, 0, closed);
  EXPECT_TRUE(no_movers(c));
}

TEST(MovingObstacles, ASlowCartBesideTheWayIsNotAMover) {
  // Beside the robot's heading (beyond ahead_cone_deg) ego-motion blurs a slow cart: static.
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-2, 30, 3.0);
  w.boxes.push_back({{3, 1.2}, {0.3, 0.25}, [](double t) { return Vec2(3 + 0.12 * t, 1.2); }});
  const TrackerRun r = run(w, 0.3, 8);
  EXPECT_TRUE(no_movers(r));
}

TEST(MovingObstacles, ACartThatSetsOffBesideTheRobotIsAMoverWithinAFifthOfASecond) {
  // A cart that stood 10 s (long enough to be structure) beside the robot, 0.85 m from it, sets off
  // across at 0.6 m/s. Judged over the 1 s window it needs 0.3 s before it is a mover; as a
  // set-off over start_window_s, at most 0.2 s.
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  const double start_s = 10;
  w.boxes.push_back({{1.0, 1.1}, {0.27, 0.25}, [=](double t) {
                       return Vec2(1.0, 1.1 - 0.6 * std::clamp(t - start_s, 0.0, 2.0));
                     }});
  const auto first_moving = [&](const MovingObstacleConfig& cfg) {
    const TrackerRun r = run(w, 0.0, 12, 0, cfg);
    for (size_t k = 0; k < r.seen.size(); ++k)
      if (!r.seen[k].empty()) return k * 0.1 - start_s;
    return 1e9;
  };
  const double set_off = first_moving({});
  EXPECT_GT(set_off, 0.0) << "judged moving while it stood";
  EXPECT_LE(set_off, 0.2 + 1e-6);
  MovingObstacleConfig window_only;
  window_only.start_speed = 100;
  window_only.min_speed_still = 100;  // the standing robot's threshold would hide the gain
  EXPECT_GE(first_moving(window_only), 0.3 - 1e-6);
}

TEST(MovingObstacles, ACartCrossingBroadsideInFrontOfAStandingRobotIsAMoverAllTheWay) {
  // A 0.6 x 0.8 m cart pushed across a 3 m corridor 1.3 m in front of a standing robot at
  // 0.38 m/s, its long side to the robot: its face slides along itself, most of its points
  // on cells the memory has known for longer than static_age_s. It is a mover all the way
  // across, once its first second is judged.
  auto moving_share = [](bool robot_moves) {
    ScriptedWorld w;
    w.walls = retrace::test::corridor(-2, 6, 3.0);
    w.boxes.push_back({{1.3, -1.1}, {0.3, 0.4}, [](double t) {
                         return Vec2(1.3, std::min(1.1, -1.1 + 0.38 * std::max(0.0, t - 1)));
                       }});
    // The control: a robot creeping forwards (3 cm/s, beyond the standstill's 2 cm per
    // window) keeps the structure test, and the same cart is structure to it. (Seen with two
    // faces, over 0.9 m across, the large movers' test would see it move: not here.)
    const TrackerRun r = run(w, robot_moves ? 0.03 : 0.0, 7.0, 0, small_movers_only());
    int moving = 0, steps = 0;
    for (size_t k = 0; k < r.seen.size(); ++k) {
      const double t = 0.1 * static_cast<double>(k);
      if (t < 2.5 || t > 6.5) continue;  // under way, its first second judged
      ++steps;
      moving += !r.seen[k].empty();
    }
    return static_cast<double>(moving) / steps;
  };
  EXPECT_GT(moving_share(false), 0.6);
  EXPECT_LT(moving_share(true), 0.2);
}

TEST(MovingObstacles, AWideCartComingHeadOnIsAMover) {
  // A 1.2 m wide cart (a bed or a pallet truck) pushed at 0.5 m/s at the robot down a 3.2 m
  // corridor, the robot standing or driving at 0.3 m/s: its face is wider than max_size_m, and
  // it is a mover by the large clusters' test within 1.5 s of being seen, at its own velocity.
  // The control: with no large clusters tracked it is never a mover (it was structure).
  for (const double v : {0.0, 0.3}) {
    ScriptedWorld w;
    w.noise_m = 0.01;
    w.walls = retrace::test::corridor(-2, 14, 3.2);
    w.boxes.push_back({{8, 0.1}, {0.35, 0.6}, [](double t) { return Vec2(8 - 0.5 * t, 0.1); }});
    const TrackerRun r = run(w, v, 6);
    const int first = first_moving(r);
    ASSERT_GE(first, 0) << "robot at " << v << " m/s: the wide cart never judged moving";
    EXPECT_LE(first, 15) << "robot at " << v << " m/s: judged moving after " << first * 0.1 << " s";
    EXPECT_GT(steps_moving(r, first), (r.seen.size() - first) * 9 / 10)
        << "robot at " << v << " m/s";
    const MovingObstacle& m = r.seen.back().at(0);
    EXPECT_NEAR(m.velocity_o.x(), -0.5, 0.1);
    EXPECT_NEAR(m.velocity_o.y(), 0.0, 0.1);
    EXPECT_GT(m.radius, 0.45) << "its size is its face's";
    const TrackerRun c = run(w, v, 6, 0, small_movers_only());
    EXPECT_TRUE(no_movers(c)) << "control";
  }
}

TEST(MovingObstacles, WideStaticThingsAreNotMoversDrivenPastOrTurnedBefore) {
  // Benches, a table across half the corridor, a 1.5 m stub of wall and a cabinet seen from
  // a robot driving past at 0.3 m/s, then turning in place: their visible parts grow, shrink
  // and split with the viewpoint and the noise, which moves their centres, never their faces.
  // (Not here: a face shrinking behind a nearer object beyond the memory's radius, whose small
  // remnant's centre moves as fast as a walker: that is judged by the small clusters' test.)
  ScriptedWorld w;
  w.noise_m = 0.015;
  w.walls = retrace::test::corridor(-2, 16, 3.4);
  w.walls.push_back({{9, 1.7}, {9, 0.2}});           // a stub of wall, 1.5 m, across the left half
  w.boxes.push_back({{3, -1.4}, {0.6, 0.2}, {}});    // a bench along the right wall
  w.boxes.push_back({{5.5, 0.9}, {0.35, 0.7}, {}});  // a table, 1.4 m across
  w.boxes.push_back({{12, -1.0}, {0.4, 0.55}, {}});  // a cabinet at a corner of the way
  const TrackerRun driving = run(w, 0.3, 25);
  EXPECT_TRUE(no_movers(driving));
  const TrackerRun turning = run(w, 0.0, 16, 0.4);
  EXPECT_TRUE(no_movers(turning));
  // Standing, the lowered threshold (min_speed_still) applies to large faces too: noise
  // must not reach it.
  w.noise_m = 0.02;
  const TrackerRun standing = run(w, 0.0, 30);
  EXPECT_TRUE(no_movers(standing));
}

TEST(MovingObstacles, ASlowWideCartComingAtAStandingRobotIsAMover) {
  // The same 1.2 m cart at 0.12 m/s, below min_speed, at a robot that stands: a mover by the
  // standstill's threshold within 2 s, and from then on. Control: no large movers, never.
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = retrace::test::corridor(-2, 14, 3.2);
  w.boxes.push_back({{4, 0.1}, {0.35, 0.6}, [](double t) { return Vec2(4 - 0.12 * t, 0.1); }});
  const TrackerRun r = run(w, 0.0, 12);
  const int first = first_moving(r);
  ASSERT_GE(first, 0) << "the slow wide cart never judged moving";
  EXPECT_LE(first, 20) << "judged moving after " << first * 0.1 << " s";
  EXPECT_GT(steps_moving(r, first), (r.seen.size() - first) * 9 / 10);
  EXPECT_NEAR(r.seen.back().at(0).velocity_o.x(), -0.12, 0.05);
  const TrackerRun c = run(w, 0.0, 12, 0, small_movers_only());
  EXPECT_TRUE(no_movers(c)) << "control";
}
