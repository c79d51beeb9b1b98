// The localiser on a synthetic corridor: keyframes every metre along a straight route, frames
// made by projecting the same textured walls from a known camera pose.
#include "retrace/repeat/localizer.hpp"

#include <gtest/gtest.h>

#include <random>

namespace retrace {
namespace {

struct Corridor {
  PinholeCamera K{320, 240, 230, 230, 159.5, 119.5};
  std::vector<Vec3> points;  ///< world frame: x right, y down, z along the route
  std::vector<Descriptor> descriptors;
  Map map{K, SE3::Identity()};
  Vocabulary voc;

  Corridor() {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> along(0, 16), height(-0.9, 0.9), across(-1.2, 1.2);
    for (int i = 0; i < 1500; ++i) {
      const double side = i % 3 == 0 ? -1.3 : i % 3 == 1 ? 1.3 : 0;
      // Two walls and a ceiling strip.
      points.push_back(side != 0 ? Vec3(side, height(rng), along(rng))
                                 : Vec3(across(rng), -1.0, along(rng)));
      descriptors.push_back({rng(), rng(), rng(), rng()});
    }
    std::vector<std::vector<Descriptor>> images;
    for (int k = 0; k <= 10; ++k) {
      Keyframe kf;
      kf.T_prev_this = k == 0 ? SE3::Identity() : at(1.0);
      const FrameFeatures f = frame(k);
      for (size_t i = 0; i < f.size(); ++i) {
        kf.features.pixels.emplace_back(f.keypoints[i].x, f.keypoints[i].y);
        kf.features.descriptors.push_back(f.descriptors[i]);
        kf.features.points.push_back(f.points[i]);
      }
      images.push_back(kf.features.descriptors);
      map.add(std::move(kf));
    }
    voc = Vocabulary::train(images, VocabularyParams{8, 3, 5, 1});
  }
  static SE3 at(double z) {
    SE3 T = SE3::Identity();
    T.translation() = Vec3(0, 0, z);
    return T;
  }
  /// What the camera at `z` along the route sees (exact pixels, 3D points in its frame).
  FrameFeatures frame(double z) const {
    FrameFeatures f;
    f.width = K.width, f.height = K.height;
    for (size_t i = 0; i < points.size(); ++i) {
      const Vec3 p = points[i] - Vec3(0, 0, z);
      if (p.z() < 0.5 || p.z() > 8) continue;
      const auto px = K.project(p);
      if (!px || px->x() < 0 || px->y() < 0 || px->x() >= K.width || px->y() >= K.height) continue;
      f.keypoints.push_back({static_cast<float>(px->x()), static_cast<float>(px->y()), 1, 0});
      f.descriptors.push_back(descriptors[i]);
      f.points.push_back(p.cast<float>());
    }
    return f;
  }
  KeyframeId keyframe(int k) const { return map.keyframes()[k].id; }
  /// Where a match puts the camera along the route.
  double z_of(const Localization& loc) const {
    return (map.relative(keyframe(0), loc.keyframe) * loc.T_k_c).translation().z();
  }
};

/// Frames whose content runs 0.4 m ahead each time while odometry says the robot stands (the
/// prediction is the last match): the positions the localiser accepts, in order.
std::vector<double> run_away(const Corridor& c, const LocalizerConfig& cfg) {
  Localizer loc(c.map, c.voc, cfg);
  std::optional<std::pair<KeyframeId, SE3>> prediction =
      std::make_pair(c.keyframe(3), Corridor::at(0));
  std::vector<double> accepted;
  for (int i = 0; i < 8; ++i) {
    const auto m = loc.localize(c.frame(3.0 + 0.4 * i), prediction);
    if (!m) continue;
    accepted.push_back(c.z_of(*m));
    prediction = std::make_pair(m->keyframe, m->T_k_c);
  }
  return accepted;
}

TEST(Localizer, MatchesThatCarryThePoseAlongWhileTheRobotStandsAreRefused) {
  const Corridor c;
  // Without the budget each step is within the single-match bound (0.6 m), and the pose runs
  // along the route with the frames: the control case.
  LocalizerConfig off;
  off.max_correction_m = 0;
  const std::vector<double> free = run_away(c, off);
  ASSERT_EQ(free.size(), 8u);
  EXPECT_NEAR(free.back(), 3.0 + 0.4 * 7, 0.05);
  // With it, the matches of the last metre of driving together move the pose at most 0.5 m.
  LocalizerConfig on;
  on.max_correction_m = 0.5;
  const std::vector<double> gated = run_away(c, on);
  ASSERT_GE(gated.size(), 1u);
  EXPECT_NEAR(gated.front(), 3.0, 0.05);
  for (double z : gated) EXPECT_LT(z, 3.0 + 0.5 + 0.05);
  EXPECT_LE(gated.size(), 2u);
}

TEST(Localizer, OdometryThatFallsShortIsCorrectedAsTheRobotDrives) {
  // The robot drives 0.1 m per frame; odometry says 0.095 (5 % short) and once slips 0.4 m.
  // Every frame is localised where it truly is: the corrections are small, or one at a time.
  const Corridor c;
  LocalizerConfig on;
  on.max_correction_m = 0.5;
  Localizer loc(c.map, c.voc, on);
  std::optional<std::pair<KeyframeId, SE3>> last = std::make_pair(c.keyframe(1), Corridor::at(0));
  int localised = 0;
  for (int i = 0; i < 50; ++i) {
    const double z = 1.0 + 0.1 * i;
    const double odom_step = i == 0 ? 0 : i == 20 ? 0.095 - 0.4 : 0.095;
    const auto prediction =
        std::make_pair(last->first, SE3(last->second * Corridor::at(odom_step)));
    const auto m = loc.localize(c.frame(z), prediction);
    if (!m) continue;
    ++localised;
    EXPECT_NEAR(c.z_of(*m), z, 0.05) << "frame " << i;
    last = std::make_pair(m->keyframe, m->T_k_c);
  }
  EXPECT_EQ(localised, 50);
}

}  // namespace
}  // namespace retrace
