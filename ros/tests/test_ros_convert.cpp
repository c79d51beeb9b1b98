// Message conversions and parameter mapping of the ROS node (no ROS master needed).
#include "convert.hpp"
#include "engine.hpp"
#include "params.hpp"
#include "retrace/config/yaml.hpp"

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

TEST(RosConvert, ScanBeamsFollowRep117AndTheLibrarysMeaning) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  LaserGeometry g;
  g.count = 10;
  g.range_min = 0.1, g.range_max = 10;
  LaserScan s;
  s.ranges = {0.f, 2.5f, 9.f, 0.f, 3.f, -kInf, std::nanf(""), 1.f, 1.f, 1.f};
  sensor_msgs::LaserScan msg = from_scan(s, g, {});
  EXPECT_EQ(msg.ranges[0], kInf);  // no return goes out as REP 117's +inf
  EXPECT_EQ(msg.ranges[5], -kInf);
  EXPECT_TRUE(std::isnan(msg.ranges[6]));
  const LaserScan same = to_scan(msg);
  for (size_t i = 0; i < s.ranges.size(); ++i)
    EXPECT_TRUE(same.ranges[i] == s.ranges[i] || (std::isnan(same.ranges[i]) && i == 6)) << i;
  // Each kind of beam: return, no return (+inf, beyond range_max), too close (-inf), invalid.
  msg.ranges = {kInf, 2.5f, 12.f, std::nanf(""), -kInf, 0.05f, 0.f, -1.f, 10.f, 0.1f};
  const LaserScan back = to_scan(msg);
  EXPECT_EQ(back.ranges[0], 0.f);           // +inf: no return within range_max, free along the beam
  EXPECT_EQ(back.ranges[1], 2.5f);          // a return
  EXPECT_EQ(back.ranges[2], 0.f);           // beyond range_max: no return
  EXPECT_TRUE(std::isnan(back.ranges[3]));  // NaN: unknown, never free
  EXPECT_EQ(back.ranges[4], -kInf);         // too close to measure: the library's obstacle
  EXPECT_TRUE(std::isnan(back.ranges[5]));  // below range_min: invalid
  EXPECT_TRUE(std::isnan(back.ranges[6]));  // zero is no distance
  EXPECT_TRUE(std::isnan(back.ranges[7]));
  EXPECT_EQ(back.ranges[8], 10.f);  // range_max and range_min themselves are returns
  EXPECT_EQ(back.ranges[9], 0.1f);
  // With range_min 0, a 0.0 beam is still invalid: neither an obstacle at the laser nor free.
  msg.range_min = 0;
  EXPECT_TRUE(std::isnan(to_scan(msg).ranges[6]));
  const auto geometry = to_laser_geometry(msg);
  ASSERT_TRUE(geometry);
  EXPECT_EQ(geometry->count, 10);
  EXPECT_NEAR(geometry->angle_increment, g.angle_increment, 1e-7);
  msg.ranges.clear();
  EXPECT_FALSE(to_laser_geometry(msg));
}

