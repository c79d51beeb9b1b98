#include "retrace/datasets/kitti_import.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/io/run_dir.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace retrace {
namespace fs = std::filesystem;

SE3 kitti_T_robot_camera() {
  SE3 T = SE3::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.translation() = Vec3(0, 0, 1.65);
  return T;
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
  std::vector<std::string> names;  ///< "P0", "P1" from the tags, or "row N"
  std::string line;
  int lineno = 0;
  while (std::getline(in, line) && rows.size() < 2) {
    ++lineno;
    std::stringstream ss(line);
    std::string tok, name = "row " + std::to_string(rows.size() + 1);
    std::vector<double> v;
    while (ss >> tok) {
      if (tok.back() == ':') {  // "P0:" tag
        name = tok.substr(0, tok.size() - 1);
        continue;
      }
      size_t used = 0;
      try {
        v.push_back(std::stod(tok, &used));
      } catch (...) {
        used = 0;
      }
      if (used != tok.size())
        throw InputError("import kitti: " + file.string() + " line " + std::to_string(lineno) +
                         ": bad number '" + tok.substr(0, 40) + "' in " + name +
                         " (a 3x4 projection matrix, 12 numbers)");
    }
    if (!v.empty()) rows.push_back(v), names.push_back(name);
  }
  if (rows.size() < 2 || rows[0].size() != 12 || rows[1].size() != 12)
    throw InputError("import kitti: " + file.string() +
                     " needs two 3x4 projection matrices (P0, P1), 12 numbers each");
  const auto shown = [](double v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  StereoCamera cam;
  cam.left.fx = rows[0][0], cam.left.cx = rows[0][2];
  cam.left.fy = rows[0][5], cam.left.cy = rows[0][6];
  if (!(cam.left.fx > 0) || !std::isfinite(cam.left.fx))
    throw InputError("import kitti: " + file.string() + ": " + names[0] +
                     " fx (its first number) is " + shown(cam.left.fx) + "; it must be positive");
  if (!(rows[1][0] > 0) || !std::isfinite(rows[1][0]))
    throw InputError("import kitti: " + file.string() + ": " + names[1] +
                     " fx (its first number) is " + shown(rows[1][0]) + "; it must be positive");
  cam.baseline = -rows[1][3] / rows[1][0];
  if (!(cam.baseline > 0) || !std::isfinite(cam.baseline))
    throw InputError("import kitti: " + file.string() + ": " + names[1] +
                     "[3] (its fourth number) is " + shown(rows[1][3]) +
                     "; it must be -fx * baseline, negative (cam1 to the right "
                     "of cam0)");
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
    if (!is_finite(T) || T.translation().cwiseAbs().maxCoeff() > kMaxCoordinate)
      throw InputError("import kitti: " + file.string() + " line " + std::to_string(lineno) +
                       ": non-finite pose, or a position beyond 1e6 m");
    if (out.size() >= kMaxRunFrames)
      throw InputError("import kitti: " + file.string() + " line " + std::to_string(lineno) +
                       ": more than " + std::to_string(kMaxRunFrames) + " poses");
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
  std::string tok;
  while (in >> tok) {
    double v = 0;
    try {
      size_t used = 0;
      v = std::stod(tok, &used);
      if (used != tok.size()) throw std::invalid_argument(tok);
    } catch (const std::exception&) {
      throw InputError("import kitti: " + file.string() + ": bad time '" + tok.substr(0, 40) +
                       "' (time " + std::to_string(t.size() + 1) + ", seconds)");
    }
    if (!std::isfinite(v))
      throw InputError("import kitti: " + file.string() + ": time " + std::to_string(t.size() + 1) +
                       " is not finite");
    if (t.size() > n) break;  // more times than images: reported below
    t.push_back(v);
  }
  if (t.size() != n)
    throw InputError("import kitti: " + file.string() + " has " + std::to_string(t.size()) +
                     " times for " + std::to_string(n) + " images");
  return t;
}

}  // namespace

ImportReport import_kitti(const fs::path& src, const fs::path& out, const KittiImportOptions& opt) {
  if (opt.stride < 1 || opt.offset < 0)
    throw InputError("import kitti: stride must be >= 1 and offset >= 0");
  check_import_options(opt.drift, "import kitti");
  ConfigCheck("import kitti: option", "--").in_range("rate", opt.rate_hz, 0.01, 10000);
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
  const fs::path first = s.left_dir / s.names.front();
  const std::optional<cv::Size> size = image_header_size(first);
  if (!size) throw InputError("import kitti: cannot read " + first.string() + " (not a PNG)");
  check_image_dimensions(size->width, size->height, "import kitti: " + first.string());
  calib.stereo.left.width = size->width, calib.stereo.left.height = size->height;
  validate_camera(
      calib.stereo.left,
      ConfigCheck("import kitti: " + (src / "calib.txt").string() + " (P0, for images of " +
                      std::to_string(size->width) + "x" + std::to_string(size->height) + ")",
                  "P0."));
  ConfigCheck("import kitti: " + (src / "calib.txt").string() + " P1")
      .in_range("baseline", calib.stereo.baseline, 1e-4, 10);

  // Ground truth of every source frame (world = robot frame at source frame 0), odometry over
  // the imported frames only: what a robot driving just those frames would have measured.
  // Frame indices and image names are the source's.
  std::vector<size_t> picked;
  std::vector<ImportedFrame> frames;
  for (size_t i = static_cast<size_t>(opt.offset); i < s.names.size();
       i += static_cast<size_t>(opt.stride)) {
    picked.push_back(i);
    frames.push_back(
        {static_cast<int>(i), times[i], planar_robot_pose(poses[i], opt.T_robot_camera)});
  }
  if (frames.empty()) throw InputError("import kitti: offset beyond the last image");
  ImportSettings set;
  set.format = "kitti";
  set.odometry = opt.odometry;
  set.drift = opt.drift;
  set.right = true;
  // Copied byte for byte: KITTI images are already rectified 8-bit PNGs.
  const auto copy = [&](size_t k, const std::string& name) {
    const size_t i = picked[k];
    for (const fs::path& p : {s.left_dir / s.names[i], s.right_dir / s.names[i]})
      if (image_header_size(p) != size)
        throw InputError("import kitti: " + p.string() + " is not a PNG of " +
                         std::to_string(size->width) + "x" + std::to_string(size->height) +
                         " like " + first.string());
    fs::copy_file(s.left_dir / s.names[i], out / "left" / name,
                  fs::copy_options::overwrite_existing);
    fs::copy_file(s.right_dir / s.names[i], out / "right" / name,
                  fs::copy_options::overwrite_existing);
  };
  return write_imported_run(
      out, calib, frames, copy, set,
      {{"source", fs::absolute(src).string()}, {"stride", opt.stride}, {"offset", opt.offset}});
}

}  // namespace retrace
