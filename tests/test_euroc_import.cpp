// `retrace import euroc` on a crafted EuRoC MAV recording: a VI-sensor stereo calibration like
// EuRoC's (752x480, an 11 cm baseline, strong radial-tangential distortion, cameras slightly
// rotated against the body), distorted images of points at known 3D positions, and a ground-truth
// body trajectory at 200 Hz. The import must rectify (points land on the pixel the run
// directory's pinhole calibration predicts, on the same row left and right, at the disparity of
// its baseline), derive T_robot_camera from T_BS, and turn the body trajectory into planar
// ground truth, interpolated at the camera times.
#include "retrace/common/config.hpp"
#include "retrace/datasets/euroc_import.hpp"
#include "retrace/io/run_dir.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>

using namespace retrace;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  explicit TempDir(const std::string& name) : path(fs::temp_directory_path() / name) {
    fs::remove_all(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path path;
};

struct Cam {
  double fu, fv, cu, cv;
  std::vector<double> dist;
  std::vector<double> T_BS;  ///< row-major 4x4
  SE3 T() const {
    SE3 t = SE3::Identity();
    for (int i = 0; i < 12; ++i) t.matrix()(i / 4, i % 4) = T_BS[static_cast<size_t>(i)];
    return t;
  }
  cv::Mat K() const { return (cv::Mat_<double>(3, 3) << fu, 0, cu, 0, fv, cv, 0, 0, 1); }
};

const Cam kCam0{458.654,
                457.296,
                367.215,
                248.375,
                {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                {0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
                 0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768, -0.0257744366974,
                 0.00375618835797, 0.999660727178, 0.00981073058949, 0, 0, 0, 1}};
const Cam kCam1{457.587,
                456.134,
                379.999,
                255.238,
                {-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05},
                {0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
                 0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,
                 -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038, 0, 0, 0, 1}};

void write_sensor_yaml(const fs::path& file, const Cam& c, const std::string& extra = {}) {
  std::ofstream y(file);
  y.precision(12);
  y << "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\n";
  if (extra != "no T_BS") {
    y << "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
    for (size_t i = 0; i < 16; ++i) y << c.T_BS[i] << (i < 15 ? ", " : "]\n");
  }
  y << "rate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n";
  y << "intrinsics: [" << c.fu << ", " << c.fv << ", " << c.cu << ", " << c.cv << "]\n";
  y << "distortion_model: " << (extra == "equidistant" ? "equidistant" : "radial-tangential")
    << "\n";
  y << "distortion_coefficients: [" << c.dist[0] << ", " << c.dist[1] << ", " << c.dist[2] << ", "
    << c.dist[3] << "]\n";
}

/// Scene points in cam0's frame: a grid over the view at 3, 4 and 5 m.
std::vector<Vec3> scene() {
  std::vector<Vec3> pts;
  for (int i = -5; i <= 5; ++i)
    for (int j = -3; j <= 3; ++j) {
      const double z = 3.0 + (i + j + 8) % 3;
      pts.emplace_back(0.1 * i * z, 0.1 * j * z, z);
    }
  return pts;
}

/// A raw (distorted) image with a small Gaussian blob at each point's projection.
cv::Mat render(const std::vector<Vec3>& pts_cam, const Cam& c) {
  std::vector<cv::Point3d> p3;
  for (const auto& p : pts_cam) p3.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> px;
  cv::projectPoints(p3, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), c.K(), c.dist, px);
  cv::Mat img(480, 752, CV_32F, cv::Scalar(0));
  for (const auto& q : px)
    for (int v = static_cast<int>(q.y) - 5; v <= static_cast<int>(q.y) + 5; ++v)
      for (int u = static_cast<int>(q.x) - 5; u <= static_cast<int>(q.x) + 5; ++u)
        if (u >= 0 && v >= 0 && u < img.cols && v < img.rows)
          img.at<float>(v, u) += static_cast<float>(
              220 * std::exp(-((u - q.x) * (u - q.x) + (v - q.y) * (v - q.y)) / (2 * 1.3 * 1.3)));
  cv::Mat out;
  img.convertTo(out, CV_8U);
  return out;
}

/// Intensity-weighted centroid within 4 px of `at`, or nothing when there is no blob.
std::optional<Vec2> centroid(const cv::Mat& img, const Vec2& at) {
  double sw = 0, su = 0, sv = 0;
  for (int v = static_cast<int>(std::round(at.y())) - 4; v <= std::round(at.y()) + 4; ++v)
    for (int u = static_cast<int>(std::round(at.x())) - 4; u <= std::round(at.x()) + 4; ++u) {
      if (u < 0 || v < 0 || u >= img.cols || v >= img.rows) return std::nullopt;
      const double w = std::max(0, img.at<uint8_t>(v, u) - 10);
      sw += w, su += w * u, sv += w * v;
    }
  if (sw < 200) return std::nullopt;
  return Vec2(su / sw, sv / sw);
}

constexpr uint64_t kT0 = 1403636579763555584ULL;  // ns
constexpr uint64_t kMs = 1000000ULL;

/// The body in the world at time t (seconds after kT0): level (body x up, body z along the
/// heading), moving on a curve and turning at 0.3 rad/s.
SE3 body_pose(double t) {
  const double yaw = 0.3 * t, c = std::cos(yaw), s = std::sin(yaw);
  SE3 T = SE3::Identity();
  T.linear().col(0) = Vec3(0, 0, 1);
  T.linear().col(1) = Vec3(s, -c, 0);
  T.linear().col(2) = Vec3(c, s, 0);
  T.translation() = Vec3(0.8 * t, 0.1 * t * t, 1.5 + 0.05 * std::sin(t));
  return T;
}

/// Frame k of the cameras is at kT0 + 50 k + 2.5 ms; the ground truth (every 5 ms) starts at
/// 10 ms, so frame 0 has none, and cam1 misses frame 5: 11 stereo frames of 13 are importable.
fs::path make_euroc(const fs::path& root) {
  const fs::path mav = root / "mav0";
  for (const char* d : {"cam0/data", "cam1/data", "state_groundtruth_estimate0"})
    fs::create_directories(mav / d);
  write_sensor_yaml(mav / "cam0" / "sensor.yaml", kCam0);
  write_sensor_yaml(mav / "cam1" / "sensor.yaml", kCam1);
  const auto pts = scene();
  const SE3 T_c1_c0 = kCam1.T().inverse() * kCam0.T();
  std::vector<Vec3> pts1;
  for (const auto& p : pts) pts1.push_back(T_c1_c0 * p);
  const cv::Mat left = render(pts, kCam0), right = render(pts1, kCam1);
  std::ofstream l(mav / "cam0" / "data.csv"), r(mav / "cam1" / "data.csv");
  l << "#timestamp [ns],filename\n";
  r << "#timestamp [ns],filename\r\n";  // Windows line ends are read too
  for (int k = 0; k <= 12; ++k) {
    const uint64_t t = kT0 + 50 * kMs * k + 5 * kMs / 2;
    const std::string name = std::to_string(t) + ".png";
    cv::imwrite((mav / "cam0" / "data" / name).string(), left);
    l << t << ',' << name << '\n';
    if (k == 5) continue;
    cv::imwrite((mav / "cam1" / "data" / name).string(), right);
    r << t << ',' << name << "\r\n";
  }
  std::ofstream g(mav / "state_groundtruth_estimate0" / "data.csv");
  g.precision(15);
  g << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
       "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1]\n";
  for (uint64_t t = kT0 + 10 * kMs; t <= kT0 + 700 * kMs; t += 5 * kMs) {
    const SE3 T = body_pose(static_cast<double>(t - kT0) * 1e-9);
    const Eigen::Quaterniond q(T.linear());
    g << t << ',' << T.translation().x() << ',' << T.translation().y() << ',' << T.translation().z()
      << ',' << q.w() << ',' << q.x() << ',' << q.y() << ',' << q.z() << ",0,0,0\n";
  }
  return root;
}

}  // namespace

