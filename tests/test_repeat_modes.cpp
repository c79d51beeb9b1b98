// The repeat state machine driven by scripted worlds: a synthetic map along a straight route, a
// laser ray cast against walls and boxes, a kinematic robot, and one match at the start that
// gives the goal list. No rendering, no images.
#include "retrace/repeat/controller.hpp"
#include "retrace/repeat/footprint.hpp"
#include "support/scripted_world.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <set>

using namespace retrace;
using retrace::test::ScriptedBox;
using retrace::test::ScriptedWorld;

namespace {

/// A map of keyframes every 0.5 m along x from 0 to `length` (camera = robot frame).
Map straight_map(double length) {
  Map map(PinholeCamera{}, SE3::Identity());
  const int n = static_cast<int>(std::lround(length / 0.5));
  for (int i = 0; i <= n; ++i) {
    Keyframe k;
    if (i > 0) k.T_prev_this = Pose2{0.5, 0, 0}.to_se3();
    map.add(k);
  }
  return map;
}

struct Drive {
  std::vector<RepeatStatus> modes;  ///< per step
  std::vector<std::string> messages;
  std::vector<Pose2> poses;
  RepeatStatus final_status = RepeatStatus::Localising;
  double end_time = 0;
  double min_clearance = 1e9;  ///< robot centre to the nearest box or wall point, over the run
  double min_at = 0;           ///< when
  /// The robot's footprint (Footprint{}) to the nearest box or wall, over the run; negative
  /// when they overlap
  double min_gap = 1e9;
  double min_gap_at = 0;  ///< when
  bool saw(RepeatStatus s) const { return std::find(modes.begin(), modes.end(), s) != modes.end(); }
};

/// Distance from p to the nearest segment of the world at time t.
double clearance(const ScriptedWorld& w, const Vec2& p, double t) {
  double best = 1e9;
  for (const auto& s : w.segments(t)) {
    const Vec2 e = s.b - s.a;
    const double u = std::clamp((p - s.a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (s.a + e * u - p).norm());
  }
  return best;
}

/// Gap between the robot's footprint rectangle at p and the world at time t (boxes and walls),
/// from its outline sampled every 2 cm; -1 when a box's corner lies inside the footprint.
double footprint_gap(const ScriptedWorld& w, const Pose2& p, double t) {
  const Footprint f;
  const double c = std::cos(p.yaw), s = std::sin(p.yaw);
  auto to_world = [&](double x, double y) {
    return Vec2(p.x + c * x - s * y, p.y + s * x + c * y);
  };
  for (const auto& b : w.boxes) {
    const Vec2 ctr = b.at(t);
    for (const double sx : {-1.0, 1.0})
      for (const double sy : {-1.0, 1.0}) {
        const Vec2 d = Vec2(ctr.x() + sx * b.half.x(), ctr.y() + sy * b.half.y()) - Vec2(p.x, p.y);
        if (std::abs(c * d.x() + s * d.y()) < f.half_length() &&
            std::abs(-s * d.x() + c * d.y()) < f.half_width())
          return -1;
      }
  }
  double best = 1e9;
  const auto segs = w.segments(t);
  const double hl = f.half_length(), hw = f.half_width();
  const Vec2 corners[4] = {to_world(-hl, -hw), to_world(hl, -hw), to_world(hl, hw),
                           to_world(-hl, hw)};
  for (int k = 0; k < 4; ++k) {
    const Vec2 a = corners[k], e = corners[(k + 1) % 4] - a;
    const int n = static_cast<int>(std::ceil(e.norm() / 0.02));
    for (int i = 0; i <= n; ++i) {
      const Vec2 q = a + e * (static_cast<double>(i) / n);
      for (const auto& sg : segs) {
        const Vec2 se = sg.b - sg.a;
        const double u = std::clamp((q - sg.a).dot(se) / se.squaredNorm(), 0.0, 1.0);
        best = std::min(best, (sg.a + se * u - q).norm());
      }
    }
  }
  return best;
}

/// Drives the controller in the world for at most `seconds` (kinematic robot, exact odometry).
/// `drop_scan`: steps (by time) on which the laser is missing. `rematch_s` > 0: besides the
/// match at the start, an exact match to the keyframe ahead every so often while the robot
/// faces along a straight_map's route (as the cameras would give), else none. `corrupt`
/// changes each scan as a faulty laser would (at the pose, at the time).
struct DriveExtras {
  /// Each scan comes this many steps after it was taken, given with the pose then when
  /// `tell_scan_pose`.
  int late_steps = 0;
  bool tell_scan_pose = true;
  /// Poses the robot came over before the drive, one per step (fed with their scans, no match):
  /// what it knows of the ground behind it.
  std::vector<Pose2> came_over;
};
DriveExtras late_scans(int steps, bool tell_scan_pose) {
  DriveExtras e;
  e.late_steps = steps, e.tell_scan_pose = tell_scan_pose;
  return e;
}
Drive drive(ScriptedWorld& w, const Map& map, double seconds, RepeatConfig cfg = {},
            Pose2 start = {0, 0, 0}, const std::function<bool(double)>& drop_scan = {},
            double rematch_s = 0,
            const std::function<void(LaserScan&, const Pose2&, double)>& corrupt = {},
            const DriveExtras& extras = {}) {
  RepeatController c(map, w.laser(), cfg);
  Drive d;
  Pose2 p = start;
  const double dt = 0.1;
  const double t0 = dt * static_cast<double>(extras.came_over.size());
  for (size_t k = 0; k < extras.came_over.size(); ++k) {
    const LaserScan scan = w.scan(extras.came_over[k], 0);
    c.step(extras.came_over[k], &scan, std::nullopt, dt * static_cast<double>(k));
  }
  std::deque<std::pair<LaserScan, Pose2>> taken;  // the late laser's scans on their way
  for (double t = 0; t < seconds; t += dt) {
    taken.emplace_back(w.scan(p, t), p);
    if (static_cast<int>(taken.size()) > extras.late_steps + 1) taken.pop_front();
    LaserScan scan = taken.front().first;
    const std::optional<Pose2> scan_pose = extras.late_steps > 0 && extras.tell_scan_pose
                                               ? std::optional(taken.front().second)
                                               : std::nullopt;
    if (corrupt) corrupt(scan, p, t);
    std::optional<Localization> match;
    if (t == 0) {
      Localization l;
      l.keyframe = map.keyframes().front().id;
      l.T_k_c = p.to_se3();  // the robot at `start` in the first keyframe's frame
      match = l;
    } else if (rematch_s > 0 && std::fmod(t + 1e-9, rematch_s) < dt && std::abs(p.yaw) < 0.5) {
      const auto& kfs = map.keyframes();
      const size_t i =
          std::min(kfs.size() - 1, static_cast<size_t>(std::max(0.0, std::ceil(p.x / 0.5))));
      Localization l;
      l.keyframe = kfs[i].id;
      l.T_k_c = Pose2{p.x - 0.5 * static_cast<double>(i), p.y, p.yaw}.to_se3();
      match = l;
    }
    const bool dropped = drop_scan && drop_scan(t);
    const ControlOutput out = c.step(p, dropped ? nullptr : &scan, match, t0 + t, scan_pose);
    EXPECT_TRUE(std::isfinite(out.v) && std::isfinite(out.w));
    if (dropped) {
      EXPECT_EQ(out.v, 0);
      EXPECT_EQ(out.w, 0);
    }
    d.modes.push_back(out.status);
    d.messages.push_back(out.message);
    d.poses.push_back(p);
    d.final_status = out.status;
    d.end_time = t;
    if (clearance(w, {p.x, p.y}, t) < d.min_clearance) d.min_at = t;
    d.min_clearance = std::min(d.min_clearance, clearance(w, {p.x, p.y}, t));
    if (const double gap = footprint_gap(w, p, t); gap < d.min_gap)
      d.min_gap = gap, d.min_gap_at = t;
    if (is_final(out.status)) break;
    const double mid = p.yaw + out.w * dt / 2;
    p.x += out.v * dt * std::cos(mid);
    p.y += out.v * dt * std::sin(mid);
    p.yaw = wrap_angle(p.yaw + out.w * dt);
  }
  return d;
}

/// A match to the first keyframe, the robot on it.
Localization at_start(const Map& map) {
  Localization l;
  l.keyframe = map.keyframes().front().id;
  l.T_k_c = SE3::Identity();
  return l;
}

/// The robot's footprint (0.5 x 0.45 m) touches nothing when its centre keeps this clearance.
constexpr double kInscribed = 0.225;

}  // namespace

TEST(RepeatModes, FollowsAnOpenRouteAndArrives) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  const Map map = straight_map(8);
  const Drive d = drive(w, map, 60);
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_NEAR(d.poses.back().x, 8.0, 0.05);
  EXPECT_NEAR(d.poses.back().y, 0.0, 0.05);
  EXPECT_FALSE(d.saw(RepeatStatus::Detouring));
  EXPECT_FALSE(d.saw(RepeatStatus::Waiting));
  EXPECT_LT(d.end_time, 8.0 / 0.3 + 8);  // no dawdling: the paper's 0.3 m/s
}

