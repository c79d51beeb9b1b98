// Parked objects: foreground blobs in a scan, remembered while the obstacle memory holds them,
// and the detour planner's berth.
#include "retrace/repeat/controller.hpp"  // time_to_travel
#include "retrace/repeat/detour.hpp"
#include "retrace/repeat/parked_objects.hpp"
#include "retrace/repeat/planner.hpp"  // scan_points
#include "support/scripted_world.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace retrace;
using retrace::test::ScriptedWorld;

namespace {

std::vector<ForegroundBlob> blobs_seen(ScriptedWorld& w, const Pose2& robot) {
  const LaserGeometry g = w.laser();
  const std::vector<Vec2> pts = scan_points(w.scan(robot, 0), g);
  std::vector<ForegroundBlob> out =
      foreground_blobs(pts, {g.T_robot_laser.x, g.T_robot_laser.y}, ParkedConfig{});
  for (auto& b : out) b.centre = to_odom_frame(robot, b.centre);
  return out;
}

}  // namespace

TEST(ParkedObjects, ACartAtTheWallIsAForegroundBlobAndTheWallsAreNot) {
  // 0.1 m from the wall: the beam past its near corner meets the wall 0.13 m further on,
  // closer than a gap between objects; the shadow edge tells them apart.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 14, 3.0);
  w.boxes.push_back({{5, 1.15}, {0.3, 0.25}, {}});
  for (double x : {1.5, 3.0, 4.0}) {  // 3.5 m away and nearer
    const auto blobs = blobs_seen(w, {x, 0, 0});
    ASSERT_EQ(blobs.size(), 1u) << "robot at x = " << x;
    EXPECT_LT((blobs[0].centre - Vec2(5, 1.15)).norm(), 0.35) << "robot at x = " << x;
    EXPECT_GT(blobs[0].radius, 0.2);
    EXPECT_LT(blobs[0].radius, 0.45);
  }
  w.boxes.clear();
  for (double x : {0.0, 3.0}) EXPECT_TRUE(blobs_seen(w, {x, 0, 0}).empty());
}

TEST(ParkedObjects, ARecessedDoorIsNoBlob) {
  // A door 0.9 m wide set 0.2 m into the wall: its ends lie behind their neighbours.
  ScriptedWorld w;
  w.walls = {{{-2, -1.5}, {14, -1.5}}, {{-2, 1.5}, {4.5, 1.5}},  {{4.5, 1.5}, {4.5, 1.7}},
             {{4.5, 1.7}, {5.4, 1.7}}, {{5.4, 1.7}, {5.4, 1.5}}, {{5.4, 1.5}, {14, 1.5}}};
  for (double x : {0.0, 2.0, 3.5}) EXPECT_TRUE(blobs_seen(w, {x, 0, 0}).empty()) << x;
}

TEST(ParkedObjects, TheCornersOfACrossingAreNoBlobs) {
  // A 3 m corridor along y = 0 with a 3 m cross corridor leaving it at x = 8.6 between two
  // blocks, whose walls are 0.12 m thick and end where they meet, as the simulator builds them
  // (a notch at each corner), and a laser with 1 cm of range noise. Driving up to the crossing
  // and turning into it, each block's corner shows two faces at grazing angles, dense at the
  // corner and sparse beyond: those ends are no shadow edges, the walls go on.
  ScriptedWorld w;
  w.noise_m = 0.01;
  w.walls = {{{-2, -1.5}, {20, -1.5}}, {{-2, 7.5}, {20, 7.5}}};
  w.boxes = {{{5.05, 1.5}, {2.05, 0.06}, {}},
             {{7.1, 3.75}, {0.06, 2.25}, {}},
             {{12.15, 1.5}, {2.05, 0.06}, {}},
             {{10.1, 3.75}, {0.06, 2.25}, {}}};
  int seen = 0;
  for (double x = 6.0; x <= 8.6; x += 0.05) seen += blobs_seen(w, {x, 0, 0}).size();
  for (double y = 0; y <= 2.5; y += 0.05) seen += blobs_seen(w, {8.6, y, M_PI / 2}).size();
  EXPECT_EQ(seen, 0);
  // The control: a cart at the corridor's wall beyond the crossing is still one, from each
  // place on the approach.
  w.boxes.push_back({{12, -1.15}, {0.3, 0.25}, {}});
  for (double x = 8.0; x <= 8.6; x += 0.3) {
    const auto blobs = blobs_seen(w, {x, 0, 0});
    ASSERT_EQ(blobs.size(), 1u) << "robot at x = " << x;
    EXPECT_LT((blobs[0].centre - Vec2(12, -1.15)).norm(), 0.35) << "robot at x = " << x;
  }
}

