#include "retrace/config/yaml.hpp"
#include "retrace/repeat/distance_transform.hpp"
#include "retrace/repeat/goal_list.hpp"
#include "retrace/repeat/planner.hpp"
#include "retrace/repeat/recovery.hpp"
#include "retrace/repeat/repeater.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace retrace;

namespace {

LaserGeometry laser() {
  LaserGeometry g;
  g.T_robot_laser = {0, 0, 0};
  return g;
}

/// A scan with nothing in range except an optional box of points.
LaserScan scan_with_points(const LaserGeometry& g, const std::vector<Vec2>& obstacle) {
  LaserScan s;
  s.ranges.assign(g.count, 0.f);
  for (const Vec2& p : obstacle) {
    const double a = std::atan2(p.y(), p.x());
    const int i = static_cast<int>(std::lround((a - g.angle_min) / g.angle_increment));
    if (i < 0 || i >= g.count) continue;
    const float r = static_cast<float>(p.norm());
    if (s.ranges[i] == 0 || r < s.ranges[i]) s.ranges[i] = r;
  }
  return s;
}

std::vector<Vec2> box_points(Vec2 c, double hx, double hy) {
  std::vector<Vec2> pts;
  for (double x = -hx; x <= hx + 1e-9; x += 0.02)
    for (double y = -hy; y <= hy + 1e-9; y += 0.02) pts.push_back(c + Vec2(x, y));
  return pts;
}

}  // namespace

namespace {
/// The chamfer transform written cell by cell, as in the textbook: the reference.
std::vector<float> chamfer_reference(std::vector<float> d, int n, float res, float none) {
  const float inf = 1e6f, d1 = 1.0f, d2 = 1.41421356f;
  for (auto& v : d) v = v == 0 ? 0.0f : inf;
  auto at = [&](int x, int y) -> float& { return d[static_cast<size_t>(y) * n + x]; };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      float& v = at(x, y);
      if (x > 0) v = std::min(v, at(x - 1, y) + d1);
      if (y > 0) v = std::min(v, at(x, y - 1) + d1);
      if (x > 0 && y > 0) v = std::min(v, at(x - 1, y - 1) + d2);
      if (x + 1 < n && y > 0) v = std::min(v, at(x + 1, y - 1) + d2);
    }
  for (int y = n - 1; y >= 0; --y)
    for (int x = n - 1; x >= 0; --x) {
      float& v = at(x, y);
      if (x + 1 < n) v = std::min(v, at(x + 1, y) + d1);
      if (y + 1 < n) v = std::min(v, at(x, y + 1) + d1);
      if (x + 1 < n && y + 1 < n) v = std::min(v, at(x + 1, y + 1) + d2);
      if (x > 0 && y + 1 < n) v = std::min(v, at(x - 1, y + 1) + d2);
    }
  for (auto& v : d) v = v >= inf ? none : v * res;
  return d;
}
}  // namespace

TEST(DistanceTransform, EqualsTheCellByCellChamferAndBoundsTheEuclideanDistance) {
  std::mt19937 rng(7);
  for (int n : {1, 2, 3, 17, 64}) {
    for (double density : {0.0, 0.002, 0.05, 0.5}) {
      std::vector<float> cells(static_cast<size_t>(n) * n);
      std::vector<std::pair<int, int>> obstacles;
      for (int i = 0; i < n * n; ++i) {
        const bool obstacle = std::uniform_real_distribution<>(0, 1)(rng) < density;
        cells[i] = obstacle ? 0.0f : 1.0f;
        if (obstacle) obstacles.emplace_back(i % n, i / n);
      }
      const auto expected = chamfer_reference(cells, n, 0.05f, 1e3f);
      distance_transform(cells, n, 0.05f, 1e3f);
      SCOPED_TRACE(testing::Message() << "n " << n << ", density " << density);
      ASSERT_EQ(cells, expected);  // the same floats, not merely close ones
      // Chamfer 1 / sqrt 2 lies between the Euclidean distance and 1.0824 times it.
      for (int i = 0; i < n * n; ++i) {
        if (obstacles.empty()) {
          EXPECT_EQ(cells[i], 1e3f);
          continue;
        }
        double best = 1e9;
        for (const auto& [ox, oy] : obstacles)
          best = std::min(best, std::hypot(i % n - ox, i / n - oy));
        EXPECT_GE(cells[i], 0.05 * best - 1e-4);
        EXPECT_LE(cells[i], 0.05 * best * 1.0825 + 1e-4);
      }
    }
  }
}