TEST(EurocImport, RectifiesAndConvertsTheGroundTruth) {
  const TempDir src("retrace_euroc_src"), out("retrace_euroc_out");
  make_euroc(src.path);
  EurocImportOptions opt;
  opt.odometry = ImportOdometry::GroundTruth;
  const ImportReport rep = import_euroc(src.path, out.path, opt);
  EXPECT_EQ(rep.frames, 11);
  EXPECT_EQ(rep.dropped_frames, 2);  // frame 0 (no ground truth), frame 5 (no cam1 image)

  const RunDir run(out.path);
  ASSERT_EQ(run.frames().size(), 11u);
  EXPECT_TRUE(run.has_right());
  const Calibration& cal = run.calibration();
  const PinholeCamera& K = cal.stereo.left;
  EXPECT_EQ(K.width, 752);
  EXPECT_EQ(K.height, 480);
  EXPECT_NEAR(K.fx, K.fy, 1e-9);  // stereoRectify gives one focal length
  // The rectified baseline is the distance between the two camera centres.
  const SE3 T_c1_c0 = kCam1.T().inverse() * kCam0.T();
  EXPECT_NEAR(cal.stereo.baseline, T_c1_c0.translation().norm(), 1e-6);
  EXPECT_NEAR(cal.stereo.baseline, 0.110, 0.002);
  // T_robot_camera: the camera looks along robot x, its y (down) is robot -z, within the few
  // degrees the VI-sensor and the rectification turn it.
  const Mat3 R = cal.T_robot_camera.linear();
  EXPECT_GT(R.col(2).dot(Vec3::UnitX()), std::cos(3 * M_PI / 180));
  EXPECT_GT(R.col(1).dot(-Vec3::UnitZ()), std::cos(3 * M_PI / 180));
  EXPECT_NO_THROW(check_run_for_teach(run));

  // Every scene point lands where the pinhole stereo calibration puts it: the rectified left
  // camera is T_B_L = T_robot_body^-1 T_robot_camera; the right pixel is d = fx b / z to the left
  // on the same row.
  const SE3 T_L_c0 = (euroc_T_robot_body().inverse() * cal.T_robot_camera).inverse() * kCam0.T();
  const cv::Mat left = run.left(3), right = run.right(3);
  int checked = 0;
  double worst_left = 0, worst_row = 0, worst_disparity = 0;
  for (const Vec3& p : scene()) {
    const Vec3 q = T_L_c0 * p;
    const auto u = K.project(q);
    ASSERT_TRUE(u);
    const Vec2 ur = *u - Vec2(K.fx * cal.stereo.baseline / q.z(), 0);
    if (!K.inside(*u, 8) || !K.inside(ur, 8)) continue;
    const auto cl = centroid(left, *u), cr = centroid(right, ur);
    ASSERT_TRUE(cl && cr) << "no blob at " << u->transpose();
    ++checked;
    worst_left = std::max(worst_left, (*cl - *u).norm());
    worst_row = std::max(worst_row, std::abs(cl->y() - cr->y()));
    worst_disparity = std::max(worst_disparity, std::abs((cl->x() - cr->x()) - (u->x() - ur.x())));
  }
  std::printf(
      "EuRoC rectification: %d points, worst left %.3f px, row %.3f px, disparity %.3f px\n",
      checked, worst_left, worst_row, worst_disparity);
  EXPECT_GE(checked, 40);
  EXPECT_LT(worst_left, 0.3);
  EXPECT_LT(worst_row, 0.3);
  EXPECT_LT(worst_disparity, 0.3);

  // Ground truth: the robot (T_R_robot = T_RB T_robot_body^-1) in the plane, relative to the
  // first frame that has ground truth (camera frame 1), interpolated at the camera times.
  const SE3 T_body_robot = euroc_T_robot_body().inverse();
  const auto planar = [&](double t) { return Pose2::from_se3(body_pose(t) * T_body_robot); };
  const SE3 T_w0 = planar(0.0525).to_se3();
  int k = 1;
  for (const FrameRecord& f : run.frames()) {
    if (k == 5) ++k;  // dropped
    const double t = 0.05 * k + 0.0025;
    EXPECT_NEAR(f.time_s, static_cast<double>(kT0) * 1e-9 + t, 1e-6);
    const Pose2 want = Pose2::from_se3(T_w0.inverse() * planar(t).to_se3());
    ASSERT_TRUE(f.ground_truth);
    EXPECT_NEAR(f.ground_truth->x, want.x, 1e-4) << "camera frame " << k;
    EXPECT_NEAR(f.ground_truth->y, want.y, 1e-4) << "camera frame " << k;
    EXPECT_NEAR(f.ground_truth->yaw, want.yaw, 1e-6) << "camera frame " << k;
    EXPECT_NEAR(f.odom.x, want.x, 1e-4);  // --odometry gt
    ++k;
  }
  // The robot drove forward (robot x at the start is the body's heading) and turned left.
  EXPECT_GT(run.frames().back().ground_truth->x, 0.3);
  EXPECT_NEAR(run.frames().back().ground_truth->yaw, 0.3 * 0.55, 1e-6);

  // Stride and offset pick among the importable frames; the world frame stays the same.
  const TempDir out2("retrace_euroc_out2");
  opt.stride = 3, opt.offset = 1;
  EXPECT_EQ(import_euroc(src.path / "mav0", out2.path, opt).frames, 4);  // 1, 4, 7, 10
  const RunDir run2(out2.path);
  EXPECT_EQ(run2.frames()[1].index, 4);
  EXPECT_NEAR(run2.frames()[1].ground_truth->x, run.frames()[4].ground_truth->x, 1e-9);
}

TEST(EurocImport, RefusesWhatItCannotConvert) {
  const TempDir src("retrace_euroc_bad"), out("retrace_euroc_bad_out");
  make_euroc(src.path);
  const fs::path yaml = src.path / "mav0" / "cam1" / "sensor.yaml";
  const auto error = [&] {
    try {
      import_euroc(src.path, out.path, {});
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  write_sensor_yaml(yaml, kCam1, "no T_BS");
  std::string e = error();
  EXPECT_NE(e.find("cam1/sensor.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("T_BS"), std::string::npos) << e;
  write_sensor_yaml(yaml, kCam1, "equidistant");
  e = error();
  EXPECT_NE(e.find("equidistant"), std::string::npos) << e;
  write_sensor_yaml(yaml, kCam1);
  fs::remove(src.path / "mav0" / "state_groundtruth_estimate0" / "data.csv");
  e = error();
  EXPECT_NE(e.find("state_groundtruth_estimate0"), std::string::npos) << e;
  fs::remove_all(src.path / "mav0" / "cam1");
  e = error();
  EXPECT_NE(e.find("mav0/cam1"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(out.path / "frames.csv"));
}
