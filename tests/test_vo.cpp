// Stereo visual odometry on real driving data (KITTI) against ground truth.
#include "retrace/vo/stereo_odometry.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

using namespace retrace;

TEST(StereoVo, KittiDriftBelowTwoPercent) {
  RETRACE_REQUIRE_DATA("kitti-stereo-seq1");
  const auto kitti = test::load_kitti(data_dir);
  ASSERT_GE(kitti.T_w_c.size(), 51u);
  StereoCamera cam;
  cam.left.width = 1226, cam.left.height = 370;
  cam.left.fx = kitti.fx, cam.left.fy = kitti.fy, cam.left.cx = kitti.cx, cam.left.cy = kitti.cy;
  cam.baseline = kitti.baseline;
  StereoOdometry vo(cam);
  VoStep last;
  double distance = 0;
  for (int i = 0; i < 51; ++i) {
    last = vo.add(kitti.left(i), kitti.right(i));
    EXPECT_TRUE(last.tracked) << "frame " << i;
    if (i > 0) distance += (kitti.T_w_c[i].translation() - kitti.T_w_c[i - 1].translation()).norm();
  }
  const SE3 T_gt = kitti.T_w_c[0].inverse() * kitti.T_w_c[50];
  const SE3 err = T_gt.inverse() * last.T_c0_c;
  const double drift = 100 * (last.T_c0_c.translation() - T_gt.translation()).norm() / distance;
  std::printf("KITTI stereo VO over %.1f m: end-point drift %.2f %%, rotation %.2f deg\n", distance,
              drift, rotation_angle(err) * 180 / M_PI);
  EXPECT_EQ(vo.failures(), 0);
  EXPECT_LT(drift, 2.0);
  EXPECT_LT(rotation_angle(err) * 180 / M_PI, 1.5);
}