TEST(RepeatModes, DetoursAroundAWideBoxAndRejoinsTheRoute) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  // Leaves 1.0 m between its left side and the left wall: a sidestep of about 0.8 m.
  w.boxes.push_back({{4.5, -0.5}, {0.5, 1.0}, {}});
  const Map map = straight_map(9);
  const Drive d = drive(w, map, 90);
  EXPECT_TRUE(d.saw(RepeatStatus::Detouring));
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_NEAR(d.poses.back().x, 9.0, 0.05);
  EXPECT_NEAR(d.poses.back().y, 0.0, 0.05);
  EXPECT_GT(d.min_clearance, kInscribed);
  // Never further from the route than the detour bound.
  for (const auto& p : d.poses)
    EXPECT_LT(std::abs(p.y), RepeatConfig{}.detour.max_route_distance_m);
}

TEST(RepeatModes, WaitsForAPersonCrossingThenGoesOn) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 2.0);
  // One crossing at 0.5 m/s, starting when the robot is about 1.5 m away, ending at the far wall.
  w.boxes.push_back({{3.2, -0.75}, {0.2, 0.2}, [](double t) {
                       const double y = -0.75 + 0.5 * std::max(0.0, t - 5.5);
                       return Vec2(3.2, std::min(0.75, y));
                     }});
  const Map map = straight_map(8);
  const Drive d = drive(w, map, 80);
  EXPECT_TRUE(d.saw(RepeatStatus::Waiting));
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_GT(d.min_clearance, kInscribed);
}