namespace {
/// Keyframes 1 m apart along x, camera = robot frame (T_robot_camera = identity); with
/// `left_turn`, a 90 deg left turn at the third keyframe.
Map chain_map(int keyframes, bool left_turn) {
  Map map(PinholeCamera{}, SE3::Identity());
  for (int i = 0; i < keyframes; ++i) {
    Keyframe k;
    if (i > 0) k.T_prev_this = Pose2{1.0, 0, left_turn && i == 2 ? M_PI / 2 : 0}.to_se3();
    map.add(k);
  }
  return map;
}

}  // namespace

TEST(Repeater, ViewHiddenByMoversIsTheWidthTheirLaserCirclesCoverInTheImage) {
  // A camera at 0.4 m on a robot at the origin facing +x (camera z ahead, x right, y down).
  const PinholeCamera K{320, 240, 230, 230, 160, 120};
  SE3 T_o_c = SE3::Identity();
  T_o_c.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T_o_c.translation() = Vec3(0, 0, 0.4);
  auto mover = [](double x, double y, double r) {
    MovingObstacle m;
    m.position_o = {x, y}, m.radius = r;
    return m;
  };
  const double expected = 2 * K.fx * std::tan(std::asin(0.3 / 1.0)) / K.width;
  EXPECT_NEAR(view_hidden_by({mover(1.0, 0, 0.3)}, T_o_c, K), expected, 1e-6);
  EXPECT_NEAR(view_hidden_by({mover(1.0, 0, 0.3), mover(1.0, 0.01, 0.3)}, T_o_c, K), expected,
              0.02);                                                // overlapping: counted once
  EXPECT_EQ(view_hidden_by({mover(-1.0, 0, 0.3)}, T_o_c, K), 0.0);  // behind
  EXPECT_LT(view_hidden_by({mover(4.0, 0, 0.3)}, T_o_c, K), 0.15);  // far
  EXPECT_EQ(view_hidden_by({mover(0.1, 0, 0.3)}, T_o_c, K), 1.0);   // at the lens
  // Half out of the image on the left: only the part inside counts.
  const double edge = std::atan(K.cx / K.fx);
  const double part = view_hidden_by({mover(std::cos(edge), std::sin(edge), 0.3)}, T_o_c, K);
  EXPECT_GT(part, 0.1);
  EXPECT_LT(part, expected * 0.75);
  EXPECT_EQ(view_hidden_by({}, T_o_c, K), 0.0);
}

