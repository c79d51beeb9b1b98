// The route localiser on a synthetic corridor (support/synthetic_corridor.hpp).
#include "retrace/repeat/map_expander.hpp"
#include "retrace/repeat/route_localizer.hpp"
#include "support/synthetic_corridor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace retrace {
namespace {

using Corridor = test::SyntheticCorridor;

/// Feeds the frames seen at `z[i]` with odometry `odom[i]` (metres along the route); the
/// positions of the matches returned, NaN for frames without one.
std::vector<double> drive(RouteLocalizer& route, const Corridor& c, const std::vector<double>& z,
                          const std::vector<double>& odom) {
  std::vector<double> out;
  for (size_t i = 0; i < z.size(); ++i) {
    const auto m = route.localize(c.frame(z[i]), Corridor::at(odom[i]));
    out.push_back(m ? c.z_of(*m) : std::nan(""));
  }
  return out;
}

/// Frames whose content runs 0.4 m ahead each time while odometry says the robot stands, after
/// three frames standing at 3 m that start the route: the positions accepted, in order.
std::vector<double> run_away(const Corridor& c, const LocalizerConfig& cfg) {
  RouteLocalizer route(c.map, c.voc, cfg);
  std::vector<double> z = {3.0, 3.0, 3.0};
  for (int i = 1; i < 8; ++i) z.push_back(3.0 + 0.4 * i);
  std::vector<double> accepted;
  for (double p : drive(route, c, z, std::vector<double>(z.size(), 0.0)))
    if (!std::isnan(p)) accepted.push_back(p);
  return accepted;
}

TEST(RouteLocalizer, MatchesThatCarryThePoseAlongWhileTheRobotStandsAreRefused) {
  const Corridor c;
  // Without the budget each step is within the single-match bound (0.6 m), and the pose runs
  // along the route with the frames: the control case.
  LocalizerConfig off;
  off.max_correction_m = 0;
  off.max_prediction_sigmas = 0;
  const std::vector<double> free = run_away(c, off);
  ASSERT_EQ(free.size(), 8u);
  EXPECT_NEAR(free.front(), 3.0, 0.05);
  EXPECT_NEAR(free.back(), 3.0 + 0.4 * 7, 0.05);
  // With it, the matches of the last metre of driving together move the pose at most 0.5 m.
  LocalizerConfig on;
  on.max_correction_m = 0.5;
  on.max_prediction_sigmas = 0;
  const std::vector<double> gated = run_away(c, on);
  ASSERT_GE(gated.size(), 1u);
  EXPECT_NEAR(gated.front(), 3.0, 0.05);
  for (double z : gated) EXPECT_LT(z, 3.0 + 0.5 + 0.05);
  EXPECT_LE(gated.size(), 2u);
}

TEST(RouteLocalizer, OdometryThatFallsShortIsCorrectedAsTheRobotDrives) {
  // The robot drives 0.1 m per frame; odometry says 0.095 (5 % short) and once slips 0.4 m.
  // Every frame from the third (the start's confirmation) is localised where it truly is: the
  // corrections are small, or one at a time.
  const Corridor c;
  LocalizerConfig on;
  on.max_correction_m = 0.5;
  on.max_prediction_sigmas = 0;
  RouteLocalizer route(c.map, c.voc, on);
  std::vector<double> z, odom;
  double o = 0;
  for (int i = 0; i < 50; ++i) {
    z.push_back(1.0 + 0.1 * i);
    o += i == 0 ? 0 : i == 20 ? 0.095 - 0.4 : 0.095;
    odom.push_back(o);
  }
  const std::vector<double> got = drive(route, c, z, odom);
  EXPECT_TRUE(std::isnan(got[0]) && std::isnan(got[1]));
  for (size_t i = 2; i < got.size(); ++i) EXPECT_NEAR(got[i], z[i], 0.05) << "frame " << i;
}

TEST(RouteLocalizer, AMatchFarOutsideThePredictionsUncertaintyIsRefused) {
  // The same run-away with the uncertainty gate on: right after a match the prediction is good to
  // centimetres, and a step of 0.4 m is many standard deviations; no frame moves the pose.
  const Corridor c;
  LocalizerConfig sigmas;
  sigmas.max_prediction_sigmas = 5;
  const std::vector<double> gated = run_away(c, sigmas);
  ASSERT_GE(gated.size(), 1u);
  for (double z : gated) EXPECT_NEAR(z, 3.0, 0.05);
}

TEST(RouteLocalizer, AfterAnOdometrySlipTheRouteIsFoundAgainNearWhereOdometryPutsIt) {
  // Odometry loses 0.4 m once (a wheel slip); with the uncertainty gate on, the matches that
  // follow are refused as implausible, until the search without prediction, bounded by the
  // driving since the last match, finds the true place and the next frames confirm it. No frame
  // is placed wrongly.
  const Corridor c;
  LocalizerConfig sigmas;
  sigmas.max_prediction_sigmas = 5;
  RouteLocalizer route(c.map, c.voc, sigmas);
  std::vector<double> z, odom;
  for (int i = 0; i < 45; ++i) {
    z.push_back(1.0 + 0.1 * i);
    odom.push_back(0.1 * i - (i >= 10 ? 0.4 : 0.0));
  }
  const std::vector<double> got = drive(route, c, z, odom);
  int found_again = -1;
  for (size_t i = 2; i < got.size(); ++i) {
    if (!std::isnan(got[i])) {
      EXPECT_NEAR(got[i], z[i], 0.05) << "frame " << i;
    }
    if (i >= 10 && found_again < 0 && !std::isnan(got[i])) found_again = static_cast<int>(i);
  }
  ASSERT_GE(found_again, 10);
  EXPECT_LE(found_again, 10 + LocalizerConfig{}.lost_frames_global + 3);
  EXPECT_FALSE(std::isnan(got.back()));
}

TEST(RouteLocalizer, LostWhileStandingTheSearchStaysWhereOdometryCanHaveTakenTheRobot) {
  // Trusted at 3 m; then, standing, every frame shows the corridor 7 m along (an aliased view,
  // as behind a cart that hides all but a tiled floor). The search without prediction looks only
  // as far as odometry can have carried the robot: the alias is never taken.
  const Corridor c;
  std::vector<double> z = {3.0, 3.0, 3.0};
  z.resize(40, 7.0);
  const std::vector<double> odom(z.size(), 0.0);
  RouteLocalizer bounded(c.map, c.voc);
  const std::vector<double> got = drive(bounded, c, z, odom);
  EXPECT_NEAR(got[2], 3.0, 0.05);
  for (size_t i = 3; i < got.size(); ++i)
    EXPECT_TRUE(std::isnan(got[i])) << "frame " << i << " at " << got[i];
  // Control: searching the whole map, the alias is confirmed by the frames that follow it.
  LocalizerConfig whole;
  whole.global_search_margin_m = 0;
  RouteLocalizer unbounded(c.map, c.voc, whole);
  EXPECT_NEAR(drive(unbounded, c, z, odom).back(), 7.0, 0.05);
}

TEST(RouteLocalizer, AMatchWithoutPredictionIsTrustedOnlyOnceTheNextFramesConfirmIt) {
  // The first frame looks like the corridor 6 m along (an aliased place); the robot is at 2 m and
  // drives on 0.1 m per frame, as odometry says.
  const Corridor c;
  const std::vector<double> z = {6.0, 2.1, 2.2, 2.3, 2.4, 2.5};
  const std::vector<double> odom = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5};
  LocalizerConfig cfg;  // confirm_frames = 3 by default
  RouteLocalizer route(c.map, c.voc, cfg);
  const std::vector<double> got = drive(route, c, z, odom);
  // 6 m is not confirmed by the view at 2.1 m; 2.2 m is, by 2.3 and 2.4 m.
  for (size_t i = 0; i < 4; ++i) EXPECT_TRUE(std::isnan(got[i])) << "frame " << i;
  EXPECT_NEAR(got[4], 2.4, 0.05);
  EXPECT_NEAR(got[5], 2.5, 0.05);
  EXPECT_EQ(route.failures_in_a_row(), 0);
  // Control: trusted at once, the aliased frame puts the robot 6 m along.
  LocalizerConfig at_once;
  at_once.confirm_frames = 1;
  RouteLocalizer eager(c.map, c.voc, at_once);
  EXPECT_NEAR(drive(eager, c, z, odom)[0], 6.0, 0.05);
}

