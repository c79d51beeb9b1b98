#include "retrace/datasets/tum_import.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/io/images.hpp"
#include "retrace/io/run_dir.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

namespace retrace {
namespace fs = std::filesystem;

PinholeCamera tum_freiburg3_camera() {
  PinholeCamera K;
  K.width = 640, K.height = 480;
  K.fx = 535.4, K.fy = 539.2, K.cx = 320.1, K.cy = 247.6;
  return K;
}

namespace {

struct Stamped {
  double t;
  std::string file;
};

/// "timestamp filename" lines, '#' comments skipped.
std::vector<Stamped> read_list(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError("import tum: missing " + file.string());
  std::vector<Stamped> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    Stamped s;
    if (!(ss >> s.t >> s.file) || !std::isfinite(s.t))
      throw InputError("import tum: " + file.string() + " line " + std::to_string(lineno) +
                       ": expected 'timestamp filename'");
    if (out.size() >= kMaxRunFrames)
      throw InputError("import tum: " + file.string() + " line " + std::to_string(lineno) +
                       ": more than " + std::to_string(kMaxRunFrames) + " images");
    out.push_back(s);
  }
  if (out.empty()) throw InputError("import tum: " + file.string() + " lists no images");
  return out;
}

struct StampedPose {
  double t;
  SE3 T_w_c;
};

/// "timestamp tx ty tz qx qy qz qw" lines.
std::vector<StampedPose> read_tum_ground_truth(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError("import tum: missing " + file.string() + " (odometry needs it)");
  std::vector<StampedPose> out;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(ss >> t >> x >> y >> z >> qx >> qy >> qz >> qw))
      throw InputError("import tum: " + file.string() + " line " + std::to_string(lineno) +
                       ": expected 'timestamp tx ty tz qx qy qz qw'");
    for (double v : {t, x, y, z})
      if (!std::isfinite(v) || std::abs(v) > 1e10)
        throw InputError("import tum: " + file.string() + " line " + std::to_string(lineno) +
                         ": time and position must be finite (and within 1e10)");
    if (out.size() >= kMaxRunFrames)
      throw InputError("import tum: " + file.string() + " line " + std::to_string(lineno) +
                       ": more than " + std::to_string(kMaxRunFrames) + " poses");
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!(std::abs(q.norm() - 1) < 1e-3))
      throw InputError("import tum: " + file.string() + " line " + std::to_string(lineno) +
                       ": the quaternion is not of unit length");
    SE3 T = SE3::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Vec3(x, y, z);
    out.push_back({t, T});
  }
  std::sort(out.begin(), out.end(),
            [](const StampedPose& a, const StampedPose& b) { return a.t < b.t; });
  return out;
}

/// Index of the entry nearest in time, or -1 when none is within `max_dt`.
template <class T>
int nearest(const std::vector<T>& v, double t, double max_dt) {
  const auto it =
      std::lower_bound(v.begin(), v.end(), t, [](const T& a, double b) { return a.t < b; });
  int best = -1;
  double best_dt = max_dt;
  for (auto c : {it, it == v.begin() ? it : std::prev(it)})
    if (c != v.end() && std::abs(c->t - t) <= best_dt)
      best = static_cast<int>(c - v.begin()), best_dt = std::abs(c->t - t);
  return best;
}

}  // namespace

ImportReport import_tum(const fs::path& src, const fs::path& out, const TumImportOptions& opt) {
  if (opt.stride < 1 || opt.offset < 0)
    throw InputError("import tum: stride must be >= 1 and offset >= 0");
  check_import_options(opt.drift, "import tum");
  ConfigCheck("import tum: option", "--").in_range("depth-scale", opt.depth_per_metre, 1, 1e6);
  if (opt.odometry == ImportOdometry::Vision)
    throw InputError("import tum: --odometry vo needs stereo images; TUM RGB-D has depth only");
  check_writable_dir(out, "import output folder");
  const auto rgb = read_list(src / "rgb.txt");
  auto depth = read_list(src / "depth.txt");
  std::sort(depth.begin(), depth.end(),
            [](const Stamped& a, const Stamped& b) { return a.t < b.t; });
  const auto gt = read_tum_ground_truth(src / "groundtruth.txt");
  // Associate each colour image with the nearest depth image and ground-truth pose.
  struct Frame {
    const Stamped* rgb;
    const Stamped* depth;
    SE3 T_w_c;
  };
  std::vector<Frame> frames;
  for (const auto& r : rgb) {
    const int d = nearest(depth, r.t, opt.max_time_difference_s);
    const int g = nearest(gt, r.t, opt.max_time_difference_s);
    if (d >= 0 && g >= 0) frames.push_back({&r, &depth[d], gt[g].T_w_c});
  }
  std::vector<Frame> picked;
  for (size_t i = static_cast<size_t>(opt.offset); i < frames.size();
       i += static_cast<size_t>(opt.stride))
    picked.push_back(frames[i]);
  if (picked.empty())
    throw InputError("import tum: no colour image of " + (src / "rgb.txt").string() +
                     " has a depth image and a ground-truth pose within " +
                     std::to_string(opt.max_time_difference_s) + " s");

  Calibration calib;
  calib.stereo.left = opt.camera;
  calib.stereo.baseline = 0;  // depth, not stereo
  calib.T_robot_camera = opt.T_robot_camera;
  const fs::path first = src / picked.front().rgb->file;
  const std::optional<cv::Size> size = image_header_size(first);
  if (!size) throw InputError("import tum: cannot read " + first.string() + " (not a PNG or JPEG)");
  check_image_dimensions(size->width, size->height, "import tum: " + first.string());
  calib.stereo.left.width = size->width, calib.stereo.left.height = size->height;
  validate_camera(calib.stereo.left,
                  ConfigCheck("import tum: options for images of " + std::to_string(size->width) +
                                  "x" + std::to_string(size->height),
                              "--"));

  const SE3 T_c0_w = picked.front().T_w_c.inverse();
  std::vector<ImportedFrame> frames_out;
  for (size_t k = 0; k < picked.size(); ++k)
    frames_out.push_back({static_cast<int>(k), picked[k].rgb->t,
                          planar_robot_pose(T_c0_w * picked[k].T_w_c, opt.T_robot_camera)});
  ImportSettings set;
  set.format = "tum";
  set.odometry = opt.odometry;
  set.drift = opt.drift;
  set.depth = true;
  const auto convert = [&](size_t k, const std::string& name) {
    const auto read = [&](const std::string& f, int flags) {
      try {
        return read_image(src / f, flags, size, first.string() + "'s size");
      } catch (const InputError& e) {
        throw InputError(std::string("import tum: ") + e.what());
      }
    };
    const cv::Mat colour = read(picked[k].rgb->file, cv::IMREAD_UNCHANGED);
    const cv::Mat raw = read(picked[k].depth->file, cv::IMREAD_ANYDEPTH);
    if (raw.type() != CV_16U)
      throw InputError("import tum: " + picked[k].depth->file + " is not a 16-bit depth PNG");
    cv::Mat mm;
    raw.convertTo(mm, CV_16U, 1000.0 / opt.depth_per_metre);
    write_image(out / "left" / name, colour);
    write_image(out / "depth" / name, mm);
  };
  ImportReport rep = write_imported_run(out, calib, frames_out, convert, set,
                                        {{"source", fs::absolute(src).string()}});
  rep.dropped_frames = static_cast<int>(rgb.size() - frames.size());
  return rep;
}

}  // namespace retrace