TEST(RepeatModes, BlockedWallToWallEndsBlockedWithoutWandering) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  w.walls.push_back({{4, -1.5}, {4, 1.5}});
  const Map map = straight_map(8);
  RepeatConfig cfg;
  const Drive d = drive(w, map, 120, cfg);
  ASSERT_EQ(d.final_status, RepeatStatus::Blocked) << d.messages.back();
  // It stops in front of the wall, within the timeout of first facing it, and never goes round.
  EXPECT_LT(d.end_time, 4.0 / 0.3 + cfg.blocked_timeout_s + 15);
  EXPECT_GT(d.end_time, cfg.blocked_timeout_s);
  EXPECT_GT(d.min_clearance, kInscribed);
  for (const auto& p : d.poses) EXPECT_LT(p.x, 4.0);
}

TEST(RepeatModes, ALaserDropoutStopsAndPausesTheTimers) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  w.walls.push_back({{4, -1.5}, {4, 1.5}});
  const Map map = straight_map(8);
  const Drive plain = drive(w, map, 150);
  // The same, with the laser missing for 15 s once the robot stands before the wall.
  const Drive dropped =
      drive(w, map, 150, {}, {0, 0, 0}, [](double t) { return t > 20 && t < 35; });
  ASSERT_EQ(plain.final_status, RepeatStatus::Blocked);
  ASSERT_EQ(dropped.final_status, RepeatStatus::Blocked);
  EXPECT_EQ(plain.messages.back(), dropped.messages.back());
  EXPECT_NEAR(dropped.end_time - plain.end_time, 15.0, 1.0);
  EXPECT_NE(
      std::find(dropped.messages.begin(), dropped.messages.end(), "laser scan missing: stopped"),
      dropped.messages.end());
}

TEST(RepeatModes, ABoxTheLaserCannotSeeIsNeverDrivenInto) {
  // A box whose surface returns nothing valid (black, or glass): the beams that would hit it
  // read NaN. Read as free space, the robot drove into it.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  w.boxes.push_back({{3.0, 0}, {0.3, 0.3}, {}});
  ScriptedWorld without = w;
  without.boxes.clear();
  const auto black_box = [&](LaserScan& s, const Pose2& p, double t) {
    const LaserScan bare = without.scan(p, t);
    for (size_t i = 0; i < s.ranges.size(); ++i)
      if (s.ranges[i] != bare.ranges[i]) s.ranges[i] = NAN;
  };
  const Map map = straight_map(8);
  const Drive d = drive(w, map, 60, {}, {0, 0, 0}, {}, 0, black_box);
  EXPECT_NE(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_GT(d.min_gap, 0) << "touched at " << d.min_gap_at << " s";
  std::printf("black box: %s after %.1f s, %.2f m before it\n", d.messages.back().c_str(),
              d.end_time, 3.0 - 0.3 - 0.25 - d.poses.back().x);
  for (const auto& p : d.poses) EXPECT_LT(p.x, 3.0 - 0.3 - 0.25);
}

TEST(RepeatModes, AFewLostBeamsAmidFreeSpaceAndWallsDoNotStopTheRobot) {
  // Isolated dropouts (every 15th beam, and pairs beside it) are filled from their neighbours.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  const auto dropouts = [](LaserScan& s, const Pose2&, double) {
    for (size_t i = 0; i + 1 < s.ranges.size(); i += 15) s.ranges[i] = s.ranges[i + 1] = NAN;
  };
  const Map map = straight_map(8);
  const Drive d = drive(w, map, 60, {}, {0, 0, 0}, {}, 0, dropouts);
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_NEAR(d.poses.back().x, 8.0, 0.05);
  EXPECT_FALSE(d.saw(RepeatStatus::Waiting));
}

TEST(RepeatModes, AScanThatMeasuredNothingOrTooCloseStops) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  const Map map = straight_map(8);
  // From 5 to 10 s every beam is NaN; from 15 to 18 s every beam is too close (-inf).
  const auto faults = [](LaserScan& s, const Pose2&, double t) {
    if (t > 5 && t < 10) std::fill(s.ranges.begin(), s.ranges.end(), NAN);
    if (t > 15 && t < 18) std::fill(s.ranges.begin(), s.ranges.end(), -INFINITY);
  };
  RepeatController c(map, w.laser(), {});
  Pose2 p;
  bool stopped_blind = false, moved_after = false;
  for (double t = 0; t < 25; t += 0.1) {
    LaserScan scan = w.scan(p, t);
    faults(scan, p, t);
    std::optional<Localization> match;
    if (t == 0) match = at_start(map);
    const ControlOutput out = c.step(p, &scan, match, t);
    if (t > 5.05 && t < 9.95) {
      EXPECT_EQ(out.v, 0) << t;
      EXPECT_EQ(out.w, 0) << t;
      stopped_blind |= out.message.find("measured") != std::string::npos;
    }
    if (t > 15.3 && t < 17.95) {
      EXPECT_LE(out.v, 0) << t;  // something at the laser: never forwards (it may back off)
    }
    if (t > 20) moved_after |= out.v > 0.1;
    p.x += out.v * 0.1 * std::cos(p.yaw);
    p.y += out.v * 0.1 * std::sin(p.yaw);
    p.yaw = wrap_angle(p.yaw + out.w * 0.1);
  }
  EXPECT_TRUE(stopped_blind);
  EXPECT_TRUE(moved_after) << "it goes on once the laser measures again";
}