TEST(RouteLocalizer, PredictsFromTheLastTrustedMatchAndForgetsWhenOdometryBreaks) {
  const Corridor c;
  RouteLocalizer route(c.map, c.voc);
  EXPECT_FALSE(route.predict(Corridor::at(0)));
  drive(route, c, {4.0, 4.1, 4.2}, {10.0, 10.1, 10.2});  // odometry starts anywhere
  ASSERT_TRUE(route.last_match());
  const auto p = route.predict(Corridor::at(10.7));
  ASSERT_TRUE(p);
  EXPECT_NEAR((c.map.relative(c.keyframe(0), p->first) * p->second).translation().z(), 4.7, 0.05);
  route.forget();
  EXPECT_FALSE(route.predict(Corridor::at(10.7)));
  EXPECT_FALSE(route.last_match());
}

/// A depth image (metres) with each feature's true depth at its pixel, NaN elsewhere.
cv::Mat depth_of(const FrameFeatures& f, const PinholeCamera& K) {
  cv::Mat d(K.height, K.width, CV_32F, cv::Scalar(std::nanf("")));
  for (size_t i = 0; i < f.size(); ++i)
    d.at<float>(static_cast<int>(std::lround(f.keypoints[i].y)),
                static_cast<int>(std::lround(f.keypoints[i].x))) = f.points[i].z();
  return d;
}

