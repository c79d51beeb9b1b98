#include "retrace/datasets/euroc_import.hpp"
#include "retrace/config/yaml.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/io/images.hpp"
#include "retrace/io/run_dir.hpp"

#include <yaml-cpp/yaml.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

namespace retrace {
namespace fs = std::filesystem;

SE3 euroc_T_robot_body() {
  SE3 T = SE3::Identity();
  T.linear() << 0, 0, 1, 0, -1, 0, 1, 0, 0;
  return T;
}

namespace {

constexpr size_t kMaxGroundTruthSamples = 2000000;  // 2.8 hours at 200 Hz

[[noreturn]] void fail(const fs::path& file, const std::string& what) {
  throw InputError("import euroc: " + file.string() + ": " + what);
}

std::vector<double> numbers(const YAML::Node& n, const fs::path& file, const std::string& key) {
  if (!n || !n.IsSequence()) fail(file, "'" + key + "' must be a list of numbers");
  std::vector<double> v;
  try {
    for (const auto& x : n) v.push_back(x.as<double>());
  } catch (const YAML::Exception&) {
    fail(file, "'" + key + "' must be a list of numbers");
  }
  for (double x : v)
    if (!std::isfinite(x)) fail(file, "'" + key + "' has a non-finite entry");
  return v;
}

/// One "timestamp [ns],..." line of a EuRoC CSV file: its fields, or empty for comments.
std::vector<std::string> csv_fields(std::string line) {
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> out;
  if (line.empty() || line[0] == '#') return out;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ',')) {
    const size_t a = f.find_first_not_of(" \t"), b = f.find_last_not_of(" \t");
    out.push_back(a == std::string::npos ? "" : f.substr(a, b - a + 1));
  }
  return out;
}

uint64_t timestamp(const std::string& s, const fs::path& file, int lineno) {
  try {
    size_t used = 0;
    const unsigned long long v = std::stoull(s, &used);
    if (used == s.size()) return v;
  } catch (const std::exception&) {
  }
  fail(file, "line " + std::to_string(lineno) + ": bad timestamp '" + s + "' (nanoseconds)");
}

/// Calls `row(fields, "line N: ")` for every data line of a EuRoC CSV file (comments and blank
/// lines skipped); `missing` is the error when the file cannot be opened.
template <class Row>
void for_each_csv_row(const fs::path& file, const std::string& missing, Row&& row) {
  std::ifstream in(file);
  if (!in) throw InputError(missing);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto f = csv_fields(line);
    if (!f.empty()) row(f, lineno);
  }
}

/// cam*/data.csv: timestamp (ns) -> image file name.
std::map<uint64_t, std::string> read_image_list(const fs::path& file) {
  std::map<uint64_t, std::string> out;
  for_each_csv_row(file, "import euroc: missing " + file.string(), [&](const auto& f, int lineno) {
    if (f.size() < 2)
      fail(file, "line " + std::to_string(lineno) + ": expected 'timestamp,filename'");
    const uint64_t t = timestamp(f[0], file, lineno);
    if (out.size() >= kMaxRunFrames)
      fail(file, "line " + std::to_string(lineno) + ": more than " + std::to_string(kMaxRunFrames) +
                     " images");
    if (!out.emplace(t, f[1]).second)
      fail(file, "line " + std::to_string(lineno) + ": duplicate timestamp " + f[0]);
  });
  if (out.empty()) fail(file, "lists no images");
  return out;
}

struct GtSample {
  uint64_t t;
  Vec3 p;
  Eigen::Quaterniond q;
};