TEST(RepeatModes, ATimeThatDoesNotAdvanceAllowsNoChangeOfCommand) {
  // Zero or repeated stamps (a driver that stamps nothing): the rate limits still hold, so the
  // command stays where it was instead of jumping to full speed.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  const Map map = straight_map(8);
  RepeatConfig cfg;
  RepeatController c(map, w.laser(), cfg);
  const LaserScan scan = w.scan({}, 0);
  const Localization match = at_start(map);
  double last_v = 0;
  for (int k = 0; k < 20; ++k) {
    const ControlOutput out = c.step({}, &scan, k == 0 ? std::optional(match) : std::nullopt, 5.0);
    EXPECT_LE(out.v - last_v, cfg.planner.max_accel * cfg.first_step_dt_s + 1e-9) << k;
    if (k > 0) {
      EXPECT_EQ(out.v, last_v) << k;
    }
    last_v = out.v;
  }
  // Time going on again: the command grows, at most at max_accel.
  for (int k = 1; k <= 10; ++k) {
    const ControlOutput out = c.step({}, &scan, std::nullopt, 5.0 + 0.1 * k);
    EXPECT_LE(out.v - last_v, cfg.planner.max_accel * 0.1 + 1e-9) << k;
    last_v = out.v;
  }
  EXPECT_GT(last_v, 0.2);
}

TEST(RepeatModes, NoMatchEverEndsLost) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  const Map map = straight_map(8);
  RepeatController c(map, w.laser(), {});
  RepeatStatus s = RepeatStatus::Localising;
  double t = 0;
  for (; t < 100 && !is_final(s); t += 0.1) {
    const LaserScan scan = w.scan({0, 0, 0}, t);
    const ControlOutput out = c.step({0, 0, 0}, &scan, std::nullopt, t);
    s = out.status;
    if (!is_final(s)) {
      EXPECT_EQ(s, RepeatStatus::Localising);
    }
  }
  EXPECT_EQ(s, RepeatStatus::Lost);
  EXPECT_NEAR(t, RepeatConfig{}.lost_timeout_s, 0.5);
}

TEST(RepeatModes, TooCloseToAWallRecoversByTurning) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  // Facing the left wall, its front 0.2 m from it, having driven up to it; the route straight
  // on along x.
  w.walls.push_back({{-2, 0.45}, {12, 0.45}});
  const Map map = straight_map(6);
  DriveExtras came;
  for (int k = 0; k <= 10; ++k) came.came_over.push_back({0, -0.5 + 0.05 * k, M_PI / 2});
  const Drive d = drive(w, map, 60, {}, {0, 0.0, M_PI / 2}, {}, 0, {}, came);
  EXPECT_TRUE(d.saw(RepeatStatus::Recovering));
  EXPECT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_GT(d.min_clearance, kInscribed);
  // Started there, it knows nothing behind it and may not move off towards the wall: it never
  // turns its rear corners over ground it does not know (beyond its first 0.05 rad), and ends
  // blocked. Turning blind (known_ground_only off) it recovers as before.
  const Drive standing = drive(w, map, 60, {}, {0, 0.0, M_PI / 2});
  EXPECT_EQ(standing.final_status, RepeatStatus::Blocked) << standing.messages.back();
  for (const Pose2& p : standing.poses)
    EXPECT_NEAR(p.yaw, M_PI / 2, RepeatConfig{}.blind_turn_rad + 1e-9);
  RepeatConfig blind;
  blind.known_ground_only = false;
  const Drive turned_blind = drive(w, map, 60, blind, {0, 0.0, M_PI / 2});
  EXPECT_EQ(turned_blind.final_status, RepeatStatus::Arrived) << turned_blind.messages.back();
}

TEST(RepeatModes, MatchesAreBoundedByRouteProgress) {
  // A route that comes back to its start: two laps of a 4 m square, keyframes every 0.5 m.
  Map map(PinholeCamera{}, SE3::Identity());
  for (int i = 0; i < 64; ++i) {
    Keyframe k;
    if (i > 0) k.T_prev_this = Pose2{0.5, 0, i % 8 == 0 ? M_PI / 2 : 0.0}.to_se3();
    map.add(k);
  }
  ScriptedWorld w;
  RepeatController c(map, w.laser(), {});
  const auto [lo, hi] = c.match_bounds();
  EXPECT_EQ(lo, 0u);
  // The horizon reaches 18 m of chain: well into the first lap (16 m), never the second lap's
  // second half.
  EXPECT_GE(hi, 30u);
  EXPECT_LE(hi, 40u);
}

TEST(RepeatModes, GivesWayToACartThatComesDownTheMiddleAndDoesNotStop) {
  // A 2.6 m corridor; a 0.6 x 0.5 m cart pushed blind down its middle at 0.5 m/s, towards the
  // robot, through wherever the robot stands. Standing or backing away ends in a collision; the
  // robot must pull aside out of its path, let it pass, and go on to the end.
  for (const double width : {2.6, 3.2}) {
    ScriptedWorld w;
    w.walls = retrace::test::corridor(-3, 14, width);
    w.boxes.push_back({{11, 0}, {0.4, 0.4}, [](double t) { return Vec2(11 - 0.5 * t, 0.0); }});
    const Map map = straight_map(10);
    const Drive d = drive(w, map, 120);
    EXPECT_TRUE(d.saw(RepeatStatus::GivingWay)) << width;
    ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << width << ": " << d.messages.back();
    EXPECT_NEAR(d.poses.back().x, 10.0, 0.05);
    EXPECT_GT(d.min_clearance, kInscribed) << width << " at " << d.min_at << " s";  // no contact
    for (const auto& p : d.poses)  // within the corridor's bound
      EXPECT_LT(std::abs(p.y), RepeatConfig{}.detour.max_route_distance_m);
  }
}