FeatureSet features_of(const FrameFeatures& f) {
  FeatureSet fs;
  for (size_t i = 0; i < f.size(); ++i) {
    fs.pixels.emplace_back(f.keypoints[i].x, f.keypoints[i].y);
    fs.descriptors.push_back(f.descriptors[i]);
    fs.points.push_back(f.points[i]);
  }
  return fs;
}

/// The same corridor at night: the same places, every descriptor changed (nothing of the
/// daytime keyframes matches).
Corridor at_night(const Corridor& day, std::mt19937_64& rng) {
  Corridor night = day;
  for (auto& d : night.descriptors) d = {rng(), rng(), rng(), rng()};
  return night;
}

TEST(Localizer, TriageTriesTheExperienceThatMatchedLatelyAtThePredictedPlace) {
  const Corridor day;
  std::mt19937_64 rng(11);
  const Corridor night = at_night(day, rng);
  Map map = day.map;
  const KeyframeId k3 = day.keyframe(3), k6 = day.keyframe(6);
  // Last night's repeat left a frame at keyframe 3. A dusk repeat left one at keyframe 6 that
  // BoW likes best (the very descriptors of tonight's frame) but whose geometry is another
  // place's (the points shuffled).
  const FrameFeatures query = night.frame(3.2);
  const uint32_t dusk = map.begin_experience("dusk", "18:00");
  FeatureSet decoy = features_of(query);
  std::shuffle(decoy.points.begin(), decoy.points.end(), rng);
  for (size_t i = 0; i < decoy.size(); ++i)
    decoy.pixels[i] = day.K.project(decoy.points[i].cast<double>())->cast<float>();
  map.attach_expanded(k6, SE3::Identity(), decoy);
  const uint32_t last_night = map.begin_experience("night", "02:00");
  map.attach_expanded(k3, SE3::Identity(), features_of(night.frame(3.0)));

  LocalizerConfig cfg;
  cfg.candidates = 1;  // BoW's single best is the decoy
  const Localizer loc(map, day.voc, cfg);
  LocalizeQuery q;
  q.prediction = std::make_pair(k3, Corridor::at(0.2));
  q.since_match_m = 0.2;
  // Without a ranking: the decoy, then keyframes 3 and 4 of the day. Nothing matches.
  EXPECT_FALSE(loc.localize(query, q));
  // Last night matched lately: its frame at the predicted keyframe is tried, and matches.
  q.recent_experiences = {static_cast<int64_t>(last_night), kTeachExperience};
  const auto m = loc.localize(query, q);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->keyframe, k3);
  ASSERT_TRUE(m->expanded);
  EXPECT_EQ(loc.experience_of(*m), last_night);
  EXPECT_NEAR(day.z_of(*m), 3.2, 0.05);
  // Behind the teach in the ranking it is still tried (after the others).
  q.recent_experiences = {kTeachExperience, static_cast<int64_t>(last_night)};
  EXPECT_TRUE(loc.localize(query, q));
  // Only dusk matched lately: dusk has no frame at keyframes 3 or 4.
  q.recent_experiences = {static_cast<int64_t>(dusk)};
  EXPECT_FALSE(loc.localize(query, q));
  // Triage off.
  LocalizerConfig off = cfg;
  off.triage_experiences = 0;
  q.recent_experiences = {static_cast<int64_t>(last_night)};
  EXPECT_FALSE(Localizer(map, day.voc, off).localize(query, q));
}