TEST(GoalList, ComposesGoalsFromTheMatchAndTheChain) {
  // Camera = robot frame here (T_robot_camera = identity) to keep the arithmetic by hand.
  const Map map = chain_map(4, true);
  // Robot at odometry pose (5, 2, 90 deg); matched keyframe 0 with T_k_c = (0.2, -0.1, 10 deg).
  const Pose2 robot{5, 2, M_PI / 2};
  const SE3 T_k_c = Pose2{0.2, -0.1, 10 * M_PI / 180}.to_se3();
  GoalList g;
  g.rebuild(map, robot.to_se3(), KeyframeId{0}, T_k_c);
  ASSERT_EQ(g.goals().size(), 3u);
  // By hand: T_o_k0 = T_o_c * inv(T_k_c); goals are k1 = T_o_k0 * (1,0); k2 = T_o_k0 * (2,0);
  // k3 = T_o_k0 * T_01 * T_12 * (1,0) = T_o_k0 * (2,1) since k2 turned by 90 deg.
  const SE3 T_o_k0 = robot.to_se3() * T_k_c.inverse();
  const Vec2 e1 = (T_o_k0 * Vec3(1, 0, 0)).head<2>(), e2 = (T_o_k0 * Vec3(2, 0, 0)).head<2>(),
             e3 = (T_o_k0 * Vec3(2, 1, 0)).head<2>();
  EXPECT_LT((g.goals()[0].position_o - e1).norm(), 1e-9);
  EXPECT_LT((g.goals()[1].position_o - e2).norm(), 1e-9);
  EXPECT_LT((g.goals()[2].position_o - e3).norm(), 1e-9);
  EXPECT_TRUE(g.goals()[2].final);
  // Robot frame view of g0: rotate the offset by -yaw.
  const Vec2 d = e1 - Vec2(5, 2);
  const Vec2 local = g.in_robot_frame(robot, 1).front();
  EXPECT_NEAR(local.x(), d.y(), 1e-9);
  EXPECT_NEAR(local.y(), -d.x(), 1e-9);
  // Single-goal ablation keeps g0 only.
  GoalConfig single;
  single.single_goal = true;
  GoalList s(single);
  s.rebuild(map, robot.to_se3(), KeyframeId{0}, T_k_c);
  EXPECT_EQ(s.goals().size(), 1u);
}

TEST(GoalList, ErasesReachedGoalsAndGoalsLeftBehindOutOfScope) {
  const Map map = chain_map(4, false);
  GoalList g;
  g.rebuild(map, SE3::Identity(), KeyframeId{0}, SE3::Identity());  // goals at x = 1, 2, 3
  g.prune({0.8, 0, 0});                                             // 0.2 m from g0: reached
  ASSERT_EQ(g.goals().size(), 2u);
  EXPECT_NEAR(g.goals()[0].position_o.x(), 2.0, 1e-9);
  g.prune({2.2, 0.6, 0});  // g0 = (2, 0) is behind, beyond +-60 deg: erased
  ASSERT_EQ(g.goals().size(), 1u);
  EXPECT_TRUE(g.only_final_left());
  g.prune({3.5, 0.6, 0});  // the final goal is only left by arrival
  EXPECT_EQ(g.goals().size(), 1u);
}

TEST(GoalList, KeepsTheGoalsOfATurnAheadWhenTheRobotFacesAwayFromIt) {
  // The route goes (1,0), (2,0), then turns left up to (2,3). The robot comes to the corner
  // facing 35 deg away from the turn (as after a detour): the turn's goals are beside and behind
  // it, but still ahead along the route, so none of them may be erased as out of scope.
  const Map map = chain_map(6, true);
  GoalList g;
  g.rebuild(map, SE3::Identity(), KeyframeId{0}, SE3::Identity());
  ASSERT_EQ(g.goals().size(), 5u);  // (1,0) (2,0) (2,1) (2,2) (2,3)
  g.prune({2.0, -0.2, -0.6});
  // (1,0) is left behind (the robot is past it along the route), (2,0) is reached.
  ASSERT_EQ(g.goals().size(), 3u);
  EXPECT_LT((g.goals().front().position_o - Vec2(2, 1)).norm(), 1e-9);
  // Once the robot has come level with (2,1) beside it, the paper's scope rule erases it.
  g.prune({2.6, 1.1, -0.3});
  ASSERT_EQ(g.goals().size(), 2u);
  EXPECT_LT((g.goals().front().position_o - Vec2(2, 2)).norm(), 1e-9);
}

TEST(Planner, GoalScoreIsThePapersFormula) {
  // theta = 0 -> 1; theta = 90 deg -> 1 - sqrt(0.45); averaged over the given goals.
  EXPECT_NEAR(LocalPlanner::goal_score({1, 0}, {{2, 0}}), 1.0, 1e-12);
  EXPECT_NEAR(LocalPlanner::goal_score({1, 0}, {{0, 3}}), 1 - std::sqrt(0.45), 1e-9);
  EXPECT_NEAR(LocalPlanner::goal_score({1, 0}, {{2, 0}, {0, 3}, {0, -1}}),
              (1 + 2 * (1 - std::sqrt(0.45))) / 3, 1e-9);
}

