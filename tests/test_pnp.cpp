#include "retrace/common/stats.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/matching/matcher.hpp"
#include "retrace/pnp/pnp.hpp"
#include "retrace/repeat/localizer.hpp"
#include "test_data.hpp"

#include <Eigen/Eigenvalues>

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <map>
#include <optional>
#include <random>

using namespace retrace;

namespace {

/// KITTI frames with features and stereo points, extracted once for all tests of this file.
struct KittiFrames {
  test::Kitti kitti;
  StereoCamera cam;
  std::vector<FrameFeatures> frames;
};

/// `describe_scale` as in FrontendConfig; one extraction per value, kept for all tests.
const KittiFrames& kitti_frames(const std::filesystem::path& dir, double describe_scale = 1.0) {
  static std::map<double, KittiFrames> cache;
  if (const auto it = cache.find(describe_scale); it != cache.end()) return it->second;
  KittiFrames k;
  k.kitti = test::load_kitti(dir);
  k.cam.left.width = 1226, k.cam.left.height = 370;
  k.cam.left.fx = k.kitti.fx, k.cam.left.fy = k.kitti.fy;
  k.cam.left.cx = k.kitti.cx, k.cam.left.cy = k.kitti.cy;
  k.cam.baseline = k.kitti.baseline;
  FrontendConfig fc;
  fc.max_features = 2000;
  fc.grid_cols = 16, fc.grid_rows = 5;
  fc.min_depth = 2.0, fc.max_depth = 60;
  fc.describe_scale = describe_scale;
  Frontend fe(fc);
  for (size_t i = 0; i < k.kitti.T_w_c.size(); ++i) {
    const int f = static_cast<int>(i);
    k.frames.push_back(fe.extract(k.kitti.left(f)));
    fe.triangulate_stereo(k.frames.back(), k.kitti.left(f), k.kitti.right(f), k.cam);
  }
  return cache.emplace(describe_scale, std::move(k)).first->second;
}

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

TEST(Pnp, CovarianceMatchesTheScatterOfSolutionsAndGrowsWithDistance) {
  // 200 solves of the same pose with fresh 1 px pixel noise: the spread of the camera's position
  // along its axis is what the reported covariance says (within 30 %), and points of the same
  // spread four times as far away leave the forward distance far less certain.
  const PinholeCamera K = test_camera();
  auto forward_spread = [&](double depth, double* predicted) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    std::normal_distribution<double> noise(0, 1.0);
    std::vector<Vec3> P;
    while (P.size() < 60) {
      const Vec3 p(u(rng) * 1.5, u(rng) * 1.0, depth * (1 + 0.3 * u(rng)));
      if (auto px = K.project(p); px && K.inside(*px)) P.push_back(p);
    }
    std::vector<double> z;
    double sigma = 0;
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<Vec2> U;
      for (const Vec3& p : P) U.push_back(*K.project(p) + Vec2(noise(rng), noise(rng)));
      const PnpResult r = solve_pnp(P, U, K, PnpConfig{}, SE3::Identity());
      if (!r.ok) continue;
      z.push_back(r.T_c_p.inverse().translation().z());
      sigma += r.forward_sigma_m();
    }
    EXPECT_GE(z.size(), 190u);
    *predicted = sigma / z.size();
    double mean = 0, var = 0;
    for (double v : z) mean += v;
    mean /= z.size();
    for (double v : z) var += (v - mean) * (v - mean);
    return std::sqrt(var / (z.size() - 1));
  };
  double near_pred = 0, far_pred = 0;
  const double near = forward_spread(2.0, &near_pred), far = forward_spread(8.0, &far_pred);
  EXPECT_NEAR(near_pred / near, 1.0, 0.3) << near_pred << " vs " << near;
  EXPECT_NEAR(far_pred / far, 1.0, 0.3) << far_pred << " vs " << far;
  EXPECT_GT(far_pred, 8 * near_pred);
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

