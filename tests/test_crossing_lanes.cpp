// Crossing lanes: a blind mover shuttling across the route is remembered with what it was seen to
// do, and the robot enters its lane only when that says the mover cannot be back in time.
#include "retrace/repeat/crossing_lanes.hpp"

#include <gtest/gtest.h>

using namespace retrace;

namespace {

constexpr double kRobotRadius = 0.335;  // the default footprint's circumscribed radius
constexpr double kSpeed = 0.3;

/// A straight route along x from `from` to 8 m.
std::vector<Vec2> route_from(double from) {
  std::vector<Vec2> r;
  for (double x = from; x <= 8.0; x += 0.5) r.emplace_back(x, 0);
  return r;
}

MovingObstacle cart(double y, double vy) {
  return {7, {3.0, y}, {0, vy}, 0.3};
}

/// Feeds the lanes a cart on x = 3 moving from y0 to y1 at `speed`, every 0.1 s from t0; returns
/// the time it arrived.
double cross(CrossingLanes& lanes, double t0, double y0, double y1, double speed) {
  const double dir = y1 > y0 ? 1 : -1, leg = std::abs(y1 - y0) / speed;
  double t = t0;
  for (; t <= t0 + leg + 1e-9; t += 0.1)
    lanes.update({cart(y0 + dir * speed * (t - t0), dir * speed)}, route_from(0), t);
  return t;
}

/// No mover seen from t0 to t1 (it stands, or left the view).
void stand(CrossingLanes& lanes, double t0, double t1) {
  for (double t = t0; t < t1; t += 0.1) lanes.update({}, route_from(0), t);
}

}  // namespace

TEST(CrossingLanes, LearnsTheLaneOfAMoverThatCrossesTheRouteNotOfOneAlongIt) {
  CrossingLanes lanes;
  lanes.update({{1, {4.0, 0.1}, {-0.5, 0}, 0.3}}, route_from(0), 0);  // head-on: not a crossing
  EXPECT_TRUE(lanes.lanes().empty());
  lanes.update({{2, {3.0, 5.0}, {0, 0.5}, 0.3}}, route_from(0), 0);  // its line crosses, beyond
  ASSERT_EQ(lanes.lanes().size(), 1u);
  lanes.update({{3, {20.0, -1.0}, {0, 0.5}, 0.3}}, route_from(0), 0.1);  // crosses past the end
  EXPECT_EQ(lanes.lanes().size(), 1u);
  // The same mover seen again (another track id) continues its lane.
  lanes.update({{4, {3.05, 4.0}, {0, -0.5}, 0.3}}, route_from(0), 0.2);
  ASSERT_EQ(lanes.lanes().size(), 1u);
  EXPECT_NEAR(lanes.lanes()[0].speed, 0.5, 1e-9);
  EXPECT_LT(lanes.lanes()[0].velocity, 0);
}

TEST(CrossingLanes, HoldsWhileItComesAndBesideAStandingMoverWhosePauseIsUnknown) {
  CrossingLanes lanes;
  lanes.update({cart(-1.0, 0.6)}, route_from(0), 0);
  auto hold = lanes.check(route_from(0), kRobotRadius, kSpeed, 0);
  ASSERT_TRUE(hold);  // it comes towards the route
  EXPECT_NEAR(hold->entry_m, 3.0 - (0.3 * 1.2 + kRobotRadius + 0.1), 0.06);
  const double arrived = cross(lanes, 0, -1.0, 1.0, 0.6);
  stand(lanes, arrived, arrived + 3);
  ASSERT_FALSE(lanes.lanes()[0].moving);
  // Standing 1 m from the route, never seen to pause: it may start at any moment.
  EXPECT_TRUE(lanes.check(route_from(0), kRobotRadius, kSpeed, arrived + 3));
  // Far beyond the lane, or inside its band already: nothing to hold for.
  EXPECT_FALSE(lanes.check(route_from(4), kRobotRadius, kSpeed, arrived + 3));
  EXPECT_FALSE(lanes.check(route_from(2.7), kRobotRadius, kSpeed, arrived + 3));
}