TEST(Planner, PicksTheAnalyticallyBestArcInFreeSpace) {
  PlannerConfig cfg;
  cfg.critics.clearance = 0;  // the paper's critic alone
  LocalPlanner p(cfg);
  const auto g = laser();
  for (const std::vector<Vec2>& goals : std::vector<std::vector<Vec2>>{
           {{3, 1}, {4, 2}, {5, 3}}, {{2, -1.5}, {3, -2}}, {{3, 0}, {4, 0.1}}}) {
    const PlanResult r = p.plan(scan_with_points(g, {}), g, goals, false);
    ASSERT_EQ(r.branch, PlanBranch::Candidates);
    // Analytic: arc k ends at (v/w sin(w T), v/w (1 - cos(w T))), w = theta_k / T.
    double best = -1, best_w = 0;
    for (int k = 0; k < cfg.candidates; ++k) {
      const double th = (-60 + 120.0 * k / (cfg.candidates - 1)) * M_PI / 180,
                   w = th / cfg.horizon_s;
      const Vec2 end = std::abs(w) < 1e-9
                           ? Vec2(cfg.speed * cfg.horizon_s, 0)
                           : Vec2(cfg.speed / w * std::sin(th), cfg.speed / w * (1 - std::cos(th)));
      const double s = LocalPlanner::goal_score(end, goals);
      if (s > best) best = s, best_w = w;
    }
    EXPECT_NEAR(r.w, best_w, 1e-9);
    EXPECT_DOUBLE_EQ(r.v, cfg.speed);
  }
}

TEST(Planner, RejectsArcsThroughObstaclesAndAvoids) {
  LocalPlanner p;
  const auto g = laser();
  // A box straight ahead at 0.7 m, 0.3 m wide: straight arcs collide.
  const LaserScan s = scan_with_points(g, box_points({0.85, 0}, 0.15, 0.15));
  const PlanResult r = p.plan(s, g, {{3, 0}, {4, 0}, {5, 0}}, false);
  ASSERT_EQ(r.branch, PlanBranch::Candidates);
  const auto& c = p.candidates();
  const auto straight = std::min_element(
      c.begin(), c.end(), [](auto& a, auto& b) { return std::abs(a.omega) < std::abs(b.omega); });
  EXPECT_FALSE(straight->feasible);
  EXPECT_TRUE(c[r.best].feasible);
  EXPECT_GT(std::abs(r.w), 0.05);
  // Every feasible first stage keeps the footprint clear of the box.
  for (const auto& cand : c) {
    if (!cand.feasible) continue;
    for (const auto& pose : cand.samples) EXPECT_FALSE(p.pose_blocked(pose));
  }
  EXPECT_NE(p.dump().find("infeasible"), std::string::npos);
}

TEST(Planner, CriticsAreSummedWithTheirWeightsAndDumpedByName) {
  // The defaults: the paper's goal angle (weight 1) and clearance (0.15), in that order.
  LocalPlanner p;
  const auto g = laser();
  const std::vector<Vec2> goals{{3, 1}, {4, 2}, {5, 3}};
  p.plan(scan_with_points(g, box_points({1.5, -0.6}, 0.2, 0.2)), g, goals, false);
  int scored = 0;
  for (const auto& c : p.candidates()) {
    if (!c.feasible) continue;
    ASSERT_EQ(c.scores.size(), 2u);
    EXPECT_DOUBLE_EQ(c.scores[0], LocalPlanner::goal_score(c.end, goals));
    EXPECT_DOUBLE_EQ(c.scores[1], std::min(p.grid().clearance(c.end), 0.8) / 0.8);
    EXPECT_DOUBLE_EQ(c.total, c.scores[0] + 0.15 * c.scores[1]);
    ++scored;
  }
  EXPECT_GT(scored, 10);
  EXPECT_NE(p.dump().find(" goal_angle "), std::string::npos);
  EXPECT_NE(p.dump().find(" clearance "), std::string::npos);
}

