// Stereo visual odometry on real driving data (KITTI) against ground truth, and the KITTI
// relative error metric it is judged by.
#include "retrace/common/stats.hpp"
#include "retrace/vo/relative_error.hpp"
#include "retrace/vo/stereo_odometry.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>

using namespace retrace;

namespace {

struct VoRun {
  std::vector<SE3> ground_truth, estimate;  ///< T_c0_ci of every frame
  std::vector<double> ms;                   ///< per-frame time (feature extraction to pose)
  std::vector<bool> tracked;
  int failures = 0;
};

/// Our stereo VO over all 51 frames of kitti-stereo-seq1 (run once, shared by the tests).
const VoRun& kitti_vo(const std::filesystem::path& dir) {
  static const VoRun run = [&] {
    VoRun r;
    const auto kitti = test::load_kitti(dir);
    StereoCamera cam;
    cam.left.width = 1226, cam.left.height = 370;
    cam.left.fx = kitti.fx, cam.left.fy = kitti.fy, cam.left.cx = kitti.cx, cam.left.cy = kitti.cy;
    cam.baseline = kitti.baseline;
    StereoOdometry vo(cam);
    const size_t n = std::min<size_t>(51, kitti.T_w_c.size());
    for (size_t i = 0; i < n; ++i) {
      const cv::Mat l = kitti.left(static_cast<int>(i)), rr = kitti.right(static_cast<int>(i));
      const auto t0 = std::chrono::steady_clock::now();
      const VoStep s = vo.add(l, rr);
      r.ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      r.estimate.push_back(s.T_c0_c);
      r.tracked.push_back(s.tracked);
      r.ground_truth.push_back(kitti.T_w_c[0].inverse() * kitti.T_w_c[i]);
    }
    r.failures = vo.failures();
    return r;
  }();
  return run;
}

}  // namespace

TEST(StereoVo, KittiDriftBelowTwoPercent) {
  RETRACE_REQUIRE_DATA("kitti-stereo-seq1");
  const VoRun& r = kitti_vo(data_dir);
  ASSERT_EQ(r.estimate.size(), 51u);
  double distance = 0;
  for (size_t i = 0; i < r.estimate.size(); ++i) {
    EXPECT_TRUE(r.tracked[i]) << "frame " << i;
    if (i > 0)
      distance += (r.ground_truth[i].translation() - r.ground_truth[i - 1].translation()).norm();
  }
  const SE3& T_gt = r.ground_truth.back();
  const SE3 err = T_gt.inverse() * r.estimate.back();
  const double drift =
      100 * (r.estimate.back().translation() - T_gt.translation()).norm() / distance;
  std::printf("KITTI stereo VO over %.1f m: end-point drift %.2f %%, rotation %.2f deg\n", distance,
              drift, rotation_angle(err) * 180 / M_PI);
  EXPECT_EQ(r.failures, 0);
  EXPECT_LT(drift, 2.0);
  EXPECT_LT(rotation_angle(err) * 180 / M_PI, 1.5);
}

/// The first frame from which the ground truth resolves rotation: before it, every step of the
/// ground truth turns by the same rotation (to 0.001 deg), an interpolation that does not follow
/// the car's real motion (kitti-stereo-seq1: steps 1 to 11).
size_t first_resolved_frame(const std::vector<SE3>& gt) {
  size_t i = 2;
  while (i < gt.size()) {
    const SE3 a = gt[i - 2].inverse() * gt[i - 1], b = gt[i - 1].inverse() * gt[i];
    if (rotation_angle(SE3(a.linear().transpose() * b.linear())) * 180 / M_PI > 1e-3) break;
    ++i;
  }
  return i - 1;
}