TEST(RepeatModes, GivingWayFollowsACartThatComesNearerThanItsLineFromAfarSaid) {
  // Seen from afar the cart comes down the right half (y = -0.35); from 7 m on it drifts to
  // y = +0.25 (as a line estimated at 5 m can be tenths of a metre off). A place chosen for the
  // first line alone is in the cart's way: the robot must move further aside, on the same side.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-3, 16, 2.8);
  w.boxes.push_back({{13, -0.35}, {0.3, 0.25}, [](double t) {
                       const double x = 13 - 0.5 * t;
                       const double y = -0.35 + 0.6 * std::clamp((7 - x) / 3, 0.0, 1.0);
                       return Vec2(x, y);
                     }});
  const Drive d = drive(w, straight_map(10), 120);
  EXPECT_TRUE(d.saw(RepeatStatus::GivingWay));
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_GT(d.min_clearance, kInscribed) << "at " << d.min_at << " s";  // no contact
  for (const auto& p : d.poses)
    EXPECT_LT(std::abs(p.y), RepeatConfig{}.detour.max_route_distance_m);
  // It stood on the side it first chose (left): never crossed the cart's path.
  double lowest_while_near = 1e9;
  for (size_t k = 0; k < d.poses.size(); ++k) {
    const double cart_x = 13 - 0.5 * (static_cast<double>(k) * 0.1);
    if (std::abs(cart_x - d.poses[k].x) < 1.0)
      lowest_while_near = std::min(lowest_while_near, d.poses[k].y);
  }
  EXPECT_GT(lowest_while_near, 0.25 + 0.25 + kInscribed);
}

TEST(RepeatModes, WithoutGivingWayTheSameCartPushesTheRobotBack) {
  // The control case of the test above: with give_way off the robot waits and backs away, and
  // the cart reaches it (what the give-way behaviour exists for).
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-3, 14, 2.6);
  w.boxes.push_back({{11, 0}, {0.4, 0.4}, [](double t) { return Vec2(11 - 0.5 * t, 0.0); }});
  RepeatConfig cfg;
  cfg.give_way = false;
  const Drive d = drive(w, straight_map(10), 40, cfg);
  EXPECT_FALSE(d.saw(RepeatStatus::GivingWay));
  EXPECT_LT(d.min_clearance, kInscribed);
}

TEST(RepeatModes, GivingWayWaitsForACartItLostSightOfUntilItCanHavePassed) {
  // A 2.6 m corridor; a cart comes down the middle at 0.12 m/s and, once the robot has pulled
  // aside (about x = 16), is hidden from the laser 2 m before it (as by a turn of the robot, a
  // pillar or people). The robot must stand aside until the cart can have passed at the speed
  // it came with, not for a fixed few seconds, and only then go back to the route.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-3, 28, 2.6);
  auto cart = [](double t) { return Vec2(24 - 0.12 * t, 0.0); };
  w.boxes.push_back({{24, 0}, {0.3, 0.25}, cart});
  w.hidden = [&](size_t, double t) { return cart(t).x() < 17.4; };
  const Drive d = drive(w, straight_map(19), 300, {}, {0, 0, 0}, {}, 1.0);
  ASSERT_TRUE(d.saw(RepeatStatus::GivingWay));
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_GT(d.min_gap, 0.0) << "at " << d.min_gap_at << " s";  // no contact
  // It left its place only once the cart's centre was past its own.
  for (size_t k = 1; k < d.poses.size(); ++k) {
    if (d.modes[k - 1] == RepeatStatus::GivingWay && d.modes[k] != RepeatStatus::GivingWay) {
      EXPECT_LT(cart(static_cast<double>(k) * 0.1).x(), d.poses[k].x) << "at " << k * 0.1 << " s";
    }
  }
}

namespace {
/// A cart shuttling across the corridor at x, from y = -reach to +reach and back, standing
/// `pause` at each wall (the simulator's movers: back and forth, phase 0 at -reach).
std::function<Vec2(double)> shuttle(double x, double reach, double speed, double pause) {
  return [=](double t) {
    const double leg = 2 * reach / speed, cycle = 2 * (leg + pause);
    const double u = std::fmod(t, cycle);
    double y;
    if (u < leg)
      y = -reach + speed * u;
    else if (u < leg + pause)
      y = reach;
    else if (u < 2 * leg + pause)
      y = reach - speed * (u - leg - pause);
    else
      y = -reach;
    return Vec2(x, y);
  };
}
}  // namespace