namespace {

/// Points in front of the camera seen from a pose T_true with noise and a share of outliers.
struct Scene {
  std::vector<Vec3> P;
  std::vector<Vec2> U;
};

Scene make_scene(const SE3& T_true, double outlier_share, uint32_t seed, double x_range = 6) {
  const PinholeCamera K = test_camera();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_real_distribution<double> share(0, 1);
  std::normal_distribution<double> noise(0, 0.5);
  Scene s;
  while (s.P.size() < 200) {
    const Vec3 p(u(rng) * x_range, u(rng) * 2, 8 + 4 * u(rng));
    auto px = K.project(T_true * p);
    if (!px || !K.inside(*px)) continue;
    s.P.push_back(p);
    s.U.push_back(share(rng) < outlier_share ? Vec2(u(rng) * 320 + 320, u(rng) * 240 + 240)
                                             : *px + Vec2(noise(rng), noise(rng)));
  }
  return s;
}

SE3 wide_motion() {
  SE3 T = SE3::Identity();  // T_c_p: the camera 3 m ahead, turned 15 deg
  T.linear() = so3_exp(Vec3(0, 15 * M_PI / 180, 0));
  T.translation() = T.linear() * Vec3(0.3, 0, -3.0);
  return T;
}

}  // namespace

TEST(Pnp, WideBaselineFromIdentityWithManyOutliers) {
  const SE3 T_true = wide_motion();
  const Scene s = make_scene(T_true, 0.5, 11);
  const PnpResult r = solve_pnp(s.P, s.U, test_camera());
  ASSERT_TRUE(r.ok) << to_string(r.verdict);
  EXPECT_GT(r.ransac_iterations, 0);
  const SE3 err = T_true.inverse() * r.T_c_p;
  EXPECT_LT(err.translation().norm(), 0.05);
  EXPECT_LT(rotation_angle(err) * 180 / M_PI, 0.2);
}

TEST(Pnp, DeterministicAndLeavesOpenCvRandomStateAlone) {
  const Scene s = make_scene(wide_motion(), 0.5, 12);
  const uint64_t before = cv::theRNG().state;
  const PnpResult a = solve_pnp(s.P, s.U, test_camera());
  EXPECT_EQ(cv::theRNG().state, before);
  const PnpResult b = solve_pnp(s.P, s.U, test_camera());
  EXPECT_TRUE(a.T_c_p.isApprox(b.T_c_p, 0));
  EXPECT_EQ(a.inlier_mask, b.inlier_mask);
  EXPECT_EQ(a.ransac_iterations, b.ransac_iterations);
}

TEST(Pnp, TrustedPriorSkipsRansacAndConverges) {
  const SE3 T_true = wide_motion();
  const Scene s = make_scene(T_true, 0.3, 13);
  SE3 prior = T_true;
  prior.translation() += Vec3(0.01, 0, 0.02);
  const PnpResult r = solve_pnp(s.P, s.U, test_camera(), {}, prior);
  ASSERT_TRUE(r.ok) << to_string(r.verdict);
  EXPECT_TRUE(r.prior_trusted);
  EXPECT_EQ(r.ransac_iterations, 0);
  EXPECT_TRUE(r.converged);
  EXPECT_LT((T_true.inverse() * r.T_c_p).translation().norm(), 0.05);
}

TEST(Pnp, DistantPriorIsNotTrustedAndTheAnswerIsRefused) {
  const SE3 T_true = wide_motion();
  const Scene s = make_scene(T_true, 0.3, 14);
  SE3 prior = T_true;
  prior.translation() += Vec3(0, 0, 2.0);  // 2 m off: beyond max_prior_m
  const PnpResult r = solve_pnp(s.P, s.U, test_camera(), {}, prior);
  EXPECT_FALSE(r.prior_trusted);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.verdict, PnpVerdict::FarFromPrior);
  // RANSAC still found the true pose; only the verdict refuses it.
  EXPECT_LT((T_true.inverse() * r.T_c_p).translation().norm(), 0.05);
}

TEST(Pnp, InliersClusteredInOneCornerAreRefused) {
  // All points in a small patch of the image: a pose fitted to them is poorly constrained.
  const PinholeCamera K = test_camera();
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> u(0, 1);
  Scene s;
  for (int i = 0; i < 80; ++i) {
    const Vec2 px(20 + 100 * u(rng), 20 + 80 * u(rng));
    s.P.push_back(K.backproject(px, 6 + 2 * u(rng)));
    s.U.push_back(px);
  }
  const PnpResult r = solve_pnp(s.P, s.U, K);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.verdict, PnpVerdict::Clustered);
}