// The KITTI benchmark's relative error (devkit method) on segments that fit the ~60 m sequence:
// 5, 10, 20 and 40 m (the benchmark's own 100-800 m do not), from every start frame. Reported
// over all frames and, for the targets, from the first frame whose ground truth resolves the
// rotation (see first_resolved_frame).
TEST(StereoVo, KittiRelativeErrorWithinBenchmarkTargets) {
  RETRACE_REQUIRE_DATA("kitti-stereo-seq1");
  const VoRun& r = kitti_vo(data_dir);
  ASSERT_EQ(r.estimate.size(), 51u);
  const std::vector<double> lengths{5.0, 10.0, 20.0, 40.0};
  const auto print = [](const char* what, const RelativeError& e) {
    for (const auto& l : e.per_length)
      std::printf("  %4.0f m: %3d segments, translation %.3f %%, rotation %.4f deg/m\n", l.length_m,
                  l.segments, l.translation_percent, l.rotation_deg_per_m);
    std::printf("KITTI relative error, %s: %d segments, translation %.3f %%, rotation %.4f deg/m\n",
                what, e.segments, e.translation_percent, e.rotation_deg_per_m);
  };
  const RelativeError all = kitti_relative_error(r.ground_truth, r.estimate, lengths, 1);
  print("all frames", all);
  const size_t first = first_resolved_frame(r.ground_truth);
  std::printf("ground truth turns by the same rotation every step up to frame %zu\n", first);
  EXPECT_GE(first, 1u);
  EXPECT_LE(first, 12u);  // the data's interpolated stretch, no more
  const std::vector<SE3> gt(r.ground_truth.begin() + first, r.ground_truth.end());
  const std::vector<SE3> est(r.estimate.begin() + first, r.estimate.end());
  const RelativeError e = kitti_relative_error(gt, est, lengths, 1);
  print(("frames " + std::to_string(first) + "-50").c_str(), e);
  // The first frame only initialises (no PnP), so its time is left out of the per-frame figure.
  const std::vector<double> ms(r.ms.begin() + 1, r.ms.end());
  std::printf("per frame %.1f ms median, %.1f ms max (1226x370 stereo)\n", stats::median(ms),
              *std::max_element(ms.begin(), ms.end()));
  ASSERT_EQ(e.per_length.size(), 4u);  // every length has segments
  EXPECT_GT(e.segments, 60);
  EXPECT_LE(e.translation_percent, 2.0);
  EXPECT_LE(e.rotation_deg_per_m, 0.01);
  // Over all frames the interpolated ground truth dominates the rotation figure; a bound that
  // catches regressions of the estimate there too.
  EXPECT_LE(all.translation_percent, 2.0);
  EXPECT_LE(all.rotation_deg_per_m, 0.025);
}

// The metric itself on trajectories with a known error.
TEST(RelativeError, KnownScaleAndHeadingErrors) {
  // 101 frames 1 m apart along a straight line, and an estimate 1 % too long.
  std::vector<SE3> gt, longer, turning;
  for (int i = 0; i <= 100; ++i) {
    SE3 T = SE3::Identity();
    T.translation() = Vec3(0, 0, i);
    gt.push_back(T);
    T.translation() *= 1.01;
    longer.push_back(T);
  }
  const RelativeError s = kitti_relative_error(gt, longer, {10, 50}, 1);
  ASSERT_EQ(s.per_length.size(), 2u);
  // Segment of L m ends at the first frame beyond L: L + 1 frames of 1 m, so |t(E)| = 0.01 (L + 1).
  EXPECT_NEAR(s.per_length[0].translation_percent, 1.0 * 11 / 10, 1e-9);
  EXPECT_NEAR(s.per_length[1].translation_percent, 1.0 * 51 / 50, 1e-9);
  EXPECT_EQ(s.per_length[0].segments, 100 - 10);
  EXPECT_EQ(s.per_length[1].segments, 100 - 50);
  EXPECT_NEAR(s.rotation_deg_per_m, 0, 1e-9);
  EXPECT_EQ(s.segments, 140);
  // An estimate that turns 0.02 deg about the camera's y axis per frame, in place (only the
  // rotation is wrong): angle(E) over a segment of L + 1 steps is 0.02 (L + 1) deg.
  for (int i = 0; i <= 100; ++i) {
    SE3 T = gt[i];
    T.linear() = Eigen::AngleAxisd(0.02 * i * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
    turning.push_back(T);
  }
  const RelativeError t = kitti_relative_error(gt, turning, {10}, 5);
  ASSERT_EQ(t.per_length.size(), 1u);
  EXPECT_NEAR(t.rotation_deg_per_m, 0.02 * 11 / 10, 1e-9);
  EXPECT_EQ(t.segments, 18);  // start frames 0, 5, ..., 85 have a frame beyond +10 m
  // Lengths longer than the trajectory give no segment and are left out.
  EXPECT_TRUE(kitti_relative_error(gt, gt, {500}).per_length.empty());
  EXPECT_THROW(kitti_relative_error(gt, longer, {10}, 0), std::invalid_argument);
}
