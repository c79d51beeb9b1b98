// Message conversions and parameter mapping of the ROS node (no ROS master needed).
#include "convert.hpp"
#include "engine.hpp"
#include "params.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

using namespace retrace;
using namespace retrace::ros1;

namespace {
sensor_msgs::Image image_msg(const cv::Mat& m, const std::string& encoding) {
  std_msgs::Header h;
  sensor_msgs::Image msg = from_image(m, h);
  msg.encoding = encoding;
  return msg;
}
}  // namespace

TEST(RosConvert, ColourImagesBecomeTheSameGreyAsOpenCv) {
  cv::Mat bgr(4, 6, CV_8UC3);
  cv::randu(bgr, 0, 255);
  cv::Mat expected;
  cv::cvtColor(bgr, expected, cv::COLOR_BGR2GRAY);
  const cv::Mat grey = to_grey(image_msg(bgr, "bgr8"));
  ASSERT_EQ(grey.size(), expected.size());
  EXPECT_EQ(cv::norm(grey, expected, cv::NORM_INF), 0);
  // The same bytes read as rgb8 swap red and blue: a different grey.
  EXPECT_GT(cv::norm(to_grey(image_msg(bgr, "rgb8")), expected, cv::NORM_INF), 0);
}

TEST(RosConvert, RowPaddingIsHonouredAndShortDataRejected) {
  cv::Mat m(3, 5, CV_8UC1);
  cv::randu(m, 0, 255);
  sensor_msgs::Image msg = image_msg(m, "mono8");
  // Re-pack with 3 bytes of padding per row.
  sensor_msgs::Image padded = msg;
  padded.step = 8;
  padded.data.assign(8 * 3, 0);
  for (int r = 0; r < 3; ++r) std::copy_n(m.ptr(r), 5, padded.data.begin() + 8 * r);
  EXPECT_EQ(cv::norm(to_grey(padded), m, cv::NORM_INF), 0);

  std::string why;
  padded.data.resize(20);
  EXPECT_TRUE(to_grey(padded, &why).empty());
  EXPECT_NE(why.find("shorter"), std::string::npos) << why;
  msg.encoding = "yuv422";
  EXPECT_TRUE(to_grey(msg, &why).empty());
  EXPECT_NE(why.find("yuv422"), std::string::npos) << why;
}

TEST(RosConvert, DepthInMillimetresBecomesMetres) {
  cv::Mat mm(2, 2, CV_16UC1, cv::Scalar(1500));
  std_msgs::Header h;
  sensor_msgs::Image msg;
  msg.header = h;
  msg.height = 2, msg.width = 2, msg.step = 4, msg.encoding = "16UC1";
  msg.data.assign(mm.datastart, mm.dataend);
  const cv::Mat d = to_depth(msg);
  ASSERT_EQ(d.type(), CV_32F);
  EXPECT_FLOAT_EQ(d.at<float>(1, 1), 1.5f);
}

TEST(RosConvert, CameraInfoRoundTripAndBaseline) {
  PinholeCamera cam;
  cam.width = 320, cam.height = 240, cam.fx = 230.5, cam.fy = 231, cam.cx = 159.5, cam.cy = 119.5;
  const auto left = to_pinhole(from_pinhole(cam, 0, {}));
  ASSERT_TRUE(left);
  EXPECT_DOUBLE_EQ(left->fx, cam.fx);
  EXPECT_DOUBLE_EQ(left->cy, cam.cy);
  EXPECT_EQ(left->width, 320);
  const auto b = stereo_baseline(from_pinhole(cam, 0.12, {}));
  ASSERT_TRUE(b);
  EXPECT_NEAR(*b, 0.12, 1e-12);
  EXPECT_FALSE(stereo_baseline(from_pinhole(cam, 0, {})));  // a left camera has no baseline
  sensor_msgs::CameraInfo bad = from_pinhole(cam, 0, {});
  bad.P[0] = 0;  // uncalibrated
  EXPECT_FALSE(to_pinhole(bad));
}