TEST(RosConvert, ScansWithSenselessLimitsOrTooFewValidBeamsAreRefused) {
  LaserGeometry g;
  g.count = 100;
  LaserScan s;
  s.ranges.assign(100, 2.0f);
  const sensor_msgs::LaserScan good = from_scan(s, g, {});
  EXPECT_EQ(scan_problem(good, 0.1), "");
  auto broken = [&](auto change) {
    sensor_msgs::LaserScan m = good;
    change(m);
    return scan_problem(m, 0.1);
  };
  EXPECT_NE(broken([](auto& m) { std::swap(m.range_min, m.range_max); }).find("range_min"),
            std::string::npos);
  EXPECT_NE(broken([](auto& m) { m.range_max = m.range_min; }), "");
  EXPECT_NE(broken([](auto& m) { m.range_max = std::nanf(""); }), "");
  EXPECT_NE(broken([](auto& m) { m.range_max = -10; }), "");
  EXPECT_NE(broken([](auto& m) { m.angle_increment = 0; }), "");
  EXPECT_NE(broken([](auto& m) { m.angle_min = std::numeric_limits<float>::infinity(); }), "");
  EXPECT_NE(broken([](auto& m) { m.ranges.clear(); }), "");
  const std::string all_nan =
      broken([](auto& m) { std::fill(m.ranges.begin(), m.ranges.end(), std::nanf("")); });
  EXPECT_NE(all_nan.find("0 of 100 beams valid"), std::string::npos) << all_nan;
  // 9 valid beams of 100 are too few at 10 %, 10 are enough.
  EXPECT_NE(broken([](auto& m) { std::fill(m.ranges.begin() + 9, m.ranges.end(), std::nanf("")); }),
            "");
  EXPECT_EQ(
      broken([](auto& m) { std::fill(m.ranges.begin() + 10, m.ranges.end(), std::nanf("")); }), "");
  // Geometry alone (a scan of only no-returns is still a scan).
  EXPECT_EQ(scan_geometry_problem(good), "");
  // Measurements are valid: returns, no returns (+inf, beyond range_max), too close (-inf).
  auto all = [&](float r) {
    return broken([r](auto& m) { std::fill(m.ranges.begin(), m.ranges.end(), r); });
  };
  EXPECT_EQ(all(std::numeric_limits<float>::infinity()), "");
  EXPECT_EQ(all(-std::numeric_limits<float>::infinity()), "");
  EXPECT_EQ(all(good.range_max + 5), "");
  // Zeros and ranges below range_min are not, whatever range_min is.
  EXPECT_NE(all(good.range_min / 2).find("0 of 100 beams valid"), std::string::npos);
  const std::string zeros =
      broken([](auto& m) { m.range_min = 0, std::fill(m.ranges.begin(), m.ranges.end(), 0.f); });
  EXPECT_NE(zeros.find("0 of 100 beams valid"), std::string::npos) << zeros;
}

TEST(RosConvert, AScanWhoseGeometryChangedDuringTheRepeatIsNamed) {
  const LaserGeometry start;
  EXPECT_EQ(scan_geometry_change(start, start), "");
  auto changed = [&](auto change) {
    LaserGeometry g = start;
    change(g);
    return scan_geometry_change(start, g);
  };
  // Within float noise: the same laser.
  EXPECT_EQ(changed([](auto& g) { g.angle_min += 5e-7, g.range_max -= 5e-5; }), "");
  // A lowered range_max would turn returns into free space; a moved angle rotates obstacles.
  EXPECT_NE(changed([](auto& g) { g.range_max = 5; }).find("range_max"), std::string::npos);
  EXPECT_NE(changed([](auto& g) { g.range_min += 0.01; }).find("range_min"), std::string::npos);
  EXPECT_NE(changed([](auto& g) { g.angle_min += 1e-3; }).find("angle_min"), std::string::npos);
  EXPECT_NE(changed([](auto& g) { g.angle_increment *= 1.001; }).find("angle_increment"),
            std::string::npos);
  EXPECT_NE(changed([](auto& g) { g.count += 1; }).find("beam count"), std::string::npos);
  EXPECT_NE(changed([](auto& g) { g.range_max = NAN; }), "");
}

