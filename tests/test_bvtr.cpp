// The BVTR baseline (src/baselines/bvtr): its image comparison on real images (GRIEF seasons),
// its drive-to-pose law and its odometry goal chain in a tiny kinematic simulation.
#include "baselines/bvtr/bvtr.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>

namespace retrace {
namespace {

/// The image with its content moved `dx` pixels to the right (the uncovered side replicated).
cv::Mat shifted(const cv::Mat& img, int dx) {
  cv::Mat out;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, 0);
  cv::warpAffine(img, out, M, img.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  return out;
}

TEST(Bvtr, PreparedImageIsSmallPatchNormalised) {
  cv::Mat img(240, 320, CV_8U);
  cv::randu(img, 0, 255);
  const cv::Mat p = bvtr::prepare_image(img);
  EXPECT_EQ(p.cols, 115);
  EXPECT_EQ(p.rows, 44);
  EXPECT_EQ(p.type(), CV_32F);
  double lo, hi;
  cv::minMaxLoc(p, &lo, &hi);
  EXPECT_GE(lo, -1.0);
  EXPECT_LE(hi, 1.0);
  EXPECT_LT(hi - lo, 2.0 + 1e-9);
  EXPECT_GT(hi - lo, 1.0);  // textured: the values spread
  // A uniform image carries nothing: all zero.
  const cv::Mat flat = bvtr::prepare_image(cv::Mat(240, 320, CV_8U, cv::Scalar(90)));
  EXPECT_EQ(cv::countNonZero(flat), 0);
}

TEST(Bvtr, ComparisonRecoversKnownShiftOnRealImages) {
  RETRACE_REQUIRE_DATA("grief-seasons/season_00");
  const bvtr::BvtrConfig cfg;
  int checked = 0;
  for (int i : {0, 20, 40, 60, 80, 100}) {
    const cv::Mat full = test::grief_image(data_dir, i);
    ASSERT_FALSE(full.empty()) << i;
    const cv::Mat teach = bvtr::prepare_image(full, cfg);
    for (int dx : {-20, -5, 0, 7, 25}) {
      const bvtr::ShiftMatch m =
          bvtr::compare_images(bvtr::prepare_image(shifted(full, dx)), teach);
      const double expected = dx * static_cast<double>(cfg.image_width) / full.cols;
      EXPECT_LE(std::abs(m.shift_px - expected), 1.0)
          << "image " << i << " shifted " << dx << " px: found " << m.shift_px << ", expected "
          << expected;
      EXPECT_GT(m.correlation, 0.5) << "image " << i << " shifted " << dx;
      // Content to the right: the camera is turned left (positive heading).
      if (dx >= 25) {
        EXPECT_GT(bvtr::shift_to_heading(m.shift_px, 1.0, teach.cols), 0);
      }
      if (dx <= -20) {
        EXPECT_LT(bvtr::shift_to_heading(m.shift_px, 1.0, teach.cols), 0);
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 30);
  // The identical image matches perfectly at zero shift.
  const cv::Mat a = bvtr::prepare_image(test::grief_image(data_dir, 50));
  const bvtr::ShiftMatch self = bvtr::compare_images(a, a);
  EXPECT_EQ(self.shift_px, 0);
  EXPECT_NEAR(self.correlation, 1.0, 1e-4);
}

TEST(Bvtr, ShiftAcrossSeasonsAgainstGroundTruth) {
  RETRACE_REQUIRE_DATA("grief-seasons");
  std::ifstream f(data_dir / "season_01" / "displacements.txt");
  ASSERT_TRUE(f.good());
  std::vector<double> dx;
  double x, y;
  while (f >> x >> y) dx.push_back(x);
  ASSERT_EQ(dx.size(), 101u);
  const bvtr::BvtrConfig cfg;
  int within = 0, within_flipped = 0, n = 0;
  for (int i = 0; i < static_cast<int>(dx.size()); ++i) {
    const cv::Mat teach_full = test::grief_image(data_dir / "season_00", i);
    const cv::Mat query_full = test::grief_image(data_dir / "season_01", i);
    ASSERT_FALSE(teach_full.empty() || query_full.empty()) << i;
    const bvtr::ShiftMatch m = bvtr::compare_images(bvtr::prepare_image(query_full, cfg),
                                                    bvtr::prepare_image(teach_full, cfg));
    // Back to full-resolution pixels: the shift of season_01's content against season_00's.
    const double est = m.shift_px * static_cast<double>(teach_full.cols) / cfg.image_width;
    within += std::abs(est - dx[i]) <= 10;
    within_flipped += std::abs(-est - dx[i]) <= 10;
    ++n;
  }
  const double rate = static_cast<double>(within) / n;
  std::printf(
      "BVTR comparison, GRIEF season_00 vs season_01: %d of %d pairs (%.1f %%) within 10 px "
      "(with the opposite sign: %d)\n",
      within, n, 100 * rate, within_flipped);
  RecordProperty("within_10px_percent", static_cast<int>(std::lround(100 * rate)));
  // displacements.txt: dx = x in season_01 - x in season_00, our shift's sign.
  EXPECT_GT(within, within_flipped);
  EXPECT_GE(rate, 0.20);
}

/// Unicycle integration of one command.
Pose2 drive(const Pose2& p, const bvtr::Command& c, double dt) {
  Pose2 q = p;
  q.x += c.v * std::cos(p.yaw) * dt;
  q.y += c.v * std::sin(p.yaw) * dt;
  q.yaw = wrap_angle(p.yaw + c.w * dt);
  return q;
}

TEST(Bvtr, DriveToPoseReachesGoalPose) {
  const bvtr::BvtrConfig cfg;
  const Pose2 goal{2.0, 1.0, 0.5};
  const std::vector<Pose2> starts{{0, 0, 0}, {0, 2, -1.0}, {3.5, 0.2, 2.0}, {1.0, 1.2, 0.4}};
  for (const Pose2& start : starts) {
    Pose2 p = start;
    double max_v = 0, max_w = 0;
    for (int k = 0; k < 1200; ++k) {  // 60 s at 20 Hz
      const bvtr::Command c = bvtr::drive_to_pose(p, goal, true, cfg);
      max_v = std::max(max_v, std::abs(c.v));
      max_w = std::max(max_w, std::abs(c.w));
      p = drive(p, c, 0.05);
    }
    EXPECT_LT(std::hypot(p.x - goal.x, p.y - goal.y), cfg.turn_radius_m)
        << "from " << start.x << ", " << start.y;
    EXPECT_LT(std::abs(wrap_angle(p.yaw - goal.yaw)), 3 * M_PI / 180)
        << "from " << start.x << ", " << start.y;
    EXPECT_LE(max_v, cfg.max_v + 1e-9);
    EXPECT_LE(max_w, cfg.max_w + 1e-9);
  }
  // Driving through a goal ahead: within the speed limits, turning towards it.
  const bvtr::Command c = bvtr::drive_to_pose({0, 0, 0}, {1.0, 0.3, 0.0}, false, cfg);
  EXPECT_GE(c.v, cfg.min_v);
  EXPECT_LE(c.v, cfg.max_v);
  EXPECT_GT(c.w, 0);
}

TEST(Bvtr, TeachSpacingAndOdometryGoalChain) {
  // Teach an L-shaped route (2 m straight, a quarter turn of radius 1 m, 1.5 m straight).
  bvtr::Teacher teacher;
  const cv::Mat img(240, 320, CV_8U, cv::Scalar(100));
  std::vector<Pose2> route;
  for (double s = 0; s <= 2.0; s += 0.01) route.push_back({s, 0, 0});
  for (double a = 0; a <= M_PI / 2; a += 0.01)
    route.push_back({2.0 + std::sin(a), 1.0 - std::cos(a), a});
  for (double s = 0; s <= 1.5; s += 0.01) route.push_back({3.0, 1.0 + s, M_PI / 2});
  for (const Pose2& p : route)
    if (teacher.wants_keyframe(p)) teacher.add(img, p);
  teacher.add_final(img, route.back());
  const auto& kf = teacher.keyframes();
  ASSERT_GT(kf.size(), 20u);
  for (size_t i = 1; i + 1 < kf.size(); ++i) {
    const double d = std::hypot(kf[i].pose.x - kf[i - 1].pose.x, kf[i].pose.y - kf[i - 1].pose.y);
    EXPECT_NEAR(d, 0.2, 0.02) << i;  // the turn is gentle: spacing decides, not the angle
  }

  // Repeat from a start offset by 0.1 m sideways: without images, the goals are the teach poses
  // chained by odometry from where the robot starts, so it ends as far from the taught end.
  bvtr::Repeater rep(teacher.finish(), 1.5);
  Pose2 p{0, 0.1, 0};
  bvtr::StepInfo info;
  int k = 0;
  for (; k < 2000 && !info.finished; ++k) p = drive(p, rep.step(cv::Mat(), p, &info), 0.05);
  ASSERT_TRUE(info.finished) << "stopped at goal " << info.goal_index;
  EXPECT_NEAR(p.x, 3.0, 0.15);
  EXPECT_NEAR(p.y, 2.6, 0.15);
  EXPECT_LT(k * 0.05, 40.0);  // about 6.1 m at 0.2-0.35 m/s
}

}  // namespace
}  // namespace retrace
