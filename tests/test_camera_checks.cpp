// image_structure: what is left of an image once pixel noise is averaged away. A covered, unlit
// or blinded camera shows nothing; real scenes show something, even at a fifth of their light.
#include "retrace/repeat/controller.hpp"
#include "retrace/sensors/camera_checks.hpp"
#include "test_data.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <gtest/gtest.h>
#include <algorithm>
#include <limits>

using namespace retrace;

namespace {

/// A camera that sees nothing: `level` grey plus per-pixel noise of `sigma` (a high gain).
cv::Mat nothing(cv::Size size, double level, double sigma, uint64_t seed) {
  cv::Mat noise(size, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, level, sigma);
  cv::Mat grey;
  noise.convertTo(grey, CV_8U);  // saturates at 0 and 255
  return grey;
}

const double kFloor = RepeatConfig{}.blank_image_structure;

}  // namespace

TEST(CameraChecks, CoveredDarkAndBlindedCamerasShowNothing) {
  EXPECT_EQ(image_structure(cv::Mat()), 0);
  for (const cv::Size size : {cv::Size(320, 240), cv::Size(640, 480), cv::Size(1241, 376)}) {
    // A lens cap at gain 1 and at a gain of 16 (noise of 8 grey levels per pixel).
    EXPECT_LT(image_structure(nothing(size, 4, 2, 1)), 0.5 * kFloor) << size;
    EXPECT_LT(image_structure(nothing(size, 12, 8, 2)), kFloor) << size;
    // The sun straight into the lens: saturated white.
    EXPECT_LT(image_structure(nothing(size, 250, 6, 3)), 0.5 * kFloor) << size;
  }
  // One bright thing in the dark is something: a lamp, a lit door.
  cv::Mat lamp = nothing({320, 240}, 4, 2, 4);
  lamp(cv::Rect(150, 100, 40, 40)).setTo(200);
  EXPECT_GT(image_structure(lamp), 5 * kFloor);
}

// On every real image of the shared data (outdoor seasons, a car's camera, an indoor corridor)
// the structure is several times the floor, and the same images at a fifth of their light with
// no exposure to make up for it stay above it: a real view, however unfamiliar or dim, is never
// taken for a blank camera.
TEST(CameraChecks, RealImagesShowSomethingEvenAtAFifthOfTheirLight) {
  RETRACE_REQUIRE_DATA("");
  std::vector<std::filesystem::path> files;
  for (const char* sub : {"grief-seasons", "kitti-stereo-seq1/image_l", "rtabmap-loops"}) {
    if (!std::filesystem::exists(data_dir / sub)) continue;
    for (const auto& e : std::filesystem::recursive_directory_iterator(data_dir / sub)) {
      const auto ext = e.path().extension();
      if (ext == ".png" || ext == ".jpg") files.push_back(e.path());
    }
  }
  if (files.empty()) GTEST_SKIP() << "no real images under " << data_dir;
  double lowest = 1e9, lowest_dim = 1e9;
  std::string where;
  for (const auto& f : files) {
    const cv::Mat grey = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(grey.empty()) << f;
    const double s = image_structure(grey);
    if (s < lowest) lowest = s, where = f.string();
    cv::Mat dim;
    grey.convertTo(dim, CV_8U, 0.2);
    lowest_dim = std::min(lowest_dim, image_structure(dim));
  }
  std::printf("%zu real images: structure at least %.1f (%s), %.1f at a fifth of the light\n",
              files.size(), lowest, where.c_str(), lowest_dim);
  EXPECT_GT(lowest, 5 * kFloor) << where;
  EXPECT_GT(lowest_dim, kFloor);
}

// What the laser sees within the camera's view: a wall close in front fills it, one beside the
// robot or far ahead does not, and an open room (no returns) is not near.
TEST(CameraChecks, ASurfaceCloseInFrontIsNearInTheCamerasViewOneBesideIsNot) {
  const LaserGeometry laser;  // 361 beams over 180 degrees, 0.22 m ahead of the base
  SE3 T_r_c = SE3::Identity();
  T_r_c.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // camera z forward = robot x
  T_r_c.translation() = Vec3(0.2, 0.06, 0.6);
  PinholeCamera K;
  K.width = 320, K.height = 240, K.fx = K.fy = 230, K.cx = 160, K.cy = 120;
  // A wall across the way x metres ahead of the base: each beam's range to it.
  auto wall_ahead = [&](double x) {
    LaserScan s;
    for (int i = 0; i < laser.count; ++i) {
      const double a = laser.angle_min + i * laser.angle_increment;
      const double along = x - laser.T_robot_laser.x;
      s.ranges.push_back(std::cos(a) > 1e-3 ? static_cast<float>(along / std::cos(a))
                                            : std::numeric_limits<float>::infinity());
    }
    return s;
  };
  EXPECT_EQ(near_fraction_in_view(wall_ahead(1.0), laser, T_r_c, K, 1.5), 1.0);
  EXPECT_EQ(near_fraction_in_view(wall_ahead(4.0), laser, T_r_c, K, 1.5), 0.0);
  LaserScan open;
  open.ranges.assign(static_cast<size_t>(laser.count), std::numeric_limits<float>::infinity());
  EXPECT_EQ(near_fraction_in_view(open, laser, T_r_c, K, 1.5), 0.0);
  // A wall 0.3 m to the left, along the robot: it fills the left third of the view, not the view.
  LaserScan side;
  for (int i = 0; i < laser.count; ++i) {
    const double a = laser.angle_min + i * laser.angle_increment;
    side.ranges.push_back(std::sin(a) > 1e-3 ? static_cast<float>(0.3 / std::sin(a))
                                             : std::numeric_limits<float>::infinity());
  }
  const double beside = near_fraction_in_view(side, laser, T_r_c, K, 1.5);
  EXPECT_GT(beside, 0.2);
  EXPECT_LT(beside, 0.45);
  // A scan of another beam count says nothing.
  LaserScan short_scan;
  short_scan.ranges.assign(10, 0.5f);
  EXPECT_EQ(near_fraction_in_view(short_scan, laser, T_r_c, K, 1.5), 0.0);
}
