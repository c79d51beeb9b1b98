#include "retrace/io/kitti_import.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/vo/stereo_odometry.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

namespace retrace {
namespace fs = std::filesystem;

SE3 kitti_T_robot_camera() {
  SE3 T = SE3::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.translation() = Vec3(0, 0, 1.65);
  return T;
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

struct Source {
  fs::path left_dir, right_dir;
  std::vector<std::string> names;  ///< sorted image file names, the same in both folders
};

Source find_images(const fs::path& src) {
  Source s;
  for (const auto& [l, r] : {std::pair{"image_0", "image_1"}, std::pair{"image_l", "image_r"}})
    if (fs::is_directory(src / l) && fs::is_directory(src / r)) {
      s.left_dir = src / l, s.right_dir = src / r;
      break;
    }
  if (s.left_dir.empty())
    throw InputError("import kitti: " + src.string() +
                     " has neither image_0/image_1 nor image_l/image_r folders");
  for (const auto& e : fs::directory_iterator(s.left_dir))
    if (e.path().extension() == ".png") s.names.push_back(e.path().filename().string());
  std::sort(s.names.begin(), s.names.end());
  if (s.names.empty()) throw InputError("import kitti: no PNG images in " + s.left_dir.string());
  for (const auto& n : s.names)
    if (!fs::exists(s.right_dir / n))
      throw InputError("import kitti: " + (s.right_dir / n).string() +
                       " is missing (every left image needs its right image)");
  return s;
}

/// P0 and P1 of calib.txt: intrinsics and baseline (P1's fourth entry is -fx * baseline).
StereoCamera read_calib(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError("import kitti: missing " + file.string());
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line) && rows.size() < 2) {
    std::stringstream ss(line);
    std::string tok;
    std::vector<double> v;
    while (ss >> tok) {
      if (tok.back() == ':') continue;  // "P0:" tag
      try {
        v.push_back(std::stod(tok));
      } catch (...) {
        throw InputError("import kitti: bad number '" + tok + "' in " + file.string());
      }
    }
    if (!v.empty()) rows.push_back(v);
  }
  if (rows.size() < 2 || rows[0].size() != 12 || rows[1].size() != 12)
    throw InputError("import kitti: " + file.string() +
                     " needs two 3x4 projection matrices (P0, P1), 12 numbers each");
  StereoCamera cam;
  cam.left.fx = rows[0][0], cam.left.cx = rows[0][2];
  cam.left.fy = rows[0][5], cam.left.cy = rows[0][6];
  cam.baseline = -rows[1][3] / rows[1][0];
  if (!(cam.left.fx > 0) || !(cam.baseline > 0) || !std::isfinite(cam.baseline))
    throw InputError("import kitti: " + file.string() +
                     ": P0 fx must be positive and P1[3] = -fx * baseline negative");
  return cam;
}

std::vector<SE3> read_poses(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError("import kitti: missing " + file.string() + " (odometry needs it)");
  std::vector<SE3> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::stringstream ss(line);
    SE3 T = SE3::Identity();
    for (int k = 0; k < 12; ++k)
      if (!(ss >> T.matrix()(k / 4, k % 4)))
        throw InputError("import kitti: " + file.string() + " line " + std::to_string(lineno) +
                         ": expected 12 numbers (a row-major 3x4 pose)");
    if (!is_finite(T))
      throw InputError("import kitti: " + file.string() + " line " + std::to_string(lineno) +
                       ": non-finite pose");
    out.push_back(T);
  }
  return out;
}

std::vector<double> read_times(const fs::path& file, size_t n, double rate_hz) {
  std::vector<double> t;
  std::ifstream in(file);
  if (!in) {
    for (size_t i = 0; i < n; ++i) t.push_back(static_cast<double>(i) / rate_hz);
    return t;
  }
  double v;
  while (in >> v) t.push_back(v);
  if (t.size() != n)
    throw InputError("import kitti: " + file.string() + " has " + std::to_string(t.size()) +
                     " times for " + std::to_string(n) + " images");
  return t;
}

/// Planar robot odometry from stereo VO over the picked frames, starting at `start`.
std::vector<Pose2> visual_odometry(const Source& s, const std::vector<size_t>& picked,
                                   const Calibration& calib, const Pose2& start,
                                   KittiImportReport& rep) {
  StereoOdometry vo(calib.stereo);
  std::vector<Pose2> out;
  for (size_t i : picked) {
    const cv::Mat l = cv::imread((s.left_dir / s.names[i]).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat r = cv::imread((s.right_dir / s.names[i]).string(), cv::IMREAD_GRAYSCALE);
    if (l.empty() || r.empty())
      throw InputError("import kitti: cannot read the stereo pair " + s.names[i]);
    const VoStep step = vo.add(l, r);
    const Pose2 moved = planar_robot_pose(step.T_c0_c, calib.T_robot_camera);
    out.push_back(Pose2::from_se3(start.to_se3() * moved.to_se3()));
  }
  rep.vo_failures = vo.failures();
  return out;
}

}  // namespace