TEST(Matcher, KeypointGridVisitsWhatAListPerCellVisitsInTheSameOrder) {
  // The reference: a list of keypoint indices per cell, cells row by row, each cell in index
  // order, a keypoint visited when strictly inside the radius. The grid must visit the same
  // keypoints in the same order (the matcher keeps the first of equally good candidates), also
  // for windows partly or wholly outside the image.
  std::mt19937 rng(11);
  FrameFeatures f;
  f.width = 640, f.height = 480;
  std::uniform_real_distribution<float> ux(0, 639.99f), uy(0, 479.99f);
  for (int i = 0; i < 1500; ++i) f.keypoints.push_back({ux(rng), uy(rng), 1, 0});
  const int cell = 32, cols = 20, rows = 15;
  std::vector<std::vector<uint32_t>> lists(cols * rows);
  for (uint32_t i = 0; i < f.size(); ++i)
    lists[std::min(rows - 1, static_cast<int>(f.keypoints[i].y) / cell) * cols +
          std::min(cols - 1, static_cast<int>(f.keypoints[i].x) / cell)]
        .push_back(i);
  const KeypointGrid grid(f, cell);
  std::uniform_real_distribution<double> cx(-200, 840), cy(-200, 680), cr(1, 150);
  for (int w = 0; w < 2000; ++w) {
    const Vec2 c(cx(rng), cy(rng));
    const double r = cr(rng);
    std::vector<uint32_t> expected, got;
    const int x0 = std::max(0, static_cast<int>(std::floor((c.x() - r) / cell)));
    const int x1 = std::min(cols - 1, static_cast<int>(std::floor((c.x() + r) / cell)));
    const int y0 = std::max(0, static_cast<int>(std::floor((c.y() - r) / cell)));
    const int y1 = std::min(rows - 1, static_cast<int>(std::floor((c.y() + r) / cell)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        for (uint32_t i : lists[y * cols + x]) {
          const double dx = f.keypoints[i].x - c.x(), dy = f.keypoints[i].y - c.y();
          if (dx * dx + dy * dy < r * r) expected.push_back(i);
        }
    grid.for_each_within(c, r, [&](uint32_t i) { got.push_back(i); });
    ASSERT_EQ(got, expected) << "window at (" << c.x() << ", " << c.y() << "), radius " << r;
  }
}

TEST(Matcher, WindowCollectionKeepsExactlyTheKeypointsOfTheCircleAndTheEllipse) {
  // collect_in_window scans only the cells that each cell row's chord and the ellipse's bounding
  // box reach: it must still find every keypoint that the circle and ellipse tests keep, checked
  // here against all keypoints, for the matcher's windows (from predicted_windows), for random
  // ellipses of any shape and orientation, for keypoints just outside the image (clamped into
  // the edge cells) and for windows beside the image.
  std::mt19937 rng(12);
  FrameFeatures f;
  f.width = 640, f.height = 480;
  std::uniform_real_distribution<float> ux(-3, 643), uy(-3, 483);
  for (int i = 0; i < 1500; ++i) f.keypoints.push_back({ux(rng), uy(rng), 1, 0});
  const PinholeCamera K = test_camera();
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 2000; ++i)
    pts.emplace_back(static_cast<float>(4 * u(rng)), static_cast<float>(u(rng)),
                     static_cast<float>(3 + 2 * u(rng)));
  MotionSigma sigma;
  sigma.forward_m = 0.5, sigma.lateral_m = 0.2, sigma.yaw_deg = 5;
  std::vector<Window> windows = predicted_windows(pts, SE3::Identity(), sigma, K, {});
  for (int i = 0; i < 2000; ++i) {  // random ellipses, axes 2-150 px, inside their circle
    const double a = 2 + 148 * std::abs(u(rng)), b = 2 + 148 * std::abs(u(rng)), t = 4 * u(rng);
    const Eigen::Matrix2d R = Eigen::Rotation2Dd(t).toRotationMatrix();
    Window w;
    w.centre = Vec2(320 + 500 * u(rng), 240 + 400 * u(rng));
    w.info = R * Eigen::Vector2d(1 / (a * a), 1 / (b * b)).asDiagonal() * R.transpose();
    w.radius = std::max(a, b) * (1 + 0.2 * std::abs(u(rng)));
    windows.push_back(w);
  }
  windows.emplace_back();  // NaN centre: nothing
  size_t kept = 0, elongated = 0;
  std::vector<uint32_t> got;
  for (const int cell : {16, 32}) {
    const KeypointGrid grid(f, cell);
    for (const Window& w : windows) {
      std::vector<uint32_t> expected;
      for (uint32_t j = 0; w.centre.allFinite() && j < f.size(); ++j) {
        const Vec2 d(f.keypoints[j].x - w.centre.x(), f.keypoints[j].y - w.centre.y());
        if (d.squaredNorm() < w.radius * w.radius && d.dot(w.info * d) <= 1.0)
          expected.push_back(j);
      }
      grid.collect_in_window(w, got);
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, expected) << "cells of " << cell << " px, window at (" << w.centre.x() << ", "
                               << w.centre.y() << "), radius " << w.radius;
      kept += got.size();
      const Eigen::Vector2d ev =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(w.info).eigenvalues();
      elongated += w.centre.allFinite() && ev.maxCoeff() > 2 * ev.minCoeff();
    }
  }
  EXPECT_GT(kept, windows.size());  // the windows held keypoints ...
  EXPECT_GT(elongated, 1000u);      // ... and many were ellipses, not circles
}