TEST(RouteLocalizer, RanksTheExperiencesOfItsRecentMatchesByHowOftenTheyMatched) {
  const Corridor day;
  std::mt19937_64 rng(12);
  const Corridor night = at_night(day, rng);
  Map map = day.map;
  const uint32_t x = map.begin_experience("night", "");
  for (int k = 0; k <= 10; ++k)
    map.attach_expanded(day.keyframe(k), SE3::Identity(), features_of(night.frame(k)));
  LocalizerConfig cfg;
  cfg.triage_window = 4;
  cfg.confirm_frames = 1;  // the first frame starts the route at once
  RouteLocalizer route(map, day.voc, cfg);
  // By day: the teach's keyframes.
  for (double z : {2.0, 2.2, 2.4, 2.6}) ASSERT_TRUE(route.localize(day.frame(z), Corridor::at(z)));
  EXPECT_EQ(route.recent_experiences(), (std::vector<int64_t>{kTeachExperience}));
  // The light goes: night's frames match; after three of the four last, night ranks first.
  for (double z : {2.8, 3.0, 3.2}) ASSERT_TRUE(route.localize(night.frame(z), Corridor::at(z)));
  EXPECT_EQ(route.recent_experiences(),
            (std::vector<int64_t>{static_cast<int64_t>(x), kTeachExperience}));
}

TEST(MapExpander, KeepsUnmatchedFramesWithDepthAndAttachesEachToTheNearestKeyframe) {
  const Corridor c;
  Map map = c.map;
  RouteLocalizer route(map, c.voc);
  MapExpander expander(map, StereoCamera{c.K, 0.12});
  const Frontend frontend;
  const cv::Mat left(c.K.height, c.K.width, CV_8UC1, cv::Scalar(0));
  const FrameFeatures f = c.frame(3.1);
  // Kept: depth registered to the left image (the size of it).
  expander.keep(f, frontend, left, {}, depth_of(f, c.K), Corridor::at(3.1));
  ASSERT_EQ(expander.pending(), 1u);
  // Not kept: too near the last kept frame; no second image; a depth image of another size.
  expander.keep(c.frame(3.2), frontend, left, {}, depth_of(c.frame(3.2), c.K), Corridor::at(3.2));
  expander.keep(c.frame(3.6), frontend, left, {}, {}, Corridor::at(3.6));
  expander.keep(c.frame(3.9), frontend, left, {}, cv::Mat(120, 160, CV_32F, cv::Scalar(2.0f)),
                Corridor::at(3.9));
  EXPECT_EQ(expander.pending(), 1u);
  // Matches at keyframes 2 and 4 place it: it joins keyframe 3, 0.1 m behind it.
  Localization prev, now;
  prev.keyframe = c.keyframe(2), prev.T_k_c = Corridor::at(0);
  now.keyframe = c.keyframe(4), now.T_k_c = Corridor::at(0);
  EXPECT_EQ(expander.attach(prev, Corridor::at(2.0), now, Corridor::at(4.0), route), 1);
  EXPECT_EQ(expander.pending(), 0u);
  const Keyframe& k3 = map.at(c.keyframe(3));
  ASSERT_EQ(k3.expanded.size(), 1u);
  EXPECT_NEAR(k3.expanded[0].T_keyframe_frame.translation().z(), 0.1, 1e-9);
  // Its 3D points are the features' own, from the depth image.
  ASSERT_GT(k3.expanded[0].features.size(), 100u);
  const Vec3 p = k3.expanded[0].features.points[0].cast<double>();
  double nearest = 1e9;
  for (const auto& q : f.points) nearest = std::min(nearest, (q.cast<double>() - p).norm());
  EXPECT_LT(nearest, 0.02);
}