TEST(RepeatModes, WaitsBeforeTheLaneOfABlindCartThatShuttlesAcrossAndCrossesInItsPause) {
  // A 2.6 m corridor; a 0.7 x 0.6 m cart pushed blind across it at x = 5, 0.6 m/s, standing 12 s
  // at each wall. It crosses as the robot sets off, then stands at the far wall while the robot
  // comes: passing it then is passing a cart that starts again beside the robot. The robot must
  // wait before its lane (never in it) until it has seen the cart pause, and cross in a pause.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-3, 14, 2.6);
  w.boxes.push_back({{5, -0.9}, {0.35, 0.3}, shuttle(5, 0.9, 0.6, 12)});
  const Drive d = drive(w, straight_map(10), 150);
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_TRUE(d.saw(RepeatStatus::Waiting));
  EXPECT_GT(d.min_clearance, kInscribed) << "at " << d.min_at << " s";  // no contact
  // Never standing in the lane: the cart's x +- (its half length + the robot's half length).
  double nearest_wait = 1e9;
  for (size_t i = 0; i < d.poses.size(); ++i)
    if (d.modes[i] == RepeatStatus::Waiting)
      nearest_wait = std::min(nearest_wait, std::abs(d.poses[i].x - 5.0));
  EXPECT_GT(nearest_wait, 0.35 + 0.25);
}

TEST(RepeatModes, WithoutCrossingLanesTheShuttlingCartHitsTheRobot) {
  // The control case of the test above: the robot passes the standing cart, which starts again
  // beside it. Giving way late (backing out of its way from a standstill) alone gets the robot
  // out of this cart's way as well; it is off here, so that the case isolates the lanes.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-3, 14, 2.6);
  w.boxes.push_back({{5, -0.9}, {0.35, 0.3}, shuttle(5, 0.9, 0.6, 12)});
  RepeatConfig cfg;
  cfg.crossings.enabled = false;
  cfg.give_way_when_late = false;
  const Drive d = drive(w, straight_map(10), 150, cfg);
  EXPECT_LT(d.min_clearance, kInscribed);
}

namespace {

/// A 0.6 x 0.5 m cart parked at the wall of a `width` corridor (0.1 m from it) at x = 5.
ScriptedWorld parked_cart_world(double width) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-3, 14, width);
  w.boxes.push_back({{5, -width / 2 + 0.1 + 0.25}, {0.3, 0.25}, {}});
  return w;
}

/// How far the robot passes from the route while level with the cart, towards the far side.
double passed_at(const Drive& d) {
  double lateral = -1e9;
  for (const Pose2& p : d.poses)
    if (std::abs(p.x - 5) < 0.3) lateral = std::max(lateral, p.y);
  return lateral;
}

}  // namespace

TEST(RepeatModes, PassesACartParkedAtTheWallOnTheFarSide) {
  // A cart pushed blind may set off across the corridor as the robot passes: the further the
  // robot passes from it, the longer the cart takes to reach it, and the robot to leave its
  // lane. In a 2.8 m corridor the robot passes 0.4 m and more off the route, and rejoins it.
  for (double width : {2.6, 2.8, 3.2}) {
    ScriptedWorld w = parked_cart_world(width);
    const Drive d = drive(w, straight_map(10), 90);
    ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
    EXPECT_TRUE(d.saw(RepeatStatus::Detouring));
    EXPECT_GT(passed_at(d), width >= 2.8 ? 0.4 : 0.3) << width << " m corridor";
    EXPECT_GT(d.min_clearance, kInscribed);
    EXPECT_NEAR(d.poses.back().y, 0.0, 0.05);
  }
}

TEST(RepeatModes, WithoutTheBerthTheParkedCartIsPassedOnTheRoute) {
  // The control case: no detour, the robot passes the cart 1 m away along the route.
  RepeatConfig cfg;
  cfg.parked.berth_m = 0;
  ScriptedWorld w = parked_cart_world(2.8);
  const Drive d = drive(w, straight_map(10), 90, cfg);
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_FALSE(d.saw(RepeatStatus::Detouring));
  EXPECT_LT(passed_at(d), 0.1);
}

TEST(RepeatModes, GivingWayLateBacksOutOfTheWayOfACartComingAcrossAtASlant) {
  // A 2.6 m corridor; a 0.6 x 0.5 m cart stands at the right wall ahead and sets off across the
  // corridor at a slant (35 deg to the route), back towards the left wall behind the robot, at
  // 0.7 m/s: seen moving 2-3 s before it reaches the robot, too late to turn round to the
  // place out of its way behind the robot. Standing there, the cart hits; giving way late, the
  // robot backs into the place (on ground it came over) and the cart passes in front of it.
  const double slant = 35 * M_PI / 180, speed = 0.7, start_s = 20;
  const Vec2 from(8.3, -0.95), dir(-std::cos(slant), std::sin(slant));
  auto cart = [=](double t) {
    const double s = std::clamp(t - start_s, 0.0, 1.9 / std::sin(slant) / speed);
    return Vec2(from + dir * speed * s);
  };
  auto run = [&](bool when_late) {
    ScriptedWorld w;
    w.walls = retrace::test::corridor(-3, 16, 2.6);
    w.boxes.push_back({from, {0.3, 0.25}, cart});
    RepeatConfig cfg;
    cfg.give_way_when_late = when_late;
    return drive(w, straight_map(12), 120, cfg);
  };
  const Drive late = run(true);
  EXPECT_TRUE(late.saw(RepeatStatus::GivingWay));
  EXPECT_GT(late.min_gap, 0.0) << "at " << late.min_gap_at << " s";  // no contact
  ASSERT_EQ(late.final_status, RepeatStatus::Arrived) << late.messages.back();
  const Drive stand = run(false);  // the control: the rule before
  EXPECT_LT(stand.min_gap, 0.0) << "closest " << stand.min_gap << " m at " << stand.min_gap_at;
}