KittiImportReport import_kitti(const fs::path& src, const fs::path& out,
                               const KittiImportOptions& opt) {
  if (opt.stride < 1 || opt.offset < 0)
    throw InputError("import kitti: stride must be >= 1 and offset >= 0");
  check_writable_dir(out, "import output folder");
  const Source s = find_images(src);
  Calibration calib;
  calib.stereo = read_calib(src / "calib.txt");
  calib.T_robot_camera = opt.T_robot_camera;
  const std::vector<SE3> poses = read_poses(src / "poses.txt");
  if (poses.size() != s.names.size())
    throw InputError("import kitti: " + (src / "poses.txt").string() + " has " +
                     std::to_string(poses.size()) + " poses for " + std::to_string(s.names.size()) +
                     " images");
  const std::vector<double> times = read_times(src / "times.txt", s.names.size(), opt.rate_hz);
  const cv::Mat first = cv::imread((s.left_dir / s.names.front()).string(), cv::IMREAD_GRAYSCALE);
  if (first.empty()) throw InputError("import kitti: cannot read " + s.names.front());
  calib.stereo.left.width = first.cols, calib.stereo.left.height = first.rows;

  // Ground truth of every source frame (world = robot frame at source frame 0), odometry over
  // the imported frames only: what a robot driving just those frames would have measured.
  std::vector<size_t> picked;
  for (size_t i = static_cast<size_t>(opt.offset); i < s.names.size();
       i += static_cast<size_t>(opt.stride))
    picked.push_back(i);
  if (picked.empty()) throw InputError("import kitti: offset beyond the last image");
  std::vector<Pose2> truth;
  for (size_t i : picked) truth.push_back(planar_robot_pose(poses[i], opt.T_robot_camera));
  const OdometryDrift& drift = opt.drift;
  KittiImportReport rep;
  using Odometry = KittiImportOptions::Odometry;
  std::vector<Pose2> odom;
  if (opt.odometry == Odometry::GroundTruth) odom = truth;
  if (opt.odometry == Odometry::Drift) odom = drifted_odometry(truth, drift);
  if (opt.odometry == Odometry::Vision)
    odom = visual_odometry(s, picked, calib, truth.front(), rep);

  fs::create_directories(out / "left");
  fs::create_directories(out / "right");
  save_calibration(out / "calibration.json", calib);
  std::ostringstream frames;  // written at the end, atomically
  frames.precision(10);
  frames << "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n";
  for (size_t k = 0; k < picked.size(); ++k) {
    const size_t i = picked[k];
    const std::string name = image_name(static_cast<int>(i));
    // Copied byte for byte: KITTI images are already rectified 8-bit PNGs.
    fs::copy_file(s.left_dir / s.names[i], out / "left" / name,
                  fs::copy_options::overwrite_existing);
    fs::copy_file(s.right_dir / s.names[i], out / "right" / name,
                  fs::copy_options::overwrite_existing);
    frames << i << ',' << times[i] << ',' << odom[k].x << ',' << odom[k].y << ',' << odom[k].yaw
           << ',' << truth[k].x << ',' << truth[k].y << ',' << truth[k].yaw << '\n';
    if (k > 0)
      rep.distance_m += std::hypot(truth[k].x - truth[k - 1].x, truth[k].y - truth[k - 1].y);
  }
  rep.frames = static_cast<int>(picked.size());
  rep.odometry_drift_percent =
      100 * std::hypot(odom.back().x - truth.back().x, odom.back().y - truth.back().y) /
      std::max(1e-9, rep.distance_m);
  nlohmann::json j{{"source", fs::absolute(src).string()},
                   {"frames", rep.frames},
                   {"distance_m", rep.distance_m},
                   {"odometry", opt.odometry == Odometry::GroundTruth ? "ground truth"
                                : opt.odometry == Odometry::Drift     ? "ground truth with drift"
                                                                      : "stereo visual odometry"},
                   {"vo_failures", rep.vo_failures},
                   {"odometry_drift_percent", rep.odometry_drift_percent},
                   {"stride", opt.stride},
                   {"offset", opt.offset}};
  if (opt.odometry == Odometry::Drift)
    j["drift_model"] = {{"scale_bias", drift.scale_bias},
                        {"scale_noise", drift.scale_noise},
                        {"yaw_bias_deg_per_m", drift.yaw_bias_deg_per_m},
                        {"yaw_noise_deg", drift.yaw_noise_deg},
                        {"seed", drift.seed}};
  write_text_file(out / "frames.csv", frames.str());
  write_text_file(out / "summary.json", j.dump(2) + "\n");
  return rep;
}

}  // namespace retrace