namespace {
SE3 laser_mount(double roll, double pitch, double yaw) {
  SE3 T = SE3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
                Eigen::AngleAxisd(roll, Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = Vec3(0.2, -0.1, 0.3);
  return T;
}

/// Where the planar reading (the library's: T_robot_laser, then beams counter-clockwise from
/// angle_min) puts each beam of `msg` in the base, and where the 3D mount really puts it.
std::vector<std::pair<Vec2, Vec2>> read_and_true(const sensor_msgs::LaserScan& msg, const SE3& T,
                                                 const PlanarLaser& mount) {
  const auto received = to_laser_geometry(msg);
  LaserGeometry g = mount.upside_down ? mirrored(*received) : *received;
  g.T_robot_laser = mount.pose;
  const LaserScan s = to_scan(msg, mount.upside_down);
  std::vector<std::pair<Vec2, Vec2>> out;
  for (size_t i = 0; i < msg.ranges.size(); ++i) {
    const double a = msg.angle_min + msg.angle_increment * static_cast<double>(i);
    const double r = msg.ranges[i];
    const Vec3 truth = T * Vec3(r * std::cos(a), r * std::sin(a), 0);
    // The same beam in the converted scan: ranges are distinct.
    const auto j = std::find(s.ranges.begin(), s.ranges.end(), msg.ranges[i]) - s.ranges.begin();
    const double b = g.angle_min + g.angle_increment * static_cast<double>(j);
    const Vec3 read = g.T_robot_laser.to_se3() * Vec3(r * std::cos(b), r * std::sin(b), 0);
    out.emplace_back(read.head<2>(), truth.head<2>());
  }
  return out;
}
}  // namespace

TEST(RosConvert, AnUpsideDownLaserIsReadMirroredWhereItsBeamsReallyPoint) {
  LaserGeometry g;
  g.count = 9;
  g.angle_min = -1.2, g.angle_increment = 0.25;
  LaserScan s;
  for (int i = 0; i < g.count; ++i) s.ranges.push_back(1.0f + 0.37f * static_cast<float>(i));
  const sensor_msgs::LaserScan ccw = from_scan(s, g, {});
  sensor_msgs::LaserScan cw = ccw;  // the same laser reporting clockwise
  cw.angle_min = static_cast<float>(g.angle_min + g.angle_increment * (g.count - 1));
  cw.angle_increment = -ccw.angle_increment;
  std::reverse(cw.ranges.begin(), cw.ranges.end());
  const sensor_msgs::LaserScan* scans[] = {&ccw, &cw};
  const std::pair<double, double> mounts[] = {{0, 0}, {M_PI, 0}, {0, M_PI}, {M_PI, 0.05}};
  for (const auto& [roll, pitch] : mounts)
    for (double yaw : {0.0, 0.4, -2.0, 3.0})
      for (const sensor_msgs::LaserScan* msg : scans) {
        const SE3 T = laser_mount(roll, pitch, yaw);
        PlanarLaser mount;
        ASSERT_EQ(planar_laser(T, "laser", mount), "");
        EXPECT_EQ(mount.upside_down, std::abs(roll) + std::abs(pitch) > 1);
        // Exact for a level mount; a 3 degree tilt shortens beams by its cosine.
        const double tolerance = pitch == 0.05 ? 0.02 : 1e-5;
        for (const auto& [read, truth] : read_and_true(*msg, T, mount))
          EXPECT_LT((read - truth).norm(), tolerance)
              << "roll " << roll << " pitch " << pitch << " yaw " << yaw;
      }
  // Reading the yaw alone (as before) puts an upside-down laser's obstacles on the wrong side.
  const SE3 T = laser_mount(M_PI, 0, 0.4);
  PlanarLaser yaw_only{Pose2::from_se3(T), false};
  double worst = 0;
  for (const auto& [read, truth] : read_and_true(ccw, T, yaw_only))
    worst = std::max(worst, (read - truth).norm());
  EXPECT_GT(worst, 1.0);
}

TEST(RosConvert, ATiltedLaserIsRefusedNamingItsFrame) {
  PlanarLaser mount;
  EXPECT_EQ(planar_laser(laser_mount(5 * M_PI / 180, 0, 0.3), "laser", mount), "");
  EXPECT_FALSE(mount.upside_down);
  EXPECT_NEAR(mount.pose.yaw, 0.3, 1e-9);
  EXPECT_EQ(planar_laser(laser_mount(M_PI - 0.1, 0, 0), "laser", mount), "");
  EXPECT_TRUE(mount.upside_down);
  const std::pair<double, double> tilted[] = {{20 * M_PI / 180, 0}, {0, -M_PI / 2}, {2.5, 0}};
  for (const auto& [roll, pitch] : tilted) {
    const std::string why = planar_laser(laser_mount(roll, pitch, 0), "front_laser", mount);
    EXPECT_NE(why.find("'front_laser'"), std::string::npos) << why;
    EXPECT_NE(why.find("tilted"), std::string::npos) << why;
  }
}

TEST(RosConvert, AClockwiseScanIsReadCounterClockwise) {
  // A laser mounted upside down gives beams clockwise: the same points as the mirrored order.
  LaserGeometry g;
  g.count = 5;
  g.angle_min = -0.4;
  g.angle_increment = 0.2;
  LaserScan s;
  s.ranges = {1.0f, 2.0f, 3.0f, 4.0f, 5.0f};
  sensor_msgs::LaserScan msg = from_scan(s, g, {});
  msg.angle_min = 0.4f;
  msg.angle_increment = -0.2f;
  msg.ranges = {5.0f, 4.0f, 3.0f, 2.0f, 1.0f};  // the same beams, clockwise
  ASSERT_EQ(scan_geometry_problem(msg), "");
  const auto geometry = to_laser_geometry(msg);
  ASSERT_TRUE(geometry);
  EXPECT_NEAR(geometry->angle_min, -0.4, 1e-6);
  EXPECT_NEAR(geometry->angle_increment, 0.2, 1e-6);
  const LaserScan back = to_scan(msg);
  ASSERT_EQ(back.ranges.size(), 5u);
  for (size_t i = 0; i < 5; ++i) EXPECT_FLOAT_EQ(back.ranges[i], s.ranges[i]) << i;
  // The library's geometry check names the field.
  msg.range_max = 0.05f;
  EXPECT_NE(scan_geometry_problem(msg).find("'range_min'"), std::string::npos)
      << scan_geometry_problem(msg);
  msg.range_max = 10;
  msg.angle_min = 3.0f;
  msg.angle_increment = -1.7f;  // over pi/2 between beams
  EXPECT_NE(scan_geometry_problem(msg).find("angle_increment"), std::string::npos);
}

TEST(RosConvert, ScansStampedAtTheirStartAreTakenAtTheirEnd) {
  LaserGeometry g;
  LaserScan s;
  s.ranges.assign(static_cast<size_t>(g.count), 2.0f);
  std_msgs::Header h;
  h.stamp = ros::Time(100.0);
  sensor_msgs::LaserScan msg = from_scan(s, g, h);
  EXPECT_DOUBLE_EQ(to_scan(msg).time_s, 100.0);  // no duration given
  msg.scan_time = 0.1f;
  EXPECT_NEAR(to_scan(msg).time_s, 100.1, 1e-6);
  msg.scan_time = 0;
  msg.time_increment = 0.1f / static_cast<float>(g.count - 1);
  EXPECT_NEAR(to_scan(msg).time_s, 100.1, 1e-6);
  msg.scan_time = 50;  // not a scan's duration: ignored
  EXPECT_DOUBLE_EQ(scan_duration(msg), 0);
}

TEST(RosConvert, CameraInfoForRectifiedImagesMustHaveProjectionAndNoDistortion) {
  PinholeCamera cam;
  cam.width = 320, cam.height = 240, cam.fx = 230.5, cam.fy = 231, cam.cx = 159.5, cam.cy = 119.5;
  const sensor_msgs::CameraInfo good = from_pinhole(cam, 0, {});
  EXPECT_EQ(camera_info_problem(good), "");
  sensor_msgs::CameraInfo zero = good;
  zero.P.fill(0);
  EXPECT_NE(camera_info_problem(zero).find("all zero"), std::string::npos);
  sensor_msgs::CameraInfo distorted = good;
  distorted.D = {-0.3, 0.1, 0, 0, 0};
  EXPECT_NE(camera_info_problem(distorted).find("distortion"), std::string::npos);
  sensor_msgs::CameraInfo no_size = good;
  no_size.width = 0;
  EXPECT_NE(camera_info_problem(no_size), "");
  sensor_msgs::CameraInfo bad_fx = good;
  bad_fx.P[0] = std::nan("");
  EXPECT_NE(camera_info_problem(bad_fx), "");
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
      {"{scan_timeout_s: -1}", "'scan_timeout_s' must be in [0.3, 10], not -1"},
      // A floor under 0.3 s stop-and-goes a healthy 10 Hz laser.
      {"{odom_timeout_s: 0.15}", "'odom_timeout_s' must be in [0.3, 10], not 0.15"},
      {"{scan_min_valid_fraction: 2}", "'scan_min_valid_fraction' must be in [0, 1]"},
      {"{map_frame: odom}", "'map_frame' ('odom') must differ from odom_frame"},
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