TEST(ParkedObjects, ConfirmedAfterAFewScansForgottenWhenGoneOrSetOff) {
  ParkedObjects parked;
  const ForegroundBlob b{{5, 1.1}, 0.3};
  bool there = true;
  const auto still_there = [&](const Vec2&, double) { return there; };
  parked.update({b}, 0.0, still_there, {});
  parked.update({b}, 0.1, still_there, {});
  EXPECT_TRUE(parked.confirmed().empty());  // two sightings are not yet an object
  parked.update({b}, 0.2, still_there, {});
  ASSERT_EQ(parked.confirmed().size(), 1u);
  // Out of the laser's view (beside the robot), kept while the memory keeps it.
  parked.update({}, 5.0, still_there, {});
  EXPECT_EQ(parked.confirmed().size(), 1u);
  there = false;
  parked.update({}, 5.1, still_there, {});
  EXPECT_TRUE(parked.confirmed().empty());
  // A mover where it stood is the object setting off.
  there = true;
  for (double t : {6.0, 6.1, 6.2}) parked.update({b}, t, still_there, {});
  ASSERT_EQ(parked.confirmed().size(), 1u);
  parked.update({}, 6.3, still_there, {Vec2(5.1, 0.9)});
  EXPECT_TRUE(parked.confirmed().empty());
}

TEST(DetourPlanner, KeepsTheBerthOfAParkedObjectWhereThereIsRoom) {
  // A 3.2 m corridor with a cart at its left wall: with the berth the path passes it on the far
  // side; without, straight along the route. Either way within the corridor.
  std::vector<Vec2> obstacles;
  for (double x = -2; x <= 12; x += 0.05)
    obstacles.push_back({x, 1.6}), obstacles.push_back({x, -1.6});
  std::vector<Vec2> cart;
  for (double x = 4.7; x <= 5.3; x += 0.05) cart.push_back({x, 0.9});
  for (double y = 0.9; y <= 1.4; y += 0.05) cart.push_back({4.7, y});
  obstacles.insert(obstacles.end(), cart.begin(), cart.end());
  std::vector<Vec2> route, goals;
  for (double x = 0; x <= 9; x += 0.5) route.push_back({x, 0});
  for (double x = 6.0; x <= 6.4; x += 0.2) goals.push_back({x, 0});
  const DetourPlanner planner({}, Footprint{});
  const auto lateral_at_cart = [&](const DetourPath& p) {
    double y = 1e9;
    for (const Vec2& q : p.points_o)
      if (std::abs(q.x() - 5) < 0.3) y = std::min(y, q.y());
    return y;
  };
  const auto plain = planner.plan(obstacles, {1.5, 0}, route, goals);
  ASSERT_TRUE(plain);
  EXPECT_GT(lateral_at_cart(*plain), -0.1);
  const ParkedConfig pc;
  const auto wide =
      planner.plan(obstacles, {1.5, 0}, route, goals, 0, Berth{cart, pc.berth_m, pc.berth_weight});
  ASSERT_TRUE(wide);
  // Out of the berth where it passes: the cart's face (y = 0.9) minus clearance and berth.
  EXPECT_LT(lateral_at_cart(*wide), 0.9 - Footprint{}.touch_clearance() - pc.berth_m + 0.05);
  for (const Vec2& q : wide->points_o)
    EXPECT_GT(q.y(), -1.6 + Footprint{}.touch_clearance() - 1e-6);
}

TEST(TimeToTravel, AccountsForBrakingAndTheSpeedLimit) {
  const double v = 0.35, a = 0.5;
  // From rest, exactly the distance it takes to reach the limit: v / a.
  EXPECT_NEAR(time_to_travel(0, v * v / (2 * a), v, a), v / a, 1e-9);
  // At the limit already: distance over speed.
  EXPECT_NEAR(time_to_travel(v, 0.7, v, a), 2.0, 1e-9);
  // Going the other way at 0.3 m/s: 0.6 s to stop, 0.09 m to come back over, from rest.
  EXPECT_NEAR(time_to_travel(-0.3, 0, v, a), 0.6 + std::sqrt(2 * 0.09 / a), 1e-9);
  // Going on is never slower than turning back for the same distance.
  for (double d : {0.05, 0.3, 1.0})
    EXPECT_LT(time_to_travel(0.3, d, v, a), time_to_travel(-0.3, d, v, a));
}