TEST(RepeatModes, ACartMetOnADetourToAGoalRoundACornerIsGivenWay) {
  // The route runs along x to (6, 0) and turns left up a side corridor. A box at the corner
  // blocks it, so the detour's target is the first goal up the side corridor, and the goals
  // along the first corridor count as passed. On the detour a cart comes down the first
  // corridor, blind, through the gap the robot is heading for; a cabinet on the left wall
  // leaves room aside only before it. The place aside is to be found beside the stretch the
  // robot is on, not only beside the goals left (up the side corridor, more than the route's
  // bound away): with the goals left alone no place was found until the robot had reached the
  // cabinet, and the cart hit it there (`blind-office-306`).
  Map map(PinholeCamera{}, SE3::Identity());
  for (int i = 0; i <= 11; ++i) {  // a keyframe a metre
    Keyframe k;
    if (i > 0 && i <= 6) k.T_prev_this = Pose2{1, 0, 0}.to_se3();
    if (i == 7) k.T_prev_this = Pose2{0, 1, M_PI / 2}.to_se3();
    if (i > 7) k.T_prev_this = Pose2{1, 0, 0}.to_se3();
    map.add(k);
  }
  ScriptedWorld w;
  w.walls = {{{-3, -2}, {16, -2}}, {{-3, 2}, {4.6, 2}},  {{7.4, 2}, {16, 2}},
             {{4.6, 2}, {4.6, 9}}, {{7.4, 2}, {7.4, 9}}, {{4.6, 9}, {7.4, 9}}};
  w.boxes.push_back({{4.25, -1.05}, {1.7, 0.95}, {}});
  w.boxes.push_back({{4.45, 1.6}, {0.55, 0.4}, {}});  // a cabinet: no room aside beyond x = 3.9
  const double start_s = 3, speed = 0.6;
  auto cart = [=](double t) {
    return Vec2(14 - speed * std::clamp(t - start_s, 0.0, 20 / speed), 0.6);
  };
  w.boxes.push_back({cart(0), {0.3, 0.25}, cart});
  const Drive d = drive(w, map, 150);
  EXPECT_TRUE(d.saw(RepeatStatus::Detouring));
  EXPECT_TRUE(d.saw(RepeatStatus::GivingWay));
  EXPECT_GT(d.min_gap, 0.0) << "at " << d.min_gap_at << " s";  // no contact
  ASSERT_EQ(d.final_status, RepeatStatus::Arrived) << d.messages.back();
  EXPECT_NEAR(d.poses.back().x, 6.0, 0.05);
  EXPECT_NEAR(d.poses.back().y, 5.0, 0.05);
}

namespace {
/// A cart standing on the route at (x0, y), `half` its half extents, pushed blind along the
/// corridor at the robot at `speed` from `start_s` for `travel` metres.
struct HeadOnCart {
  double x0, y;
  Vec2 half;
  double speed, start_s, travel;
  Vec2 at(double t) const {
    return Vec2(x0 - speed * std::clamp(t - start_s, 0.0, travel / speed), y);
  }
};
/// The drive along straight_map(12) in a corridor from x0 to x1, `width` wide, with the cart.
Drive drive_at_cart(const HeadOnCart& cart, double x0, double x1, double width,
                    const RepeatConfig& cfg) {
  ScriptedWorld w;
  w.walls = retrace::test::corridor(x0, x1, width);
  w.boxes.push_back({cart.at(0), cart.half, [cart](double t) { return cart.at(t); }});
  return drive(w, straight_map(12), 150, cfg);
}
}  // namespace

TEST(RepeatModes, ACartSettingOffAheadOfADrivingRobotIsGivenWayOnAnArc) {
  // A cart stands on the route 11 m ahead in a 3 m corridor and is pushed blind at the robot at
  // 0.74 m/s when the robot, driving at 0.3 m/s, is about 3.4 m from it: no time to stop, turn
  // in place and drive aside. Giving way late on an arc, at speed, the robot is out of its way
  // in time; the control (give_way_late_on_arc off) stands in its way and is hit
  // (`blind-office-310`). Set off 0.5 s sooner or 1 s later, the same.
  const HeadOnCart cart{11, 0.1, {0.26, 0.24}, 0.74, 24, 12};
  auto run = [&](bool on_arc) {
    RepeatConfig cfg;
    cfg.give_way_late_on_arc = on_arc;
    return drive_at_cart(cart, -3, 14, 3.0, cfg);
  };
  const Drive arc = run(true);
  EXPECT_TRUE(arc.saw(RepeatStatus::GivingWay));
  EXPECT_GT(arc.min_gap, 0.0) << "at " << arc.min_gap_at << " s";
  ASSERT_EQ(arc.final_status, RepeatStatus::Arrived) << arc.messages.back();
  const Drive stand = run(false);
  EXPECT_LT(stand.min_gap, 0.0) << "closest " << stand.min_gap << " m at " << stand.min_gap_at;
}