TEST(Matcher, UncertaintyWindowsHoldTrueMatchesOfNearPointsUnderForwardMotion) {
  // 3 m forward: near points off-centre move far more than one fixed radius; the windows of the
  // "lost" uncertainty must contain almost all true positions, and be small for far points.
  const PinholeCamera K = test_camera();
  SE3 T = SE3::Identity();
  T.translation() = Vec3(0, 0, -3.0);
  std::mt19937 rng(16);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3f> pts;
  std::vector<Vec2> truth;
  while (pts.size() < 300) {
    const Vec3 p(u(rng) * 6, u(rng) * 1.5, 10 + 8 * u(rng));
    auto a = K.project(p), b = K.project(T * p);
    if (!a || !b || !K.inside(*a) || !K.inside(*b)) continue;
    pts.push_back(p.cast<float>());
    truth.push_back(*b);
  }
  const LocalizerConfig lc;
  const auto w = predicted_windows(pts, SE3::Identity(), lc.unpredicted_sigma, K, lc.windows);
  int inside = 0, beyond_fixed = 0;
  double far_r = 0, near_r = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    ASSERT_TRUE(w[i].centre.allFinite());
    const Vec2 d = truth[i] - w[i].centre;
    inside += d.dot(w[i].info * d) <= 1.0;
    beyond_fixed += d.norm() > 150;
    (pts[i].z() > 15 ? far_r : near_r) = std::max(pts[i].z() > 15 ? far_r : near_r, w[i].radius);
  }
  EXPECT_GT(beyond_fixed, 0);  // the motion is one a fixed 150 px window cannot hold
  EXPECT_GE(inside, 0.97 * pts.size());
  EXPECT_LT(far_r, near_r);
}

namespace {

/// Frame-to-frame PnP errors on KITTI: translation in % of the step, rotation in degrees.
struct StepErrors {
  std::vector<double> t_err, r_err;
  int failures = 0;
};

StepErrors kitti_frame_to_frame(const KittiFrames& kf) {
  MatchConfig mc;
  mc.radius_px = 150;
  PnpConfig pc;
  StepErrors e;
  for (int i = 0; i + 1 < 51; ++i) {
    const FrameFeatures& a = kf.frames[i];
    const FrameFeatures& b = kf.frames[i + 1];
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
    const PnpResult r = solve_pnp(P, U, kf.cam.left, pc);
    const SE3 T_gt = kf.kitti.T_w_c[i + 1].inverse() * kf.kitti.T_w_c[i];  // T_{i+1}_{i}
    e.failures += !r.ok;
    const SE3 err = T_gt.inverse() * r.T_c_p;
    e.t_err.push_back(100 * (r.T_c_p.translation() - T_gt.translation()).norm() /
                      T_gt.translation().norm());
    e.r_err.push_back(rotation_angle(err) * 180 / M_PI);
  }
  return e;
}

}  // namespace