// The frames between two matches are placed from the first through odometry: when the second
// is further from where odometry carried the first than odometry allows, one of the two was
// wrong, and the frames would carry that error into the map. They are dropped. A match made
// without prediction (localised again after a gap) is checked the same way.
TEST(MapExpander, DropsTheFramesBetweenTwoMatchesThatDisagree) {
  const Corridor c;
  const Frontend frontend;
  const cv::Mat left(c.K.height, c.K.width, CV_8UC1, cv::Scalar(0));
  // First match at keyframe 2, the camera 2.0 m along; the second at keyframe 4, odometry says
  // 4.0 m along, and the match says the camera is `off` from keyframe 4. Driven 2 m: 0.1 m + 2 %
  // of it (0.14 m) may be corrected.
  auto attached = [&](const Vec3& off, double max_correction_m) {
    Map map = c.map;
    RouteLocalizer route(map, c.voc);
    MapExpanderConfig cfg;
    cfg.max_correction_m = max_correction_m;
    MapExpander expander(map, StereoCamera{c.K, 0.12}, cfg);
    const FrameFeatures f = c.frame(3.1);
    expander.keep(f, frontend, left, {}, depth_of(f, c.K), Corridor::at(3.1));
    EXPECT_EQ(expander.pending(), 1u);
    Localization prev, now;
    prev.keyframe = c.keyframe(2), prev.T_k_c = Corridor::at(0);
    now.keyframe = c.keyframe(4), now.T_k_c = Corridor::at(0);
    now.T_k_c.translation() += off;
    const int n = expander.attach(prev, Corridor::at(2.0), now, Corridor::at(4.0), route);
    EXPECT_EQ(expander.pending(), 0u);
    EXPECT_EQ(map.stats().expanded_frames, static_cast<size_t>(n));
    EXPECT_EQ(expander.dropped_disagreeing(), 1 - n);
    return n;
  };
  EXPECT_EQ(attached(Vec3(0.0, 0.0, 0.13), 0.1), 1);    // within 0.14 m
  EXPECT_EQ(attached(Vec3(0.05, 0.02, -0.1), 0.1), 1);  // within it, every way
  EXPECT_EQ(attached(Vec3(0.3, 0.0, 0.0), 0.1), 0);     // a 0.3 m jump sideways
  EXPECT_EQ(attached(Vec3(0.0, 0.0, -0.15), 0.1), 0);   // just past it, behind
  EXPECT_EQ(attached(Vec3(0.3, 0.0, 0.0), 0), 1);       // the check off: the paper's expansion
}

// Odometry reads 5 % short and the later match says so: the camera is 2.1 m past the first
// match, not 2.0 m, and 0.08 m to the right. A frame kept 1.1 m along odometry's way (truly
// 1.155 m) gets 55 % of that correction, so it is placed where it was rather than where
// odometry from the first match alone puts it (0.055 m short, 0.044 m aside). A heading that the
// later match alone gives is not shared: the frame keeps odometry's.
TEST(MapExpander, SharesTheLaterMatchsCorrectionAmongTheFramesByTheWayDrivenToEach) {
  const Corridor c;
  const Frontend frontend;
  const cv::Mat left(c.K.height, c.K.width, CV_8UC1, cv::Scalar(0));
  auto placed = [&](bool share, double max_correction_m, double yaw_deg = 0) {
    Map map = c.map;
    RouteLocalizer route(map, c.voc);
    MapExpanderConfig cfg;
    cfg.share_correction = share;
    cfg.max_correction_m = max_correction_m;
    MapExpander expander(map, StereoCamera{c.K, 0.12}, cfg);
    const FrameFeatures f = c.frame(3.155);
    expander.keep(f, frontend, left, {}, depth_of(f, c.K), Corridor::at(3.1));
    Localization prev, now;
    prev.keyframe = c.keyframe(2), prev.T_k_c = Corridor::at(0);
    now.keyframe = c.keyframe(4), now.T_k_c = Corridor::at(0.1);
    now.T_k_c.translation().x() += 0.08;
    now.T_k_c.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Vec3::UnitY()).toRotationMatrix() *
                         now.T_k_c.linear();
    EXPECT_EQ(expander.attach(prev, Corridor::at(2.0), now, Corridor::at(4.0), route), 1);
    const Keyframe& k3 = map.at(c.keyframe(3));
    EXPECT_EQ(k3.expanded.size(), 1u);
    return k3.expanded.empty() ? SE3::Identity() : k3.expanded[0].T_keyframe_frame;
  };
  for (double yaw_deg : {0.0, 5.0}) {
    const SE3 shared = placed(true, 0.1, yaw_deg);
    EXPECT_NEAR(shared.translation().z(), 0.155, 1e-6) << yaw_deg;
    EXPECT_NEAR(shared.translation().x(), 0.044, 1e-6) << yaw_deg;
    EXPECT_NEAR(rotation_angle(shared), 0.0, 1e-9) << yaw_deg;
  }
  // Not shared, or the check off (the paper's expansion): from the first match alone.
  for (const SE3& alone : {placed(false, 0.1), placed(true, 0.0)}) {
    EXPECT_NEAR(alone.translation().z(), 0.1, 1e-6);
    EXPECT_NEAR(alone.translation().x(), 0.0, 1e-6);
  }
}

}  // namespace
}  // namespace retrace