TEST(RepeatModes, AWideCartComingHeadOnIsGivenWay) {
  // A 1.2 m wide cart (a bed, a pallet truck) pushed blind at 0.6 m/s at the robot down a
  // 3.2 m corridor: its face is wider than the small movers' max_size_m. Tracked as a large
  // mover, it is given way (0.5 m of room on either side of it) and the robot arrives without
  // contact. The control: taken for structure (no large movers), the robot plans round it,
  // finds no way as it comes and waits in front of it, and is hit.
  const HeadOnCart cart{11.5, 0.05, {0.35, 0.6}, 0.6, 12, 14};
  auto run = [&](double max_large_size_m) {
    RepeatConfig cfg;
    cfg.movers.max_large_size_m = max_large_size_m;
    return drive_at_cart(cart, -4, 16, 3.2, cfg);
  };
  const Drive tracked = run(MovingObstacleConfig{}.max_large_size_m);
  EXPECT_TRUE(tracked.saw(RepeatStatus::GivingWay));
  EXPECT_GT(tracked.min_gap, 0.05) << "at " << tracked.min_gap_at << " s";
  ASSERT_EQ(tracked.final_status, RepeatStatus::Arrived) << tracked.messages.back();
  // The control: as before large movers. The cart's face across the footprint, no corner of
  // it inside, measures about 0 (footprint_gap samples the footprint's outline).
  const Drive structure = run(0);
  EXPECT_LT(structure.min_gap, 0.01)
      << "closest " << structure.min_gap << " m at " << structure.min_gap_at;
}

TEST(RepeatModes, ALateLasersScansArePlacedWhereTheyWereTaken) {
  // The wide box to detour around, then a wall across the corridor, seen by a laser whose scans
  // come 0.5 s late. Placed where they were taken, the drive is as with a laser on time. Placed
  // at the pose now (the control), the walls and the box move with the robot: movers to wait
  // for, and the wall across further away than it is.
  ScriptedWorld w;
  w.walls = retrace::test::corridor(-2, 12, 3.0);
  w.boxes.push_back({{4.5, -0.5}, {0.5, 1.0}, {}});
  w.walls.push_back({{8.5, -1.5}, {8.5, 1.5}});
  const Map map = straight_map(10);
  const Drive on_time = drive(w, map, 150);
  const Drive late = drive(w, map, 150, {}, {0, 0, 0}, {}, 0, {}, late_scans(5, true));
  const Drive misplaced = drive(w, map, 150, {}, {0, 0, 0}, {}, 0, {}, late_scans(5, false));
  auto furthest = [](const Drive& d) {
    double x = -1e9;
    for (const Pose2& p : d.poses) x = std::max(x, p.x);
    return x;
  };
  std::printf(
      "on time: %s at %.1f s, up to x %.3f m; late: %s at %.1f s, x %.3f m; misplaced: %s at "
      "%.1f s, x %.3f m, waited %d\n",
      to_string(on_time.final_status), on_time.end_time, furthest(on_time),
      to_string(late.final_status), late.end_time, furthest(late),
      to_string(misplaced.final_status), misplaced.end_time, furthest(misplaced),
      misplaced.saw(RepeatStatus::Waiting));
  ASSERT_EQ(on_time.final_status, RepeatStatus::Blocked) << on_time.messages.back();
  ASSERT_EQ(late.final_status, RepeatStatus::Blocked) << late.messages.back();
  EXPECT_GT(late.min_clearance, kInscribed);
  EXPECT_EQ(late.saw(RepeatStatus::Waiting), on_time.saw(RepeatStatus::Waiting));
  EXPECT_NEAR(late.end_time, on_time.end_time, 3);
  EXPECT_NEAR(furthest(late), furthest(on_time), 0.03);
  // The control: the static world taken for movers costs it tens of seconds of waiting.
  EXPECT_TRUE(misplaced.saw(RepeatStatus::Waiting));
  EXPECT_GT(misplaced.end_time, on_time.end_time + 20);
}

TEST(RepeatModes, LookingForAFirstMatchNeverTurnsIntoWhatTheLaserCannotSee) {
  // The robot starts with its back 3 cm from a wall (docked), which its forward laser cannot
  // see, and finds no match: it must not turn its rear corners into the wall. The control turns
  // over ground not known (known_ground_only off): its rear corners reach the wall.
  for (const auto& [gap, known] : {std::pair{0.03, true}, {0.06, true}, {0.03, false}}) {
    ScriptedWorld w;
    w.walls = retrace::test::corridor(-2, 12, 3.0);
    w.walls.push_back({{-0.25 - gap, -1.5}, {-0.25 - gap, 1.5}});
    const Map map = straight_map(8);
    RepeatConfig cfg;
    cfg.known_ground_only = known;
    RepeatController c(map, w.laser(), cfg);
    Pose2 p{0, 0, 0};
    double worst = 1e9, turned = 0;
    for (double t = 0; t < 20; t += 0.1) {
      const LaserScan scan = w.scan(p, t);
      const ControlOutput out = c.step(p, &scan, std::nullopt, t);
      const double mid = p.yaw + out.w * 0.1 / 2;
      p.x += out.v * 0.1 * std::cos(mid);
      p.y += out.v * 0.1 * std::sin(mid);
      p.yaw = wrap_angle(p.yaw + out.w * 0.1);
      turned += std::abs(out.w) * 0.1;
      worst = std::min(worst, footprint_gap(w, p, t));
    }
    // It moves off first, then looks around as before; never nearer the wall than it started
    // (before, its rear corners swept into the wall).
    if (!known) {
      EXPECT_LT(worst, 0.005);
      continue;
    }
    EXPECT_GE(worst, gap - 0.005) << gap;
    EXPECT_GT(turned, M_PI) << gap;
    EXPECT_LT(p.x, 0.3) << gap;  // moved off by little more than the sweep behind it
  }
}
