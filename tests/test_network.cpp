// Route networks without rendering: junctions found by matching one route's keyframes against
// another's (synthetic corridor), missions over chain and junction edges, the mission as one
// chain, the network file, and where on the network a robot stands.
#include "retrace/common/binary_io.hpp"
#include "retrace/network/junctions.hpp"
#include "retrace/network/mission.hpp"
#include "retrace/network/mission_runner.hpp"
#include "retrace/network/network_locator.hpp"
#include "support/scratch.hpp"
#include "support/synthetic_corridor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

namespace retrace {
namespace {

using Corridor = test::SyntheticCorridor;

/// Camera position along the corridor of a network keyframe, composed from route r's start.
double z_on(const RouteNetwork& net, const NodeRef& n) {
  const Map& m = net.route(n.route).map;
  return (m.relative(m.keyframes().front().id, n.keyframe)).translation().z();
}

/// A main route 0..10 m and a branch from 3 to 12 m through the same corridor (it starts on the
/// main route and runs along it), with their junctions.
RouteNetwork main_and_branch(const Corridor& c, int* junctions = nullptr) {
  RouteNetwork net = RouteNetwork::of(c.route(0, 10), "main");
  net.add_route("branch", c.route(3, 12));
  const auto found = find_junctions(net, 1, c.voc);
  for (const Junction& j : found) net.add_junction(j);
  if (junctions) *junctions = static_cast<int>(found.size());
  net.add_place("lobby", net.route_start(0));
  net.add_place("dock", net.route_end(1));
  net.add_place("hall-end", net.route_end(0));
  return net;
}

TEST(Junctions, ARouteThatRunsAlongAnotherIsLinkedWithTheTransformThatIsTrue) {
  const Corridor c;
  int n = 0;
  const RouteNetwork net = main_and_branch(c, &n);
  // The branch runs along the main route from 3 to 10 m: one junction every 2 m of it, and one
  // at main's last keyframe.
  ASSERT_GE(n, 2);
  ASSERT_LE(n, 6);
  for (const Junction& j : net.junctions()) {
    EXPECT_EQ(j.a.route, 0u);
    EXPECT_EQ(j.b.route, 1u);
    // The branch's keyframe at 3 + k metres is where the main route's is: T_a_b is the truth.
    const double za = z_on(net, j.a), zb = 3 + z_on(net, j.b);
    const SE3 truth = Corridor::at(za).inverse() * Corridor::at(zb);
    EXPECT_LT((j.T_a_b.translation() - truth.translation()).norm(), 0.05);
    EXPECT_GE(j.inliers, 40);
  }
}

TEST(Junctions, NoneWhereARouteGoesTheOtherWayOrThroughAnotherPlace) {
  const Corridor c, elsewhere(99);
  RouteNetwork net = RouteNetwork::of(c.route(0, 10), "main");
  net.add_route("back", c.route(10, 0));           // the same corridor, facing the other way
  net.add_route("other", elsewhere.route(0, 10));  // a corridor with other walls
  EXPECT_TRUE(find_junctions(net, 1, c.voc).empty());
  EXPECT_TRUE(find_junctions(net, 2, c.voc).empty());
}

TEST(Junctions, ARouteThatEndsOnAnotherIsLinkedAtItsEndAndTheOthersEndToo) {
  // `spur` joins main at 2 m and ends on it at 7 m; `on` starts at 8 m, before main's end, and
  // goes on. Missions leave a place at a route's end only through a junction at that very
  // keyframe (chains are driven forwards), so the ends are kept whatever the spacing.
  const Corridor c;
  RouteNetwork net = RouteNetwork::of(c.route(0, 10), "main");
  net.add_route("spur", c.route(2, 7));
  for (const Junction& j : find_junctions(net, 1, c.voc)) net.add_junction(j);
  net.add_route("on", c.route(8, 12));
  for (const Junction& j : find_junctions(net, 2, c.voc)) net.add_junction(j);
  const MissionPlan from_spur = plan_mission(net, net.route_end(1), net.route_end(0));
  ASSERT_TRUE(from_spur.path) << from_spur.refusal;
  EXPECT_NEAR(from_spur.path->length_m, 3.0, 0.3);
  const MissionPlan from_main = plan_mission(net, net.route_end(0), net.route_end(2));
  ASSERT_TRUE(from_main.path) << from_main.refusal;
  EXPECT_NEAR(from_main.path->length_m, 2.0, 0.3);
}

TEST(Mission, AStartFixIsTrustedOnlyWhereTheLaserSeesItsPathFree) {
  // The robot at the first keyframe of a 10 m chain along a corridor: the path's first 3 m lie
  // straight ahead.
  const Corridor c;
  const Map chain = c.route(0, 10);
  // A forward-looking camera on the robot (the corridor's own maps use the camera frame as the
  // robot's): camera z along robot x, camera x along robot -y, 0.5 m up.
  SE3 T_rc = SE3::Identity();
  T_rc.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T_rc.translation() = Vec3(0.1, 0, 0.5);
  const LaserGeometry g;
  LaserScan free_ahead, wall_ahead, nothing_valid;
  free_ahead.ranges.assign(g.count, 1.5f);  // walls 1.5 m to the sides...
  for (int i = g.count / 2 - 20; i <= g.count / 2 + 20; ++i)
    free_ahead.ranges[i] = 0.f;             // ...open ahead
  wall_ahead.ranges.assign(g.count, 1.0f);  // a wall 1 m all round: the path runs into it
  nothing_valid.ranges.assign(g.count, std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(start_path_against_laser(chain, SE3::Identity(), T_rc, free_ahead, g), "");
  const std::string into = start_path_against_laser(chain, SE3::Identity(), T_rc, wall_ahead, g);
  EXPECT_NE(into.find("behind what the laser sees"), std::string::npos) << into;
  EXPECT_NE(start_path_against_laser(chain, SE3::Identity(), T_rc, nothing_valid, g), "");
  // A fix that puts the robot turned 90 deg to the right of the route (the path to its left,
  // outside where the open beams look): the same scan contradicts it.
  const SE3 turned = T_rc.inverse() * Pose2{0, 0, -M_PI / 2}.to_se3() * T_rc;
  EXPECT_NE(start_path_against_laser(chain, turned, T_rc, free_ahead, g), "");
}

TEST(Mission, AJunctionIsNeverCrossedTowardsAKeyframeBehindTheRobot) {
  // `spur` starts at 5 m; its only junction links it to main's keyframe near 6 m, 1 m ahead of
  // the spur's start. From the spur onto main is a hop forwards; from main onto the spur would
  // mean turning back.
  const Corridor c;
  RouteNetwork net = RouteNetwork::of(c.route(0, 10), "main");
  net.add_route("spur", c.route(5, 9));
  const auto& kfs = net.route(0).map.keyframes();
  const auto at6 =
      std::min_element(kfs.begin(), kfs.end(), [&](const Keyframe& x, const Keyframe& y) {
        return std::abs(z_on(net, {0, x.id}) - 6) < std::abs(z_on(net, {0, y.id}) - 6);
      });
  Junction j;
  j.a = {0, at6->id};
  j.b = net.route_start(1);
  j.T_a_b = Corridor::at(z_on(net, j.a)).inverse() * Corridor::at(5.0);
  j.inliers = 100;
  ASSERT_LT(j.T_a_b.translation().z(), -0.5);
  net.add_junction(j);
  const MissionPlan on = plan_mission(net, net.route_start(1), net.route_end(0));
  ASSERT_TRUE(on.path) << on.refusal;
  EXPECT_EQ(on.path->junctions, 1);
  const MissionPlan back = plan_mission(net, net.route_start(0), net.route_end(1));
  EXPECT_FALSE(back.path) << back.path->describe(net);
}

TEST(Mission, ShortestPathCrossesAJunctionAndItsChainComposesToTheTruth) {
  const Corridor c;
  const RouteNetwork net = main_and_branch(c);
  const NodeRef from = net.resolve("lobby"), to = net.resolve("dock");
  const MissionPlan plan = plan_mission(net, from, to);
  ASSERT_TRUE(plan.path) << plan.refusal;
  EXPECT_EQ(plan.path->junctions, 1);
  EXPECT_NEAR(plan.path->length_m, 12.0, 0.1);
  EXPECT_EQ(plan.path->steps.front().node, from);
  EXPECT_EQ(plan.path->steps.back().node, to);
  // As one chain, the mission's end is 12 m ahead of its start, composed through the junction.
  const MissionMap m = linearize(net, *plan.path);
  ASSERT_EQ(m.map.size(), plan.path->steps.size());
  const SE3 T = m.map.relative(m.map.keyframes().front().id, m.map.keyframes().back().id);
  EXPECT_LT((T.translation() - Vec3(0, 0, 12)).norm(), 0.05);
  for (const Keyframe& k : m.map.keyframes()) EXPECT_FALSE(k.loop);
  EXPECT_NE(plan.path->describe(net).find("junction"), std::string::npos);
}

TEST(Mission, RoutesAreDrivenOnlyTheWayTheyWereTaughtAndTheRefusalSaysSo) {
  const Corridor c;
  const RouteNetwork net = main_and_branch(c);
  const MissionPlan back = plan_mission(net, net.resolve("dock"), net.resolve("lobby"));
  EXPECT_FALSE(back.path);
  EXPECT_NE(back.refusal.find("direction they were taught"), std::string::npos) << back.refusal;
  // Along the branch and off it again at a junction: the main route's end is reachable.
  const MissionPlan on = plan_mission(net, net.resolve("branch:1"), net.resolve("hall-end"));
  ASSERT_TRUE(on.path) << on.refusal;
  EXPECT_EQ(on.path->junctions, 1);
  EXPECT_THROW(net.resolve("nowhere"), InputError);
  try {
    net.resolve("nowhere");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("lobby"), std::string::npos) << e.what();
  }
}

TEST(Mission, FramesTheRepeatAttachesGoBackToTheKeyframesTheyWereCopiedFrom) {
  const Corridor c;
  RouteNetwork net = main_and_branch(c);
  const MissionPlan plan = plan_mission(net, net.resolve("lobby"), net.resolve("dock"));
  ASSERT_TRUE(plan.path);
  MissionMap m = linearize(net, *plan.path);
  const size_t last = m.map.size() - 1;
  m.map.attach_expanded(m.map.keyframes()[last].id, Corridor::at(0.3),
                        m.map.keyframes()[0].features);
  EXPECT_EQ(merge_expanded(net, m), 1u);
  EXPECT_EQ(net.keyframe(net.resolve("dock")).expanded.size(), 1u);
  EXPECT_EQ(net.route(0).map.stats().expanded_frames, 0u);
}

TEST(RouteNetworkFile, RoundTripKeepsRoutesJunctionsAndPlacesAndOneRouteIsAPlainMap) {
  const test::ScratchDir dir("network_test");
  const Corridor c;
  const RouteNetwork net = main_and_branch(c);
  net.save(dir / "net.rmap");
  const RouteNetwork back = RouteNetwork::load(dir / "net.rmap");
  ASSERT_EQ(back.routes().size(), 2u);
  EXPECT_EQ(back.routes()[1].name, "branch");
  ASSERT_EQ(back.junctions().size(), net.junctions().size());
  EXPECT_TRUE(back.junctions()[0].T_a_b.isApprox(net.junctions()[0].T_a_b));
  EXPECT_EQ(back.resolve("dock"), net.resolve("dock"));
  // Tools that take one route say what the file is instead of misreading it.
  EXPECT_THROW(Map::load(dir / "net.rmap"), InputError);
  // A single route is written as the map file every earlier version reads.
  RouteNetwork::of(c.route(0, 4)).save(dir / "one.rmap");
  EXPECT_EQ(Map::load(dir / "one.rmap").size(), 5u);
  EXPECT_EQ(RouteNetwork::load(dir / "one.rmap").routes().size(), 1u);
  // A corrupt file is refused, naming it.
  {
    std::fstream f(dir / "net.rmap", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(40);
    f.put('\x55');
  }
  EXPECT_THROW(RouteNetwork::load(dir / "net.rmap"), InputError);
}

/// A network file as the format lays it out, with a valid checksum: what a crafted or buggy
/// writer could make. `junction_to` is the keyframe id the one junction points at.
void write_network(const std::filesystem::path& file, const Map& a, const Map& b,
                   uint32_t junction_to, uint64_t routes) {
  BinaryWriter w;
  w.put_bytes("RTNET\0\0\0", 8);
  w.put<uint32_t>(1);
  w.put<uint64_t>(routes);
  for (const auto& [name, m] : {std::pair{std::string("a"), &a}, std::pair{std::string("b"), &b}}) {
    w.put<uint64_t>(name.size());
    w.put_bytes(name.data(), name.size());
    w.put_vector(m->serialize());
  }
  w.put<uint64_t>(1);
  w.put<uint32_t>(0), w.put<uint32_t>(0);            // route a, keyframe 0
  w.put<uint32_t>(1), w.put<uint32_t>(junction_to);  // route b
  for (int i = 0; i < 12; ++i) w.put<double>(i % 5 == 0 ? 1.0 : 0.0);
  w.put<int32_t>(50);
  w.put<uint64_t>(0);  // no places
  w.seal();
  atomic_write(file, w.buffer());
}

TEST(RouteNetworkFile, CraftedFilesWithAValidChecksumAreRefusedNamingWhatIsWrong) {
  const test::ScratchDir dir("network_crafted");
  const Corridor c;
  const Map a = c.route(0, 3), b = c.route(1, 4);
  write_network(dir / "good.rmap", a, b, 0, 2);
  EXPECT_EQ(RouteNetwork::load(dir / "good.rmap").junctions().size(), 1u);
  auto message = [&](uint32_t to, uint64_t routes) {
    write_network(dir / "bad.rmap", a, b, to, routes);
    try {
      RouteNetwork::load(dir / "bad.rmap");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("loaded");
  };
  EXPECT_NE(message(999, 2).find("junction 0"), std::string::npos) << message(999, 2);
  EXPECT_NE(message(0, 1u << 30).find("route count"), std::string::npos);
  EXPECT_NE(message(0, 3).find("bad.rmap"), std::string::npos);  // fewer routes than it says
}

TEST(RouteNetwork, RefusesRoutesOfAnotherCameraAndPlacesNamedTwice) {
  const Corridor c;
  RouteNetwork net = RouteNetwork::of(c.route(0, 4), "main");
  Map other{PinholeCamera{640, 480, 500, 500, 320, 240}, SE3::Identity()};
  other.add(Keyframe{});
  EXPECT_THROW(net.add_route("wide", std::move(other)), InputError);
  EXPECT_THROW(net.add_route("main", c.route(0, 4)), InputError);
  net.add_place("a", net.route_start(0));
  EXPECT_THROW(net.add_place("a", net.route_end(0)), InputError);
  EXPECT_THROW(net.add_place("", net.route_end(0)), InputError);
}

TEST(NetworkLocator, FindsTheRouteAndPlaceOnlyOnceFramesAgreeAndNeverOffTheMap) {
  const Corridor c, elsewhere(99);
  RouteNetwork net = RouteNetwork::of(c.route(0, 10), "main");
  net.add_route("other", elsewhere.route(0, 10));
  // Standing 5.4 m along the second route's corridor.
  NetworkLocator locate(net, c.voc);
  std::optional<NetworkFix> fix;
  int frames = 0;
  while (!fix && frames < 6) fix = locate.localize(elsewhere.frame(5.4), SE3::Identity()), ++frames;
  ASSERT_TRUE(fix);
  EXPECT_GE(frames, 3);  // confirmed by consecutive frames, not trusted from the first
  EXPECT_EQ(fix->node.route, 1u);
  EXPECT_NEAR(z_on(net, fix->node) + fix->match.T_k_c.translation().z(), 5.4, 0.05);
  // Further along than the taught route reaches: its last keyframe sees what the robot sees, 3 m
  // ahead of it, but a mission would first drive 3 m where nothing was taught. No fix.
  RouteNetwork short_net = RouteNetwork::of(c.route(0, 3), "short");
  NetworkLocator beyond(short_net, c.voc);
  for (int i = 0; i < 6; ++i) EXPECT_FALSE(beyond.localize(c.frame(6.0), SE3::Identity()));
  NetworkLocator loose(short_net, c.voc, {}, {.lateral_m = 1.0, .along_m = 10.0});
  std::optional<NetworkFix> far;
  for (int i = 0; i < 6 && !far; ++i) far = loose.localize(c.frame(6.0), SE3::Identity());
  ASSERT_TRUE(far);  // the control: without the bound it is trusted
  EXPECT_NEAR(far->match.T_k_c.translation().z(), 3.0, 0.1);
  // In a corridor never taught: no fix, whatever the frames.
  const Corridor never(1234);
  NetworkLocator off(net, c.voc);
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(off.localize(never.frame(5.0), SE3::Identity()));
}

TEST(LookAround, TurnsLeftThenRightThenBackAndNeverFurtherThanTheSweep) {
  LookAround look({.wait_s = 1.0, .sweep_deg = 45, .turn_rate = 0.35});
  double yaw = 0.3, lo = yaw, hi = yaw, t = 0;
  bool moved_early = false;
  for (; t < 60 && !look.done(); t += 0.1) {
    const double w = look.turn_rate(t, yaw);
    moved_early = moved_early || (t < 1.0 && w != 0);
    yaw += 0.1 * w;
    lo = std::min(lo, yaw), hi = std::max(hi, yaw);
  }
  EXPECT_FALSE(moved_early);
  ASSERT_TRUE(look.done());
  EXPECT_NEAR(hi - 0.3, M_PI / 4, 0.04);
  EXPECT_NEAR(lo - 0.3, -M_PI / 4, 0.04);
  EXPECT_NEAR(yaw, 0.3, 0.04);  // back where it started, then it stands
  EXPECT_EQ(look.turn_rate(t + 1, yaw), 0);
}

TEST(LookAround, RoomToTurnOnlyWhenNothingTheLaserSeesIsWithinTheRadius) {
  LaserGeometry g;  // 181 deg ahead, 0.22 m ahead of the base
  LaserScan scan;
  scan.ranges.assign(static_cast<size_t>(g.count), 0.0f);  // no returns: free
  EXPECT_TRUE(room_to_turn(scan, g, 0.45));
  scan.ranges[0] = 0.3f;  // to the right of the laser: 0.37 m from the base
  EXPECT_FALSE(room_to_turn(scan, g, 0.45));
  EXPECT_TRUE(room_to_turn(scan, g, 0.3));
  scan.ranges[0] = std::nanf("");  // unknown is not free
  EXPECT_FALSE(room_to_turn(scan, g, 0.3));
  EXPECT_FALSE(room_to_turn(LaserScan{}, g, 0.3));
}

}  // namespace
}  // namespace retrace