TEST(CrossingLanes, CrossesWhenTheSeenPauseLeavesTimeAndHoldsWhenItMayStart) {
  CrossingLanes lanes;
  double t = cross(lanes, 0, -1.0, 1.0, 0.6);
  stand(lanes, t, t + 14);  // a 14 s pause at the far wall, seen whole
  t = cross(lanes, t + 14, 1.0, -1.0, 0.6);
  const CrossingLane& l = lanes.lanes().at(0);
  ASSERT_GT(l.min_pause_s, 13.0);
  ASSERT_LT(l.min_pause_s, 15.0);
  EXPECT_NEAR(l.hi - l.lo, 2.0,
              0.05);  // seen from wall to wall (along the lane from its first sight)
  // It has just stopped at the near wall: its pause has long to run, the robot 0.2 m before the
  // band crosses.
  const double band = 0.3 * 1.2 + kRobotRadius + 0.1;
  const auto at_hold_line = route_from(3.0 - band - 0.2);
  stand(lanes, t, t + 0.5);
  EXPECT_FALSE(lanes.check(at_hold_line, kRobotRadius, kSpeed, t + 0.5));
  // Late in its pause it may start any moment: held.
  stand(lanes, t + 0.5, t + 9);
  const auto hold = lanes.check(at_hold_line, kRobotRadius, kSpeed, t + 9);
  ASSERT_TRUE(hold);
  EXPECT_LT(hold->mover_in_s, hold->need_s);
}

TEST(CrossingLanes, RightBehindAMoverGoingAwayOnlyWithTimeForItsWayBack) {
  CrossingLanes lanes;
  double t = cross(lanes, 0, -1.0, 1.0, 0.6);
  stand(lanes, t, t + 14);
  t = cross(lanes, t + 14, 1.0, -1.0, 0.6);
  stand(lanes, t, t + 14);
  // Going away again, past the robot's crossing: the far wall, the pause seen there and the way
  // back leave time.
  CrossingLanes going = lanes;
  going.update({cart(0.9, 0.6)}, route_from(0), t + 14);
  const double band = 0.3 * 1.2 + kRobotRadius + 0.1;
  EXPECT_FALSE(going.check(route_from(3.0 - band - 0.2), kRobotRadius, kSpeed, t + 14));
  // The same, with a mover never seen to pause: back from the wall at once, too soon.
  CrossingLanes fresh;
  double t2 = cross(fresh, 0, -1.0, 1.0, 0.6);
  t2 = cross(fresh, t2, 1.0, -0.2, 0.6);
  fresh.update({cart(-0.9, -0.6)}, route_from(0), t2 + 1.2);
  EXPECT_TRUE(fresh.check(route_from(3.0 - band - 0.2), kRobotRadius, kSpeed, t2 + 1.2));
}

TEST(CrossingLanes, ALaneIsForgottenWhenItsMoverHasNotMovedForLong) {
  CrossingConfig cfg;
  cfg.memory_s = 10;
  CrossingLanes lanes(cfg);
  const double t = cross(lanes, 0, -1.0, 1.0, 0.6);
  stand(lanes, t, t + 9);
  EXPECT_EQ(lanes.lanes().size(), 1u);
  stand(lanes, t + 9, t + 11);
  EXPECT_TRUE(lanes.lanes().empty());
  cfg.enabled = false;
  CrossingLanes off(cfg);
  cross(off, 0, -1.0, 1.0, 0.6);
  EXPECT_TRUE(off.lanes().empty());
}

TEST(CrossingLanes, APersonSizedMoverHasNoLaneToHoldFor) {
  // People look where they walk: a standing person beside the route is passed, as before.
  CrossingLanes lanes;
  for (double t = 0; t < 3.4; t += 0.1)
    lanes.update({{7, {3.0, -1.0 + 0.6 * t}, {0, 0.6}, 0.2}}, route_from(0), t);
  stand(lanes, 3.4, 6);
  ASSERT_EQ(lanes.lanes().size(), 1u);
  EXPECT_FALSE(lanes.check(route_from(0), kRobotRadius, kSpeed, 6));
}