/// state_groundtruth_estimate0/data.csv: timestamp, p_RS_R (x, y, z), q_RS (w, x, y, z), ...
std::vector<GtSample> read_euroc_ground_truth(const fs::path& file) {
  std::vector<GtSample> out;
  const std::string missing = "import euroc: missing " + file.string() + " (odometry needs it)";
  for_each_csv_row(file, missing, [&](const auto& f, int lineno) {
    const std::string where = "line " + std::to_string(lineno) + ": ";
    if (f.size() < 8) fail(file, where + "expected timestamp, position (3) and quaternion (4)");
    GtSample s;
    s.t = timestamp(f[0], file, lineno);
    if (out.size() >= kMaxGroundTruthSamples)
      fail(file, where + "more than " + std::to_string(kMaxGroundTruthSamples) + " poses");
    double v[7];
    for (int k = 0; k < 7; ++k) {
      try {
        v[k] = std::stod(f[k + 1]);
      } catch (const std::exception&) {
        fail(file, where + "bad number '" + f[k + 1] + "'");
      }
      if (!std::isfinite(v[k])) fail(file, where + "non-finite value");
    }
    s.p = Vec3(v[0], v[1], v[2]);
    s.q = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
    if (!(std::abs(s.q.norm() - 1) < 1e-3))
      fail(file, where + "the quaternion is not of unit length");
    s.q.normalize();
    out.push_back(s);
  });
  std::sort(out.begin(), out.end(), [](const GtSample& a, const GtSample& b) { return a.t < b.t; });
  if (out.empty()) fail(file, "has no poses");
  return out;
}

/// T_RB at time t, interpolated (position linearly, orientation by slerp) between the samples
/// around it when they are at most `max_gap` seconds apart; nothing otherwise.
std::optional<SE3> interpolate(const std::vector<GtSample>& gt, uint64_t t, double max_gap) {
  const auto it = std::lower_bound(gt.begin(), gt.end(), t,
                                   [](const GtSample& s, uint64_t v) { return s.t < v; });
  if (it == gt.end()) return std::nullopt;
  SE3 T = SE3::Identity();
  if (it->t == t) {
    T.linear() = it->q.toRotationMatrix();
    T.translation() = it->p;
    return T;
  }
  if (it == gt.begin()) return std::nullopt;
  const GtSample& a = *std::prev(it);
  const GtSample& b = *it;
  if (static_cast<double>(b.t - a.t) * 1e-9 > max_gap) return std::nullopt;
  const double s = static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
  T.linear() = a.q.slerp(s, b.q).toRotationMatrix();
  T.translation() = a.p + s * (b.p - a.p);
  return T;
}

cv::Mat intrinsics(const EurocCamera& c) {
  return (cv::Mat_<double>(3, 3) << c.fu, 0, c.cu, 0, c.fv, c.cv, 0, 0, 1);
}

cv::Mat read_grey(const fs::path& file, const EurocCamera& cam, const fs::path& yaml) {
  try {
    return read_image(file, cv::IMREAD_GRAYSCALE, cv::Size(cam.width, cam.height),
                      yaml.string() + " resolution");
  } catch (const InputError& e) {
    throw InputError(std::string("import euroc: ") + e.what());
  }
}

/// A string value of the YAML, naming the key when it is not one.
std::string scalar(const YAML::Node& n, const fs::path& file, const std::string& key) {
  if (!n.IsScalar()) fail(file, "'" + key + "' must be a string");
  return n.Scalar();
}

}  // namespace

