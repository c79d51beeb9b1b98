#include "retrace/features/frontend.hpp"
#include "retrace/matching/matcher.hpp"
#include "retrace/pnp/pnp.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

using namespace retrace;

namespace {
PinholeCamera test_camera() {
  PinholeCamera K;
  K.width = 640, K.height = 480, K.fx = 460, K.fy = 460, K.cx = 319.5, K.cy = 239.5;
  return K;
}
}  // namespace

TEST(Pnp, JacobianMatchesFiniteDifferences) {
  const PinholeCamera K = test_camera();
  SE3 T = Pose2{0.3, -0.2, 0.4}.to_se3();
  T.translation().z() = 0.1;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 p(u(rng) * 2, u(rng), 4 + u(rng));
    const Vec2 obs(300, 200);
    Vec2 e;
    Eigen::Matrix<double, 2, 6> J;
    ASSERT_TRUE(reprojection_jacobian(T, p, obs, K, e, J));
    const double h = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Vec6 d = Vec6::Zero();
      d[k] = h;
      Vec2 ep, em;
      Eigen::Matrix<double, 2, 6> Jx;
      reprojection_jacobian(se3_left_update(d, T), p, obs, K, ep, Jx);
      reprojection_jacobian(se3_left_update(-d, T), p, obs, K, em, Jx);
      const Vec2 numeric = (ep - em) / (2 * h);
      EXPECT_NEAR((numeric - J.col(k)).norm(), 0.0, 1e-4 * (1 + numeric.norm())) << "column " << k;
    }
  }
}

TEST(Pnp, RecoversKnownPoseWithNoiseAndOutliers) {
  const PinholeCamera K = test_camera();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0, 0.5);
  SE3 T_true = SE3::Identity();
  T_true.linear() = so3_exp(Vec3(0.02, -0.15, 0.03));
  T_true.translation() = Vec3(0.25, -0.05, -0.4);
  std::vector<Vec3> P;
  std::vector<Vec2> U;
  while (P.size() < 300) {
    const Vec3 p(u(rng) * 4, u(rng) * 2, 5 + 3 * u(rng));
    auto px = K.project(T_true * p);
    if (!px || !K.inside(*px)) continue;
    P.push_back(p);
    U.push_back(*px + Vec2(noise(rng), noise(rng)));
  }
  for (size_t i = 0; i < P.size(); i += 10)  // 30 % outliers: 3 of every 10
    for (size_t k = 0; k < 3 && i + k < P.size(); ++k)
      U[i + k] = Vec2(u(rng) * 320 + 320, u(rng) * 240 + 240);
  const PnpResult r = solve_pnp(P, U, K);
  ASSERT_TRUE(r.ok);
  const SE3 err = T_true.inverse() * r.T_c_p;
  EXPECT_LT(err.translation().norm(), 0.01);
  EXPECT_LT(rotation_angle(err) * 180 / M_PI, 0.1);
  EXPECT_GT(r.inliers, 180);
}

TEST(Pnp, RejectsPureNoise) {
  const PinholeCamera K = test_camera();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec3> P;
  std::vector<Vec2> U;
  for (int i = 0; i < 100; ++i) {
    P.emplace_back(u(rng) * 4, u(rng) * 2, 5 + 3 * u(rng));
    U.emplace_back(u(rng) * 320 + 320, u(rng) * 240 + 240);
  }
  EXPECT_FALSE(solve_pnp(P, U, K).ok);
}

// Frame-to-frame relative poses on real stereo driving data (KITTI), against ground truth.
TEST(Pnp, KittiFrameToFrameAccuracy) {
  RETRACE_REQUIRE_DATA("kitti-stereo-seq1");
  const auto kitti = test::load_kitti(data_dir);
  ASSERT_GE(kitti.T_w_c.size(), 51u);
  StereoCamera cam;
  cam.left.width = 1226, cam.left.height = 370;
  cam.left.fx = kitti.fx, cam.left.fy = kitti.fy, cam.left.cx = kitti.cx, cam.left.cy = kitti.cy;
  cam.baseline = kitti.baseline;
  FrontendConfig fc;
  fc.max_features = 2000;
  fc.grid_cols = 16, fc.grid_rows = 5;
  fc.min_depth = 2.0, fc.max_depth = 60;
  Frontend fe(fc);
  MatchConfig mc;
  mc.radius_px = 150;
  PnpConfig pc;
  std::vector<double> t_err, r_err;
  for (int i = 0; i + 1 < 51; ++i) {
    FrameFeatures a = fe.extract(kitti.left(i));
    fe.triangulate_stereo(a, kitti.left(i), kitti.right(i), cam);
    const FrameFeatures b = fe.extract(kitti.left(i + 1));
    std::vector<Vec2> centres;
    for (size_t k = 0; k < a.size(); ++k)
      centres.push_back(a.has_point(k) ? Vec2(a.keypoints[k].x, a.keypoints[k].y)
                                       : Vec2::Constant(NAN));
    const auto matches = match_in_windows(centres, a.descriptors, b, mc);
    std::vector<Vec3> P;
    std::vector<Vec2> U;
    for (const auto& m : matches) {
      P.push_back(a.points[m.ref].cast<double>());
      U.emplace_back(b.keypoints[m.frame].x, b.keypoints[m.frame].y);
    }
    const PnpResult r = solve_pnp(P, U, cam.left, pc);
    const SE3 T_gt = kitti.T_w_c[i + 1].inverse() * kitti.T_w_c[i];  // T_{i+1}_{i}
    EXPECT_TRUE(r.ok) << "pair " << i;
    const SE3 err = T_gt.inverse() * r.T_c_p;
    t_err.push_back(100 * (r.T_c_p.translation() - T_gt.translation()).norm() /
                    T_gt.translation().norm());
    r_err.push_back(rotation_angle(err) * 180 / M_PI);
  }
  std::vector<double> sorted = t_err;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  int within2 = 0, within3 = 0;
  for (size_t i = 0; i < t_err.size(); ++i) {
    within2 += t_err[i] <= 2.0 && r_err[i] <= 0.2;
    within3 += t_err[i] <= 3.0 && r_err[i] <= 0.3;
  }
  const double n = static_cast<double>(t_err.size());
  RecordProperty("median_translation_error_percent", std::to_string(median));
  std::printf(
      "KITTI frame-to-frame: median translation error %.2f %%, %.0f %% within 2 %%/0.2 deg, %.0f "
      "%% within 3 %%/0.3 deg\n",
      median, 100 * within2 / n, 100 * within3 / n);
  EXPECT_LE(median, 1.6);
  EXPECT_GE(within2 / n, 0.65);
  EXPECT_GE(within3 / n, 0.90);
}
