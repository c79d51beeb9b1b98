#include "sim/closed_loop.hpp"
#include "sim/sim_teach_drive.hpp"
#include "support/scratch.hpp"

#include <gtest/gtest.h>

using namespace retrace;
using namespace retrace::sim;

namespace {
const Vocabulary& vocabulary() {
  static const Vocabulary v =
      Vocabulary::load(std::string(RETRACE_SOURCE_DIR) + "/data/vocab/default.rvoc");
  return v;
}
}  // namespace

// A short closed loop in CI time: teach the hallway, repeat from an offset start, arrive.
TEST(ClosedLoop, HallwayRepeatArrivesAtTheTaughtEnd) {
  ClosedLoopOptions opt;
  opt.sim.width = 320, opt.sim.height = 240;
  opt.seed = 3;
  const ClosedLoopReport r = run_closed_loop(load_scenario("hallway"), vocabulary(), opt);
  EXPECT_TRUE(r.success) << r.status;
  EXPECT_LT(r.endpoint_error_m, 0.15);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_GT(r.localizations, r.frames / 2);
  EXPECT_LT(r.keyframes_clustered, r.keyframes_raw);
}

// Redundancy reduction on a simulated office teach: at most a third of the raw keyframes remain,
// and each dropped keyframe's points are represented in its representative.
TEST(ClosedLoop, OfficeClusteringKeepsAThirdAndRepresentsDroppedPoints) {
  const Scenario s = load_scenario("office");
  SimConfig sc;
  sc.width = 320, sc.height = 240;
  Simulator sim(s, Phase::Teach, sc, 1);
  const Calibration calib = sim.calibration();
  TeachConfig tc;
  tc.cluster = false;  // keep the raw map, cluster below
  Teacher teacher(vocabulary(), calib.stereo, calib.T_robot_camera, tc);
  SimTeachDrive drive(sim, s.teach_route, s.teach_speed, 0.1, 200);
  const TeachDriveResult driven = drive_teach(teacher, drive);
  ASSERT_TRUE(driven.reached_end);
  // Images were rendered only for the keyframes (and the final frame, which may not be one).
  EXPECT_GE(driven.images, teacher.stats().keyframes_raw);
  EXPECT_LE(driven.images, teacher.stats().keyframes_raw + 1);
  Map raw = teacher.finish();
  std::vector<BowVector> bows;
  for (const auto& k : raw.keyframes())
    bows.push_back(vocabulary().transform(k.features.descriptors));
  Map clustered = raw;
  const ClusterReport rep = cluster_keyframes(clustered, bows, TeachConfig{});
  std::printf("office clustering: %zu -> %zu keyframes, %zu -> %zu points\n", rep.keyframes_before,
              rep.keyframes_after, rep.points_before, rep.points_after);
  EXPECT_LE(3 * rep.keyframes_after, rep.keyframes_before);
  // Representation: every point of a dropped keyframe that projects into its representative's view
  // (with the margin the merge allows) has a point there within 5 px and 50 bits.
  const PinholeCamera& K = clustered.camera();
  size_t checked = 0, represented = 0;
  for (const auto& r : clustered.keyframes()) {
    for (const KeyframeId dropped : r.merged) {
      const Keyframe& d = raw.at(dropped);
      const SE3 T_r_d = raw.relative(r.id, dropped);
      for (size_t n = 0; n < d.features.size(); ++n) {
        const Vec3 p = T_r_d * d.features.points[n].cast<double>();
        if (p.z() < 0.2) continue;
        const Vec2 u(K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy);
        if (u.x() < -0.5 * K.width || u.x() > 1.5 * K.width || u.y() < -0.5 * K.height ||
            u.y() > 1.5 * K.height)
          continue;
        ++checked;
        for (size_t m = 0; m < r.features.size(); ++m)
          if ((r.features.pixels[m].cast<double>() - u).norm() < 5.0 &&
              hamming(r.features.descriptors[m], d.features.descriptors[n]) < 50) {
            ++represented;
            break;
          }
      }
    }
  }
  ASSERT_GT(checked, 1000u);
  // The per-keyframe point cap may drop a few; nearly all must be there.
  EXPECT_GE(static_cast<double>(represented) / checked, 0.9) << represented << " of " << checked;
}

