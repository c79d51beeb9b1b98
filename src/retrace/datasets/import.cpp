#include "retrace/datasets/import.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/vo/stereo_odometry.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>

namespace retrace {
namespace fs = std::filesystem;

ImportOdometry parse_import_odometry(const std::string& s) {
  if (s == "gt") return ImportOdometry::GroundTruth;
  if (s == "drift") return ImportOdometry::Drift;
  if (s == "vo") return ImportOdometry::Vision;
  throw InputError("--odometry must be 'gt', 'drift' or 'vo', not '" + s + "'");
}

void check_import_options(const OdometryDrift& d, const std::string& what) {
  const ConfigCheck c(what + ": option", "--drift-");
  c.in_range("scale-bias", d.scale_bias, -0.5, 0.5);
  c.in_range("scale-noise", d.scale_noise, 0, 0.5);
  c.in_range("yaw-bias", d.yaw_bias_deg_per_m, -30, 30);
  c.in_range("yaw-noise", d.yaw_noise_deg, 0, 30);
}

const char* describe(ImportOdometry o) {
  switch (o) {
    case ImportOdometry::GroundTruth:
      return "ground truth";
    case ImportOdometry::Drift:
      return "ground truth with drift";
    case ImportOdometry::Vision:
      return "stereo visual odometry";
  }
  return "?";
}

Pose2 planar_robot_pose(const SE3& T_c0_ci, const SE3& T_robot_camera) {
  return Pose2::from_se3(T_robot_camera * T_c0_ci * T_robot_camera.inverse());
}

std::vector<Pose2> drifted_odometry(const std::vector<Pose2>& truth, const OdometryDrift& d) {
  std::vector<Pose2> out;
  if (truth.empty()) return out;
  std::mt19937 rng(d.seed);
  std::normal_distribution<double> unit(0, 1);
  SE3 T = truth.front().to_se3();
  out.push_back(truth.front());
  for (size_t i = 1; i < truth.size(); ++i) {
    const Pose2 step = Pose2::from_se3(truth[i - 1].to_se3().inverse() * truth[i].to_se3());
    const double len = std::hypot(step.x, step.y);
    const double scale = 1 + d.scale_bias + d.scale_noise * unit(rng);
    const double dyaw =
        step.yaw +
        (d.yaw_bias_deg_per_m * len + d.yaw_noise_deg * std::sqrt(len) * unit(rng)) * M_PI / 180;
    T = T * Pose2{step.x * scale, step.y * scale, dyaw}.to_se3();
    out.push_back(Pose2::from_se3(T));
  }
  return out;
}

namespace {

/// Planar robot odometry from stereo VO over the written images, starting at `start`.
std::vector<Pose2> visual_odometry(const fs::path& out, const std::vector<ImportedFrame>& frames,
                                   const Calibration& calib, const ImportSettings& s,
                                   ImportReport& rep) {
  StereoOdometry vo(calib.stereo);
  std::vector<Pose2> odom;
  std::vector<double> ms;
  const SE3 start = frames.front().truth.to_se3();
  for (const auto& f : frames) {
    const std::string name = image_name(f.index);
    const cv::Mat l = cv::imread((out / "left" / name).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat r = cv::imread((out / "right" / name).string(), cv::IMREAD_GRAYSCALE);
    if (l.empty() || r.empty())
      throw InputError("import " + s.format + ": cannot read the stereo pair " + name + " in " +
                       out.string());
    const auto t0 = std::chrono::steady_clock::now();
    const VoStep step = vo.add(l, r);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    const Pose2 moved = planar_robot_pose(step.T_c0_c, calib.T_robot_camera);
    odom.push_back(Pose2::from_se3(start * moved.to_se3()));
  }
  rep.vo_failures = vo.failures();
  if (ms.size() > 1) {
    ms.erase(ms.begin());  // the first frame only initialises
    rep.vo_ms_per_frame = stats::median(std::move(ms));
  }
  return odom;
}

}  // namespace

ImportReport write_imported_run(const fs::path& out, const Calibration& calib,
                                const std::vector<ImportedFrame>& frames,
                                const ImageWriter& write_images, const ImportSettings& s,
                                const nlohmann::json& summary) {
  if (frames.empty()) throw InputError("import " + s.format + ": no frame to import");
  {
    const SE3& T = calib.T_robot_camera;
    const Mat3 R = T.linear();
    if (!is_finite(T) || (R.transpose() * R - Mat3::Identity()).norm() > 1e-3 ||
        R.determinant() < 0 || T.translation().norm() > 100)
      throw InputError("import " + s.format +
                       ": the camera pose in the robot frame is not a rigid transform within "
                       "100 m (--T-robot-camera / --T-robot-body)");
    if (T.linear().isIdentity(1e-9))
      throw InputError("import " + s.format +
                       ": the camera's axes equal the robot's (an identity rotation in "
                       "--T-robot-camera / --T-robot-body), which points the camera's optical "
                       "axis (z) up; the camera is x right, y down, z forward, the robot x "
                       "forward, y left, z up");
  }
  for (const auto& f : frames)
    if (!f.truth.finite() || std::abs(f.truth.x) > kMaxCoordinate ||
        std::abs(f.truth.y) > kMaxCoordinate || !std::isfinite(f.time_s))
      throw InputError("import " + s.format + ": frame " + std::to_string(f.index) +
                       " has a non-finite time or a pose beyond 1e6 m");
  if (s.odometry == ImportOdometry::Vision && !(s.right && calib.stereo.baseline > 0))
    throw InputError("import " + s.format +
                     ": --odometry vo needs stereo images (this layout has none)");
  fs::create_directories(out / "left");
  if (s.right) fs::create_directories(out / "right");
  if (s.depth) fs::create_directories(out / "depth");
  save_calibration(out / "calibration.json", calib);
  ImportReport rep;
  std::vector<Pose2> truth;
  for (size_t k = 0; k < frames.size(); ++k) {
    write_images(k, image_name(frames[k].index));
    truth.push_back(frames[k].truth);
    if (k > 0)
      rep.distance_m += std::hypot(truth[k].x - truth[k - 1].x, truth[k].y - truth[k - 1].y);
  }
  std::vector<Pose2> odom;
  switch (s.odometry) {
    case ImportOdometry::GroundTruth:
      odom = truth;
      break;
    case ImportOdometry::Drift:
      odom = drifted_odometry(truth, s.drift);
      break;
    case ImportOdometry::Vision:
      odom = visual_odometry(out, frames, calib, s, rep);
      break;
  }
  for (size_t k = 0; k < odom.size(); ++k)
    if (!odom[k].finite() || std::abs(odom[k].x) > kMaxCoordinate ||
        std::abs(odom[k].y) > kMaxCoordinate)
      throw InputError("import " + s.format + ": the odometry of frame " +
                       std::to_string(frames[k].index) +
                       " is not finite or beyond 1e6 m (check the --drift-* options)");
  std::ostringstream csv;
  csv.precision(16);
  csv << "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n";
  for (size_t k = 0; k < frames.size(); ++k)
    csv << frames[k].index << ',' << frames[k].time_s << ',' << odom[k].x << ',' << odom[k].y << ','
        << odom[k].yaw << ',' << truth[k].x << ',' << truth[k].y << ',' << truth[k].yaw << '\n';
  write_text_file(out / "frames.csv", csv.str());
  rep.frames = static_cast<int>(frames.size());
  rep.odometry_drift_percent =
      100 * std::hypot(odom.back().x - truth.back().x, odom.back().y - truth.back().y) /
      std::max(1e-9, rep.distance_m);
  nlohmann::json j = summary;
  j["format"] = s.format;
  j["frames"] = rep.frames;
  j["distance_m"] = rep.distance_m;
  j["odometry"] = describe(s.odometry);
  j["odometry_drift_percent"] = rep.odometry_drift_percent;
  if (s.odometry == ImportOdometry::Vision) {
    j["vo_failures"] = rep.vo_failures;
    j["vo_ms_per_frame"] = rep.vo_ms_per_frame;
  }
  if (s.odometry == ImportOdometry::Drift)
    j["drift_model"] = {{"scale_bias", s.drift.scale_bias},
                        {"scale_noise", s.drift.scale_noise},
                        {"yaw_bias_deg_per_m", s.drift.yaw_bias_deg_per_m},
                        {"yaw_noise_deg", s.drift.yaw_noise_deg},
                        {"seed", s.drift.seed}};
  write_text_file(out / "summary.json", j.dump(2) + "\n");
  return rep;
}

}  // namespace retrace