EurocCamera read_euroc_camera(const fs::path& file) {
  std::istringstream in(read_text_file(file, "import euroc: camera file", kMaxCalibrationBytes));
  // OpenCV-style files start with a "%YAML:1.0" directive that yaml-cpp does not accept.
  std::stringstream text;
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("%YAML", 0) != 0) text << line << '\n';
  const YAML::Node y = parse_yaml(text.str(), "import euroc: " + file.string());
  if (!y.IsMap()) fail(file, "not a YAML map");
  EurocCamera c;
  if (y["camera_model"] && scalar(y["camera_model"], file, "camera_model") != "pinhole")
    fail(file, "camera_model '" + y["camera_model"].Scalar() + "' is not supported (pinhole only)");
  const auto res = numbers(y["resolution"], file, "resolution");
  if (res.size() != 2 || res[0] != std::floor(res[0]) || res[1] != std::floor(res[1]))
    fail(file, "'resolution' must be [width, height] in whole pixels");
  check_image_dimensions(static_cast<int64_t>(std::clamp(res[0], -1.0, 1e9)),
                         static_cast<int64_t>(std::clamp(res[1], -1.0, 1e9)),
                         "import euroc: " + file.string() + ": 'resolution'");
  c.width = static_cast<int>(res[0]), c.height = static_cast<int>(res[1]);
  const auto k = numbers(y["intrinsics"], file, "intrinsics");
  if (k.size() != 4) fail(file, "'intrinsics' must be [fu, fv, cu, cv]");
  c.fu = k[0], c.fv = k[1], c.cu = k[2], c.cv = k[3];
  {
    PinholeCamera K;
    K.width = c.width, K.height = c.height, K.fx = c.fu, K.fy = c.fv, K.cx = c.cu, K.cy = c.cv;
    try {
      validate_camera(K, ConfigCheck("import euroc: " + file.string(), "intrinsics."));
    } catch (const InputError& e) {
      std::string m = e.what();
      for (const auto& [from, to] :
           {std::pair<std::string, std::string>{"intrinsics.fx'", "intrinsics' fu"},
            {"intrinsics.fy'", "intrinsics' fv"},
            {"intrinsics.cx'", "intrinsics' cu"},
            {"intrinsics.cy'", "intrinsics' cv"},
            {"'fx'", "fu"}})
        if (const size_t at = m.find(from); at != std::string::npos) m.replace(at, from.size(), to);
      throw InputError(m);
    }
  }
  const std::string model = y["distortion_model"]
                                ? scalar(y["distortion_model"], file, "distortion_model")
                                : "radial-tangential";
  if (model != "radial-tangential" && model != "radtan")
    fail(file, "distortion_model '" + model + "' is not supported (radial-tangential only)");
  c.distortion = numbers(y["distortion_coefficients"], file, "distortion_coefficients");
  if (c.distortion.size() != 4 && c.distortion.size() != 5)
    fail(file, "'distortion_coefficients' must be [k1, k2, p1, p2] (or with k3)");
  for (size_t i = 0; i < c.distortion.size(); ++i)
    if (std::abs(c.distortion[i]) > 10)
      fail(file, "'distortion_coefficients[" + std::to_string(i) + "]' (" +
                     std::to_string(c.distortion[i]) + ") is beyond +-10, no lens has it");
  const YAML::Node T = y["T_BS"];
  if (!T || !T.IsMap()) fail(file, "'T_BS' (the camera in the body frame) is missing");
  const auto d = numbers(T["data"], file, "T_BS.data");
  if (d.size() != 16) fail(file, "'T_BS.data' must have 16 numbers (a row-major 4x4)");
  for (int i = 0; i < 12; ++i) c.T_BS.matrix()(i / 4, i % 4) = d[static_cast<size_t>(i)];
  const Mat3 R = c.T_BS.linear();
  if ((R.transpose() * R - Mat3::Identity()).norm() > 1e-3 || R.determinant() < 0 || d[12] != 0 ||
      d[13] != 0 || d[14] != 0 || d[15] != 1)
    fail(file, "'T_BS' is not a rigid transform");
  // Re-orthonormalise the rotation (the published matrices are rounded to 1e-12 or so).
  const Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  c.T_BS.linear() = svd.matrixU() * svd.matrixV().transpose();
  return c;
}