// A mission over a route network: the office taught as three routes. From the lobby to the room
// the path leaves the main route at a junction and arrives; from the room nothing taught leads
// on (refused before moving); from a place never taught the robot is lost without moving.
TEST(ClosedLoop, MissionAcrossAJunctionArrivesAndImpossibleOnesNeverMove) {
  const Scenario s = load_scenario("office-network");
  const auto dir = std::filesystem::temp_directory_path() / "retrace_mission_test";
  std::filesystem::remove_all(dir);
  ClosedLoopOptions opt;
  opt.sim.width = 320, opt.sim.height = 240;
  opt.out = dir / "room";
  opt.from = "lobby", opt.to = "room";
  const ClosedLoopReport r = run_closed_loop(s, vocabulary(), opt);
  ASSERT_TRUE(r.mission);
  EXPECT_TRUE(r.success) << r.status << ": " << r.message;
  EXPECT_LT(r.endpoint_error_m, 0.10);
  EXPECT_EQ(r.collisions, 0);
  EXPECT_EQ(r.mission->junctions, 1) << r.mission->path;
  EXPECT_LT(r.mission->located_error_m, 0.2);
  // The same network, given: no teach.
  ClosedLoopOptions again = opt;
  again.map_in = dir / "room" / "map.rmap";
  again.out.clear();
  again.from = "room", again.to = "north";
  const ClosedLoopReport refused = run_closed_loop(s, vocabulary(), again);
  EXPECT_EQ(refused.status, "refused") << refused.message;
  EXPECT_LT(refused.repeat_distance_m, 0.01);
  EXPECT_NE(refused.mission->refusal.find("direction they were taught"), std::string::npos);
  again.from = "pose:-0.25,4,90";  // the left corridor, never driven
  again.locate_timeout_s = 8;
  const ClosedLoopReport lost = run_closed_loop(s, vocabulary(), again);
  EXPECT_EQ(lost.status, "lost") << lost.message;
  EXPECT_LT(std::hypot(lost.stopped_x + 0.25, lost.stopped_y - 4), 0.05);
  // Lost on its path (here: a repeat that gives up before its first match can come), the
  // robot localises on the whole network again and plans anew, as often as allowed, then it is
  // lost for good, never having driven.
  ClosedLoopOptions giving_up = again;
  giving_up.from = "lobby", giving_up.to = "room";
  giving_up.repeat.lost_timeout_s = 0.1;           // lost after 0.1 s without a goal...
  giving_up.repeat.localizer.confirm_frames = 10;  // ...while a match takes 10 frames (1 s)
  const ClosedLoopReport relocalized = run_closed_loop(s, vocabulary(), giving_up);
  EXPECT_EQ(relocalized.status, "lost") << relocalized.message;
  EXPECT_EQ(relocalized.mission->relocalizations, 2);
  EXPECT_FALSE(relocalized.mission->path.empty());
  EXPECT_LT(relocalized.repeat_distance_m, 0.05);
  std::filesystem::remove_all(dir);
}

// A repeat that did not arrive teaches the saved map nothing: its frames may carry the error
// that stopped it. Here the office changed since the teach (frames are attached) and the repeat
// runs out of time part-way. Kept only when asked for.
TEST(ClosedLoop, ARepeatThatDidNotArriveAddsNoFramesToTheSavedMap) {
  const test::ScratchDir dir("unfinished_learning");
  ClosedLoopOptions opt;
  opt.sim.width = 320, opt.sim.height = 240;
  opt.timeout_factor = 0;  // 60 s: about half the route
  opt.save_expanded = true;
  opt.out = dir / "dropped";
  const Scenario s = load_scenario("office-changed");
  const ClosedLoopReport dropped = run_closed_loop(s, vocabulary(), opt);
  EXPECT_EQ(dropped.status, "timeout") << dropped.message;
  ASSERT_GT(dropped.expanded_frames, 0);
  const Map without = Map::load(opt.out / "map-expanded.rmap");
  EXPECT_EQ(without.stats().expanded_frames, 0u);
  EXPECT_TRUE(without.experiences().empty());

  opt.learn_unfinished = true;
  opt.out = dir / "kept";
  const ClosedLoopReport kept = run_closed_loop(s, vocabulary(), opt);
  EXPECT_EQ(kept.status, "timeout");
  const Map with = Map::load(opt.out / "map-expanded.rmap");
  EXPECT_EQ(with.stats().expanded_frames, static_cast<size_t>(kept.expanded_frames));
  ASSERT_EQ(with.experiences().size(), 1u);
}

// A camera covered mid-repeat (a lens cap, mud) shows nothing: the robot stands within half a
// second and drives on once it sees again. Without the check (the control) it takes the blank
// images for an unfamiliar view and drives through on odometry alone.
TEST(ClosedLoop, ACoveredCameraStopsTheRobotUntilItSeesAgain) {
  Scenario s = load_scenario("hallway");
  ClosedLoopOptions opt;
  opt.sim.width = 320, opt.sim.height = 240;
  opt.seed = 5;
  const ClosedLoopReport clear = run_closed_loop(s, vocabulary(), opt);
  ASSERT_TRUE(clear.arrived) << clear.status;

  s.repeat.camera_covered_from_s = 6.0;
  s.repeat.camera_covered_for_s = 8.0;
  const ClosedLoopReport covered = run_closed_loop(s, vocabulary(), opt);
  EXPECT_TRUE(covered.arrived) << covered.status << ": " << covered.message;
  EXPECT_EQ(covered.collisions, 0);
  EXPECT_LT(covered.endpoint_error_m, 0.15);
  EXPECT_GE(covered.blank_frames, 75);  // 8 s at 10 Hz, less a frame at either end
  // It stood for the 7.5 s the cover lasted past the half second allowed.
  EXPECT_GT(covered.duration_s, clear.duration_s + 6.5);

  ClosedLoopOptions unchecked = opt;
  unchecked.repeat.blank_image_timeout_s = 0;
  const ClosedLoopReport drove = run_closed_loop(s, vocabulary(), unchecked);
  EXPECT_LT(drove.duration_s, clear.duration_s + 3.0);  // drove on through the blank stretch

  // Covered for good: it never drives more than the way to the cover and half a second more.
  s.repeat.camera_covered_for_s.reset();
  opt.timeout_factor = 1.0;
  const ClosedLoopReport blind = run_closed_loop(s, vocabulary(), opt);
  EXPECT_FALSE(blind.arrived);
  EXPECT_EQ(blind.collisions, 0);
  EXPECT_LT(blind.repeat_distance_m, 0.3 * (6.0 + 0.5) + 0.1);
  EXPECT_NE(blind.message.find("camera shows nothing"), std::string::npos) << blind.message;
}