TEST(RosConvert, ScanNoReturnsAndOutOfRangeBecomeZero) {
  LaserGeometry g;
  g.count = 4;
  g.range_min = 0.1, g.range_max = 10;
  LaserScan s;
  s.ranges = {0.f, 2.5f, 9.f, 0.f};
  sensor_msgs::LaserScan msg = from_scan(s, g, {});
  EXPECT_TRUE(std::isinf(msg.ranges[0]));  // ROS: inf = no return
  msg.ranges[2] = 12.f;                    // beyond range_max
  msg.ranges[3] = std::nanf("");
  const LaserScan back = to_scan(msg);
  EXPECT_EQ(back.ranges, (std::vector<float>{0.f, 2.5f, 0.f, 0.f}));
  const auto geometry = to_laser_geometry(msg);
  ASSERT_TRUE(geometry);
  EXPECT_EQ(geometry->count, 4);
  EXPECT_NEAR(geometry->angle_increment, g.angle_increment, 1e-7);
  msg.ranges.clear();
  EXPECT_FALSE(to_laser_geometry(msg));
}

TEST(RosConvert, PlanarPoseRoundTripKeepsYawAcrossPi) {
  for (double yaw : {0.0, 1.0, 3.1, -3.1, M_PI}) {
    const Pose2 p{1.5, -2.0, yaw};
    const Pose2 q = to_pose2(to_pose(p));
    EXPECT_DOUBLE_EQ(q.x, 1.5);
    EXPECT_NEAR(std::remainder(q.yaw - yaw, 2 * M_PI), 0, 1e-12) << yaw;
    const SE3 T = to_se3(to_transform(p.to_se3()));
    EXPECT_TRUE(T.isApprox(p.to_se3(), 1e-12));
  }
}

namespace {
struct Sub {
  double gain = 1;
  template <class V>
  void visit(V& v) {
    v("gain", gain);
  }
};
struct Params {
  NodeSettings node;
  Sub repeat;
  template <class V>
  void visit(V& v) {
    node.visit(v);
    v.section("repeat", repeat);
  }
};
}  // namespace

TEST(RosParams, NestedKeysLoadAndUnknownOnesAreNamed) {
  Params p;
  load_params(YAML::Load("{scan_timeout_s: 0.3, repeat: {gain: 2.5}}"), p, "~");
  EXPECT_DOUBLE_EQ(p.node.scan_timeout_s, 0.3);
  EXPECT_DOUBLE_EQ(p.repeat.gain, 2.5);
  EXPECT_EQ(p.node.base_frame, "base_link");  // untouched default
  try {
    load_params(YAML::Load("{repeat: {gain: 1, gian: 2}, odom_frame: odom}"), p, "~");
    FAIL() << "unknown key accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("~repeat/gian"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_params(YAML::Load("{scan_timeout_s: soon}"), p, "~"), InputError);
}

TEST(RosParams, ValuesOutOfRangeAreRefusedNamingTheParameter) {
  const std::pair<const char*, const char*> cases[] = {
      {"{scan_timeout_s: -1}", "'scan_timeout_s' must be in [0.001, 1000], not -1"},
      {"{watchdog_rate_hz: 0}", "'watchdog_rate_hz' must be in [1, 10000], not 0"},
      {"{max_linear: .nan}", "'max_linear' must be finite"},
      {"{repeat: {planner: {max_accel: -1}}}", "'repeat.planner.max_accel' must be in"},
      {"{teach: {keyframe_distance: 0}}", "'teach.keyframe_distance' must be > 0"},
  };
  for (const auto& item : cases) {
    try {
      Engine e(YAML::Load(item.first), "~");
      ADD_FAILURE() << item.first << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(item.second), std::string::npos)
          << item.first << " -> " << e.what();
    }
  }
}