TEST(Planner, AwayFromPeopleCriticTakesTheSideAwayFromAPersonComingDownTheCorridor) {
  // Goals straight ahead; a person 1.5 m ahead and 0.4 m to the left walks at the robot.
  const auto g = laser();
  const std::vector<Vec2> goals{{3, 0}, {4, 0}, {5, 0}};
  const MovingObstacle person{0, {1.5, 0.4}, {-0.6, 0}, 0.25};
  PlannerConfig cfg;
  LocalPlanner control(cfg);  // weight 0 (the default): the person makes no difference
  control.set_movers({person});
  const PlanResult straight = control.plan(scan_with_points(g, {}), g, goals, false);
  EXPECT_NEAR(straight.w, 0, 1e-9);
  // Arcs a second long differ by centimetres at their ends where the goal angle differs by
  // tenths: this critic needs a weight well above the goal angle's to steer.
  cfg.critics.away_from_people = 10;
  LocalPlanner p(cfg);
  p.set_movers({person});
  const PlanResult r = p.plan(scan_with_points(g, {}), g, goals, false);
  EXPECT_LT(r.w, -0.05);  // to the right, away from the person
  const Vec2 there = person.position_o + person.velocity_o * cfg.horizon_s;
  EXPECT_GT((p.candidates()[r.best].end - there).norm(),
            (control.candidates()[straight.best].end - there).norm() + 0.05);
  EXPECT_NE(p.dump().find(" away_from_people "), std::string::npos);
}

TEST(Planner, ACriticCanRejectCandidatesWithAReason) {
  // An application's critic, added to the configured ones: no arc that turns left.
  struct NoLeftTurns : Critic {
    std::string_view name() const override { return "no_left_turns"; }
    CriticVerdict score(const Candidate& c, const CriticContext&) const override {
      return c.omega > 1e-9 ? CriticVerdict{0, "turns left"} : CriticVerdict{1, {}};
    }
  };
  LocalPlanner p;
  p.add_critic(std::make_unique<NoLeftTurns>(), 1.0);
  const auto g = laser();
  const PlanResult r = p.plan(scan_with_points(g, {}), g, {{2, 1.5}, {3, 2}}, false);
  ASSERT_EQ(r.branch, PlanBranch::Candidates);
  EXPECT_LE(p.candidates()[r.best].omega, 1e-9);  // the goals are to the left: straight on
  EXPECT_NE(p.dump().find("rejected by no_left_turns: turns left"), std::string::npos);
  // Without it the planner turns towards the goals.
  LocalPlanner free;
  EXPECT_GT(free.plan(scan_with_points(g, {}), g, {{2, 1.5}, {3, 2}}, false).w, 0.05);
}

TEST(Planner, CriticWeightsAreConfigKeysWithClosestKeySuggestions) {
  PlannerConfig cfg;
  load_config(YAML::Load("critics: {away_from_people: 0.5, goal_angle: 2}"), cfg);
  EXPECT_EQ(cfg.critics.away_from_people, 0.5);
  EXPECT_EQ(cfg.critics.goal_angle, 2);
  EXPECT_EQ(cfg.critics.clearance, 0.15);  // not given: the default
  try {
    load_config(YAML::Load("critics: {clearence: 1}"), cfg);
    FAIL() << "a misspelt critic was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'critics.clearance'"), std::string::npos)
        << e.what();
  }
}