ImportReport import_euroc(const fs::path& src, const fs::path& out, const EurocImportOptions& opt) {
  if (opt.stride < 1 || opt.offset < 0)
    throw InputError("import euroc: stride must be >= 1 and offset >= 0");
  if (!(opt.alpha >= 0 && opt.alpha <= 1))
    throw InputError("import euroc: --alpha must be between 0 and 1");
  check_import_options(opt.drift, "import euroc");
  check_writable_dir(out, "import output folder");
  const fs::path mav = fs::is_directory(src / "mav0") ? src / "mav0" : src;
  if (!fs::is_directory(mav / "cam0") || !fs::is_directory(mav / "cam1"))
    throw InputError("import euroc: " + src.string() +
                     " has no mav0/cam0 and mav0/cam1 folders (EuRoC MAV layout)");
  const fs::path y0 = mav / "cam0" / "sensor.yaml", y1 = mav / "cam1" / "sensor.yaml";
  const EurocCamera c0 = read_euroc_camera(y0), c1 = read_euroc_camera(y1);
  if (c0.width != c1.width || c0.height != c1.height)
    throw InputError("import euroc: " + y1.string() + ": 'resolution' is " +
                     std::to_string(c1.width) + "x" + std::to_string(c1.height) + ", " +
                     y0.string() + " gives " + std::to_string(c0.width) + "x" +
                     std::to_string(c0.height) + " (a stereo pair has one size)");
  const auto list0 = read_image_list(mav / "cam0" / "data.csv");
  const auto list1 = read_image_list(mav / "cam1" / "data.csv");
  const auto gt = read_euroc_ground_truth(mav / "state_groundtruth_estimate0" / "data.csv");

  // Rectification: cam1 relative to cam0 (p_1 = R p_0 + T), both turned to a common orientation.
  const SE3 T_c1_c0 = c1.T_BS.inverse() * c0.T_BS;
  // Coinciding cameras (cam1's sensor.yaml a copy of cam0's): no baseline, nothing to rectify
  // (OpenCV's stereoRectify divides by the translation).
  if (!(T_c1_c0.translation().norm() >= 1e-4))
    throw InputError("import euroc: " + y0.string() + ", " + y1.string() +
                     ": the two cameras coincide (T_BS puts them less than 0.1 mm apart); "
                     "stereo needs cam1 beside cam0 (is one file a copy of the other?)");
  const cv::Size size(c0.width, c0.height);
  cv::Mat R(3, 3, CV_64F), Tv(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    Tv.at<double>(r) = T_c1_c0.translation()(r);
    for (int k = 0; k < 3; ++k) R.at<double>(r, k) = T_c1_c0.linear()(r, k);
  }
  const cv::Mat K0 = intrinsics(c0), K1 = intrinsics(c1);
  const cv::Mat D0(c0.distortion, true), D1(c1.distortion, true);
  cv::Mat R1, R2, P1, P2, Q;
  try {
    cv::stereoRectify(K0, D0, K1, D1, size, R, Tv, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY,
                      opt.alpha, size);
  } catch (const cv::Exception&) {
    throw InputError("import euroc: " + y0.string() + ", " + y1.string() +
                     ": the two cameras cannot be rectified (check T_BS, intrinsics and "
                     "distortion_coefficients)");
  }
  for (const cv::Mat* m : {&R1, &R2, &P1, &P2})
    if (!cv::checkRange(*m))
      throw InputError("import euroc: " + y0.string() + ", " + y1.string() +
                       ": rectifying the two cameras gives non-finite values (check T_BS, "
                       "intrinsics and distortion_coefficients)");
  if (std::abs(P2.at<double>(1, 3)) > std::abs(P2.at<double>(0, 3)))
    throw InputError("import euroc: " + y1.string() +
                     ": cam1 is above or below cam0; only side-by-side stereo is supported");
  Calibration calib;
  calib.stereo.left.width = c0.width, calib.stereo.left.height = c0.height;
  calib.stereo.left.fx = P1.at<double>(0, 0), calib.stereo.left.fy = P1.at<double>(1, 1);
  calib.stereo.left.cx = P1.at<double>(0, 2), calib.stereo.left.cy = P1.at<double>(1, 2);
  calib.stereo.baseline = -P2.at<double>(0, 3) / P2.at<double>(0, 0);
  if (!(calib.stereo.baseline > 0))
    throw InputError("import euroc: " + y1.string() +
                     ": cam1 must be to the right of cam0 (T_BS gives a negative baseline)");
  validate_camera(calib.stereo.left, ConfigCheck("import euroc: the rectified camera of " +
                                                     y0.string() + " and " + y1.string(),
                                                 "rectified."));
  ConfigCheck("import euroc: " + y0.string() + ", " + y1.string() + " T_BS")
      .in_range("baseline", calib.stereo.baseline, 1e-4, 10);
  // p_L = R1 p_cam0, so the rectified left camera in cam0 is (R1^T, 0).
  SE3 T_c0_L = SE3::Identity();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) T_c0_L.linear()(r, k) = R1.at<double>(k, r);
  const SE3 T_B_L = c0.T_BS * T_c0_L;
  calib.T_robot_camera = opt.T_robot_body * T_B_L;
  cv::Mat map0x, map0y, map1x, map1y;
  cv::initUndistortRectifyMap(K0, D0, R1, P1, size, CV_32FC1, map0x, map0y);
  cv::initUndistortRectifyMap(K1, D1, R2, P2, size, CV_32FC1, map1x, map1y);

  // Stereo frames: the timestamps both cameras have and the ground truth covers.
  struct Source {
    uint64_t t;
    std::string left, right;
    SE3 T_R_robot;
  };
  const SE3 T_body_robot = opt.T_robot_body.inverse();
  std::vector<Source> all;
  int dropped = 0;
  for (const auto& [t, name] : list0) {
    const auto r = list1.find(t);
    const auto T_RB = interpolate(gt, t, opt.max_gt_gap_s);
    if (r == list1.end() || !T_RB) {
      ++dropped;
      continue;
    }
    all.push_back({t, name, r->second, *T_RB * T_body_robot});
  }
  if (all.empty())
    throw InputError("import euroc: no image of " + (mav / "cam0" / "data.csv").string() +
                     " has a cam1 image of the same timestamp and ground truth around it");
  const SE3 T_w0_R = Pose2::from_se3(all.front().T_R_robot).to_se3().inverse();
  std::vector<ImportedFrame> frames;
  std::vector<const Source*> picked;
  for (size_t i = static_cast<size_t>(opt.offset); i < all.size();
       i += static_cast<size_t>(opt.stride)) {
    picked.push_back(&all[i]);
    // Levelled: the planar pose in the gravity-aligned world, relative to the first frame's.
    const Pose2 p = Pose2::from_se3(all[i].T_R_robot);
    frames.push_back({static_cast<int>(i), static_cast<double>(all[i].t) * 1e-9,
                      Pose2::from_se3(T_w0_R * p.to_se3())});
  }
  if (frames.empty()) throw InputError("import euroc: offset beyond the last stereo frame");

  ImportSettings set;
  set.format = "euroc";
  set.odometry = opt.odometry;
  set.drift = opt.drift;
  set.right = true;
  const auto rectify = [&](size_t k, const std::string& name) {
    const fs::path l = mav / "cam0" / "data" / picked[k]->left;
    const fs::path r = mav / "cam1" / "data" / picked[k]->right;
    cv::Mat rl, rr;
    cv::remap(read_grey(l, c0, y0), rl, map0x, map0y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::remap(read_grey(r, c1, y1), rr, map1x, map1y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    write_image(out / "left" / name, rl);
    write_image(out / "right" / name, rr);
  };
  nlohmann::json summary{{"source", fs::absolute(src).string()},
                         {"stride", opt.stride},
                         {"offset", opt.offset},
                         {"dropped_frames", dropped},
                         {"rectification_alpha", opt.alpha}};
  ImportReport rep = write_imported_run(out, calib, frames, rectify, set, summary);
  rep.dropped_frames = dropped;
  return rep;
}

}  // namespace retrace