// Frame-to-frame relative poses on real stereo driving data (KITTI), against ground truth.
TEST(Pnp, KittiFrameToFrameAccuracy) {
  RETRACE_REQUIRE_DATA("kitti-stereo-seq1");
  const KittiFrames& kf = kitti_frames(data_dir);
  ASSERT_GE(kf.kitti.T_w_c.size(), 51u);
  const StepErrors e = kitti_frame_to_frame(kf);
  EXPECT_EQ(e.failures, 0);
  const std::vector<double>&t_err = e.t_err, &r_err = e.r_err;
  const double median = stats::median(t_err);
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

namespace {

double direction_error_deg(const Vec3& a, const Vec3& b) {
  const double c = a.normalized().dot(b.normalized());
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180 / M_PI;
}

/// OpenCV's RANSAC PnP on the same correspondences, as the reference to beat.
std::optional<SE3> opencv_pnp(const std::vector<Vec3>& P, const std::vector<Vec2>& U,
                              const PinholeCamera& K) {
  if (P.size() < 6) return std::nullopt;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (size_t i = 0; i < P.size(); ++i) {
    obj.emplace_back(P[i].x(), P[i].y(), P[i].z());
    img.emplace_back(U[i].x(), U[i].y());
  }
  const cv::Matx33d Kcv(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inl;
  cv::setRNGSeed(1);  // the test's, not the library's
  if (!cv::solvePnPRansac(obj, img, Kcv, cv::noArray(), rvec, tvec, false, 1000, 3.0f, 0.999, inl))
    return std::nullopt;
  if (inl.size() < 12) return std::nullopt;
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  Mat3 R;
  cv::cv2eigen(Rcv, R);
  SE3 T = SE3::Identity();
  T.linear() = R;
  T.translation() = Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return T;
}

// Wide baselines on KITTI: frame i (features + stereo 3D) against frame i + s (features), matched
// without any prediction in windows sized from the "lost" motion uncertainty of the localizer.
// Our RANSAC + Gauss-Newton must fail rarely, never call a wrong pose good, and be at least as
// accurate (to 1 %) as OpenCV's solvePnPRansac on the very same correspondences.
void check_kitti_wide_baselines(const KittiFrames& kf) {
  const auto& kitti = kf.kitti;
  const StereoCamera& cam = kf.cam;
  const auto& frames = kf.frames;
  ASSERT_GE(kitti.T_w_c.size(), 51u);
  const LocalizerConfig lc;
  struct Limits {
    int spacing;
    double max_failure;
  };
  for (const Limits lim : {Limits{1, 0.02}, Limits{3, 0.05}, Limits{5, 0.20}}) {
    int pairs = 0, failures = 0, wrong_good = 0, cv_failures = 0;
    std::vector<double> rot, dir, cv_rot, cv_dir;
    for (int i = 0; i + lim.spacing < 51; ++i) {
      const FrameFeatures& a = frames[i];
      const FrameFeatures& b = frames[i + lim.spacing];
      const auto windows =
          predicted_windows(a.points, SE3::Identity(), lc.unpredicted_sigma, cam.left, lc.windows);
      const auto matches = match_in_windows(windows, a.descriptors, b, lc.match);
      std::vector<Vec3> P;
      std::vector<Vec2> U;
      for (const auto& m : matches) {
        P.push_back(a.points[m.ref].cast<double>());
        U.emplace_back(b.keypoints[m.frame].x, b.keypoints[m.frame].y);
      }
      const SE3 T_gt = kitti.T_w_c[i + lim.spacing].inverse() * kitti.T_w_c[i];
      ++pairs;
      const PnpResult r = solve_pnp(P, U, cam.left);
      const auto cv_T = opencv_pnp(P, U, cam.left);
      cv_failures += !cv_T;
      if (!r.ok) {
        ++failures;
        continue;
      }
      const double r_err = rotation_angle(T_gt.inverse() * r.T_c_p) * 180 / M_PI;
      const double d_err = direction_error_deg(r.T_c_p.translation(), T_gt.translation());
      const bool wrong = r_err > 2 || d_err > 10;
      wrong_good += wrong;
      EXPECT_FALSE(wrong) << "spacing " << lim.spacing << " pair " << i << ": " << r_err
                          << " deg, direction " << d_err << " deg, " << r.inliers << " of "
                          << P.size() << " inliers";
      if (!cv_T) continue;
      rot.push_back(r_err), dir.push_back(d_err);
      cv_rot.push_back(rotation_angle(T_gt.inverse() * *cv_T) * 180 / M_PI);
      cv_dir.push_back(direction_error_deg(cv_T->translation(), T_gt.translation()));
    }
    std::printf(
        "KITTI %d apart: %d pairs, ours fails %.1f %% (%d wrong marked good), OpenCV fails %.1f "
        "%%; "
        "median rotation error %.4f vs %.4f deg, direction %.3f vs %.3f deg (ours vs OpenCV, %zu "
        "pairs)\n",
        lim.spacing, pairs, 100.0 * failures / pairs, wrong_good, 100.0 * cv_failures / pairs,
        stats::median(rot), stats::median(cv_rot), stats::median(dir), stats::median(cv_dir),
        rot.size());
    EXPECT_LE(failures, lim.max_failure * pairs) << "spacing " << lim.spacing;
    EXPECT_EQ(wrong_good, 0) << "spacing " << lim.spacing;
    ASSERT_FALSE(rot.empty());
    // No worse than OpenCV, pair by pair: the median of the differences (ours - OpenCV) at most
    // 10 % of OpenCV's median error (measured, the worst: +4.5 %, direction at 3 apart). Comparing
    // the two medians themselves set noise against noise (at 3 apart their middle values
    // interleave: ours 0.3870 and 0.3874 deg, OpenCV 0.3834 and 0.3886).
    std::vector<double> d_rot, d_dir;
    for (size_t i = 0; i < rot.size(); ++i)
      d_rot.push_back(rot[i] - cv_rot[i]), d_dir.push_back(dir[i] - cv_dir[i]);
    std::printf(
        "  pair by pair, ours - OpenCV: rotation %+.4f deg, direction %+.4f deg (medians)\n",
        stats::median(d_rot), stats::median(d_dir));
    constexpr double kTolerance = 0.10;
    EXPECT_LE(stats::median(d_rot), kTolerance * stats::median(cv_rot))
        << "spacing " << lim.spacing;
    EXPECT_LE(stats::median(d_dir), kTolerance * stats::median(cv_dir))
        << "spacing " << lim.spacing;
  }
}

}  // namespace

TEST(Pnp, KittiWideBaselines) {
  RETRACE_REQUIRE_DATA("kitti-stereo-seq1");
  check_kitti_wide_baselines(kitti_frames(data_dir));
}

// Coarser descriptors (describe_scale 0.5, for appearance change) on a scene that did not
// change: every wide-baseline gate above still holds, and frame to frame, pair by pair, the
// errors grow by little (measured: median +0.06 % of the step, +0.002 deg).
TEST(Pnp, KittiCoarseDescriptorsStayAccurate) {
  RETRACE_REQUIRE_DATA("kitti-stereo-seq1");
  const KittiFrames& coarse = kitti_frames(data_dir, 0.5);
  check_kitti_wide_baselines(coarse);
  const StepErrors c = kitti_frame_to_frame(coarse),
                   f = kitti_frame_to_frame(kitti_frames(data_dir));
  EXPECT_EQ(c.failures, 0);
  ASSERT_EQ(c.t_err.size(), f.t_err.size());
  std::vector<double> dt, dr;
  for (size_t i = 0; i < c.t_err.size(); ++i)
    dt.push_back(c.t_err[i] - f.t_err[i]), dr.push_back(c.r_err[i] - f.r_err[i]);
  std::printf(
      "KITTI frame-to-frame, describe_scale 0.5 against 1, pair by pair: translation error "
      "%+.3f %% of the step, rotation %+.4f deg (medians)\n",
      stats::median(dt), stats::median(dr));
  EXPECT_LE(stats::median(dt), 0.3);
  EXPECT_LE(stats::median(dr), 0.01);
}