TEST(Planner, NearGoalBranchDrivesStraightAtTheGoalOrStops) {
  LocalPlanner p;
  const auto g = laser();
  const PlanResult r = p.plan(scan_with_points(g, {}), g, {{0.3, 0.1}}, true);
  EXPECT_EQ(r.branch, PlanBranch::NearGoal);
  EXPECT_NEAR(r.v, std::hypot(0.3, 0.1), 1e-9);  // v = d
  EXPECT_NEAR(r.w, std::atan(0.1 / 0.3), 1e-9);  // w = atan(y / x)
  // An obstacle between the robot and the final goal: stop (Algorithm 1).
  const PlanResult b =
      p.plan(scan_with_points(g, box_points({0.45, 0}, 0.05, 0.2)), g, {{0.45, 0}}, true);
  EXPECT_EQ(b.branch, PlanBranch::NearGoal);
  EXPECT_EQ(b.v, 0.0);
  EXPECT_EQ(b.w, 0.0);
}

TEST(Recovery, TurnsTowardsTheGoalWhenItCanElseBacksOffBrieflyAndOnlyIntoFreeRoom) {
  const RecoveryLimits lim{.turn_rate = 0.4, .backoff_s = 2.0, .backoff_speed = 0.05};
  // Free to turn: in place, towards the goal's side, whatever is behind.
  for (bool rear : {true, false}) {
    const RecoveryCommand left = recovery_command(lim, true, rear, 5.0, 1);
    EXPECT_EQ(left.v, 0);
    EXPECT_DOUBLE_EQ(left.w, 0.4);
    EXPECT_DOUBLE_EQ(recovery_command(lim, true, rear, 0.0, -1).w, -0.4);
  }
  // Too close to turn: back off slowly, straight, for at most backoff_s...
  const RecoveryCommand back = recovery_command(lim, false, true, 1.9, 1);
  EXPECT_DOUBLE_EQ(back.v, -0.05);
  EXPECT_EQ(back.w, 0);
  // ...then stand, as when something is remembered behind.
  for (const RecoveryCommand& c :
       {recovery_command(lim, false, true, 2.1, 1), recovery_command(lim, false, false, 0.5, 1)}) {
    EXPECT_EQ(c.v, 0);
    EXPECT_EQ(c.w, 0);
  }
  // Backing off first (bvtr-planner): while it may, even where it could turn; then turning.
  RecoveryLimits first = lim;
  first.backoff_first = true;
  EXPECT_DOUBLE_EQ(recovery_command(first, true, true, 0.5, 1).v, -0.05);
  EXPECT_DOUBLE_EQ(recovery_command(first, true, true, 2.5, -1).w, -0.4);
  EXPECT_DOUBLE_EQ(recovery_command(first, true, false, 0.5, 1).w, 0.4) << "nothing behind";
}

TEST(Laser, BeamsAreReadAsRep117AndWhatWasNotSeenIsNeverFree) {
  LaserGeometry g = laser();  // 361 beams over 180 degrees, 0.1 to 10 m, at the base
  EXPECT_EQ(classify_beam(2.0, g), Beam::Return);
  EXPECT_EQ(classify_beam(0.1, g), Beam::Return);
  EXPECT_EQ(classify_beam(0.0, g), Beam::NoReturn);
  EXPECT_EQ(classify_beam(INFINITY, g), Beam::NoReturn);
  EXPECT_EQ(classify_beam(10.5, g), Beam::NoReturn);
  EXPECT_EQ(classify_beam(-INFINITY, g), Beam::TooClose);
  for (const double r : {double(NAN), 0.05, -1.0}) EXPECT_EQ(classify_beam(r, g), Beam::Unknown);

  const std::vector<Vec2> goals{{3, 0}, {4, 0}, {5, 0}};
  auto feasible = [&](const LaserScan& s) {
    LocalPlanner q;
    return q.plan(s, g, goals, false).feasible;
  };
  LaserScan open = scan_with_points(g, {});
  ASSERT_EQ(feasible(open), PlannerConfig{}.candidates);
  // Every beam unknown: no arc is free. Every beam too close, a laser at the robot's front (as
  // the simulated one, 0.22 m ahead of the base): no arc is free; the same laser at the base
  // centre, where range_min lies within the robot's own body, reads its body, not an obstacle.
  LaserScan blind = open, touching = open;
  std::fill(blind.ranges.begin(), blind.ranges.end(), NAN);
  std::fill(touching.ranges.begin(), touching.ranges.end(), -INFINITY);
  EXPECT_EQ(feasible(blind), 0);
  LaserGeometry front = g;
  front.T_robot_laser = {0.22, 0, 0};
  LocalPlanner at_front;
  EXPECT_EQ(at_front.plan(touching, front, goals, false).feasible, 0);
  EXPECT_EQ(feasible(touching), PlannerConfig{}.candidates);
  EXPECT_EQ(measured_fraction(blind, g), 0);
  EXPECT_EQ(measured_fraction(touching, g), 1);
  // Only the right-hand 10 % measured (a wall 0.35 m away there), the rest unknown: no arc
  // ahead or to the left is free.
  LaserScan sliver = open;
  for (int i = 0; i < g.count; ++i) sliver.ranges[i] = i < 36 ? 0.35f : NAN;
  LocalPlanner q;
  q.plan(sliver, g, goals, false);
  for (const auto& c : q.candidates()) EXPECT_FALSE(c.feasible && c.omega >= 0) << c.omega;
  // A wide unknown sector straight ahead is a wedge from 0.5 m out: points along every beam of
  // it, none nearer than 0.5 m, none in the open beams beside it.
  LaserScan wedge = open;
  for (int i = 170; i <= 190; ++i) wedge.ranges[i] = NAN;  // 10 degrees
  const auto pts = unseen_points(wedge, g, 3 * M_PI / 180, 0.5, 3.0, 0.05);
  EXPECT_GT(pts.size(), 21u * 40);
  for (const Vec2& pt : pts) {
    EXPECT_GE(pt.norm(), 0.5 - 1e-9);
    EXPECT_LE(std::abs(std::atan2(pt.y(), pt.x())), 5.01 * M_PI / 180);
  }
  EXPECT_LT(feasible(wedge), PlannerConfig{}.candidates);
  // A gap of two beams amid free space stays free; amid a wall 2 m away it takes the wall's
  // range (one point per beam).
  LaserScan gap = open;
  gap.ranges[180] = gap.ranges[181] = NAN;
  EXPECT_TRUE(unseen_points(gap, g, 3 * M_PI / 180, 0.5, 3.0, 0.05).empty());
  EXPECT_EQ(feasible(gap), PlannerConfig{}.candidates);
  std::fill(gap.ranges.begin(), gap.ranges.end(), 2.0f);
  gap.ranges[180] = gap.ranges[181] = NAN;
  const auto filled = unseen_points(gap, g, 3 * M_PI / 180, 0.5, 3.0, 0.05);
  ASSERT_EQ(filled.size(), 2u);
  for (const Vec2& pt : filled) EXPECT_NEAR(pt.norm(), 2.0, 1e-6);
  // A laser all round (720 beams from 0): a 6 degree unknown run across the seam, straight
  // ahead, is one wide run, not two narrow ones amid free space.
  LaserGeometry round = g;
  round.angle_min = 0, round.count = 720, round.angle_increment = M_PI / 360;
  LaserScan seam;
  seam.ranges.assign(720, 0.f);
  for (int i = -6; i < 6; ++i) seam.ranges[(i + 720) % 720] = NAN;
  const auto ahead = unseen_points(seam, round, 3 * M_PI / 180, 0.5, 3.0, 0.05);
  ASSERT_FALSE(ahead.empty());
  for (const Vec2& pt : ahead) EXPECT_LE(std::abs(std::atan2(pt.y(), pt.x())), 3.01 * M_PI / 180);
  // Too close: an obstacle at range_min.
  LaserScan close = open;
  close.ranges[180] = -INFINITY;
  const auto at = unseen_points(close, g, 3 * M_PI / 180, 0.5, 3.0, 0.05);
  ASSERT_EQ(at.size(), 1u);
  EXPECT_NEAR(at[0].x(), g.range_min, 1e-9);
}
