#include "retrace/io/run_dir.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/io/images.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

namespace retrace {
namespace fs = std::filesystem;
using nlohmann::json;

std::string image_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06d.png", index);
  return buf;
}

void save_calibration(const fs::path& file, const Calibration& c) {
  json j;
  const auto& cam = c.stereo.left;
  j["camera"] = {{"width", cam.width},
                 {"height", cam.height},
                 {"fx", cam.fx},
                 {"fy", cam.fy},
                 {"cx", cam.cx},
                 {"cy", cam.cy},
                 {"baseline", c.stereo.baseline}};
  std::vector<double> T(16);
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) T[r * 4 + k] = c.T_robot_camera.matrix()(r, k);
  j["T_robot_camera"] = T;
  const auto& l = c.laser;
  j["laser"] = {{"angle_min", l.angle_min},
                {"angle_increment", l.angle_increment},
                {"count", l.count},
                {"range_min", l.range_min},
                {"range_max", l.range_max},
                {"T_robot_laser", {l.T_robot_laser.x, l.T_robot_laser.y, l.T_robot_laser.yaw}}};
  write_text_file(file, j.dump(2) + "\n");
}

namespace {
/// An integer field read as a number first: a cast of an out-of-range float would be undefined.
int json_int(const json& j, const char* key, const fs::path& file) {
  const double v = j.at(key).get<double>();
  if (!(v >= -1e9 && v <= 1e9) || v != std::floor(v))
    throw InputError("calibration " + file.string() + ": '" + key + "' must be an integer");
  return static_cast<int>(v);
}
}  // namespace

Calibration load_calibration(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError("missing calibration file " + file.string());
  Calibration c;
  try {
    json j = json::parse(in);
    auto& cam = j.at("camera");
    c.stereo.left.width = json_int(cam, "width", file);
    c.stereo.left.height = json_int(cam, "height", file);
    c.stereo.left.fx = cam.at("fx");
    c.stereo.left.fy = cam.at("fy");
    c.stereo.left.cx = cam.at("cx");
    c.stereo.left.cy = cam.at("cy");
    c.stereo.baseline = cam.value("baseline", 0.0);
    auto T = j.at("T_robot_camera").get<std::vector<double>>();
    if (T.size() != 16) throw InputError("T_robot_camera must have 16 entries");
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) c.T_robot_camera.matrix()(r, k) = T[r * 4 + k];
    if (j.contains("laser")) {
      auto& l = j["laser"];
      c.laser.angle_min = l.at("angle_min");
      c.laser.angle_increment = l.at("angle_increment");
      c.laser.count = json_int(l, "count", file);
      c.laser.range_min = l.at("range_min");
      c.laser.range_max = l.at("range_max");
      auto p = l.at("T_robot_laser").get<std::vector<double>>();
      if (p.size() == 3) c.laser.T_robot_laser = {p[0], p[1], p[2]};
    }
  } catch (const json::exception& e) {
    throw InputError("bad calibration file " + file.string() + ": " + e.what());
  }
  if (!c.stereo.left.valid() || !is_finite(c.T_robot_camera))
    throw InputError("calibration " + file.string() +
                     ": camera width, height, fx, fy must be positive and finite, cx, cy and "
                     "T_robot_camera finite");
  if (c.stereo.left.width > 100000 || c.stereo.left.height > 100000)
    throw InputError("calibration " + file.string() + ": camera width or height beyond 100000");
  if (!std::isfinite(c.stereo.baseline) || c.stereo.baseline < 0)
    throw InputError("calibration " + file.string() + ": camera.baseline must be finite and >= 0");
  const auto& l = c.laser;
  if (l.count < 0 || l.count > 100000)
    throw InputError("calibration " + file.string() + ": laser count must be in [0, 100000]");
  for (double v : {l.angle_min, l.angle_increment, l.range_min, l.range_max, l.T_robot_laser.x,
                   l.T_robot_laser.y, l.T_robot_laser.yaw})
    if (!std::isfinite(v))
      throw InputError("calibration " + file.string() + ": laser geometry must be finite");
  return c;
}

struct RunDirWriter::Files {
  std::ofstream frames, laser;
};

RunDirWriter::RunDirWriter(const fs::path& dir, const Calibration& calib, bool with_right)
    : dir_(dir), with_right_(with_right), files_(std::make_unique<Files>()) {
  std::error_code ec;
  fs::create_directories(dir / "left", ec);
  if (!ec && with_right) fs::create_directories(dir / "right", ec);
  if (ec) throw InputError("cannot create run directory " + dir.string() + ": " + ec.message());
  save_calibration(dir / "calibration.json", calib);
  files_->frames.open(dir / "frames.csv");
  files_->laser.open(dir / "laser.csv");
  if (!files_->frames || !files_->laser) throw InputError("cannot write into " + dir.string());
  files_->frames << "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n";
  files_->laser << "index,time_s,ranges...\n";
  files_->frames.precision(9);
  files_->laser.precision(5);
}

RunDirWriter::~RunDirWriter() {
  if (files_) {  // no throwing from a destructor: close() reports errors to its callers
    files_->frames.flush();
    files_->laser.flush();
  }
}

void RunDirWriter::add(const FrameRecord& rec, const cv::Mat& left, const cv::Mat& right,
                       const LaserScan& scan, const cv::Mat& depth) {
  const std::string name = image_name(rec.index);
  const auto write_image = [&](const char* folder, const cv::Mat& img) {
    const fs::path p = dir_ / folder / name;
    retrace::write_image(p, img);
  };
  write_image("left", left);
  if (with_right_ && !right.empty()) write_image("right", right);
  if (!depth.empty()) {
    std::error_code ec;
    fs::create_directories(dir_ / "depth", ec);  // a failure shows in the write below
    cv::Mat mm;
    depth.convertTo(mm, CV_16U, 1000.0);  // saturates beyond 65 m
    write_image("depth", mm);
  }
  auto& f = files_->frames;
  f << rec.index << ',' << rec.time_s << ',' << rec.odom.x << ',' << rec.odom.y << ','
    << rec.odom.yaw;
  if (rec.ground_truth)
    f << ',' << rec.ground_truth->x << ',' << rec.ground_truth->y << ',' << rec.ground_truth->yaw;
  else
    f << ",,,";
  f << '\n';
  auto& l = files_->laser;
  l << rec.index << ',' << scan.time_s;
  for (float r : scan.ranges) l << ',' << r;
  l << '\n';
  ++frames_;
}

void RunDirWriter::close() {
  if (!files_) return;
  files_->frames.flush();
  files_->laser.flush();
  if (!files_->frames || !files_->laser)
    throw InputError("failed writing frames.csv or laser.csv in " + dir_.string() +
                     " (disk full?)");
}

namespace {
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}
/// A finite number, or InputError naming the file, line and column.
double to_double(const std::string& s, const std::string& where, const char* column,
                 bool allow_non_finite = false) {
  double v = 0;
  size_t n = 0;
  try {
    v = std::stod(s, &n);
  } catch (...) {
    n = 0;
  }
  if (n == 0 || (!allow_non_finite && !std::isfinite(v)))
    throw InputError("bad number '" + s + "' for " + column + " in " + where);
  return v;
}

constexpr double kMaxFrameIndex = 99999999;  // image names have (at least) six digits
}  // namespace

RunDir::RunDir(const fs::path& dir) : dir_(dir) {
  if (!fs::is_directory(dir)) throw InputError("run directory " + dir.string() + " does not exist");
  calib_ = load_calibration(dir / "calibration.json");
  std::ifstream in(dir / "frames.csv");
  if (!in) throw InputError("missing " + (dir / "frames.csv").string());
  std::string line;
  std::getline(in, line);
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    auto c = split_csv(line);
    const std::string where = (dir / "frames.csv").string() + " line " + std::to_string(lineno);
    if (c.size() < 5) throw InputError("too few columns in " + where);
    FrameRecord r;
    const double index = to_double(c[0], where, "index");
    if (index < 0 || index > kMaxFrameIndex || index != std::floor(index))
      throw InputError("index must be an integer in [0, 99999999] in " + where);
    r.index = static_cast<int>(index);
    r.time_s = to_double(c[1], where, "time_s");
    // Non-finite odometry (a dropout of the source) is read, then skipped by teach and counted.
    r.odom = {to_double(c[2], where, "odom_x", true), to_double(c[3], where, "odom_y", true),
              to_double(c[4], where, "odom_yaw", true)};
    if (!r.odom.finite()) ++non_finite_odometry_;  // skipped by teach, counted
    if (c.size() >= 8 && !c[5].empty())
      r.ground_truth = Pose2{to_double(c[5], where, "gt_x"), to_double(c[6], where, "gt_y"),
                             to_double(c[7], where, "gt_yaw")};
    frames_.push_back(r);
  }
  if (frames_.empty()) throw InputError("run directory " + dir.string() + " has no frames");
  has_right_ = fs::exists(dir / "right" / image_name(frames_.front().index));
  has_depth_ = fs::exists(dir / "depth" / image_name(frames_.front().index));
  std::ifstream lin(dir / "laser.csv");
  if (lin) {
    std::getline(lin, line);
    int laser_line = 1;
    while (std::getline(lin, line)) {
      ++laser_line;
      if (line.empty()) continue;
      const std::string where =
          (dir / "laser.csv").string() + " line " + std::to_string(laser_line);
      auto c = split_csv(line);
      LaserScan s;
      if (c.size() >= 2) s.time_s = to_double(c[1], where, "time_s");
      for (size_t k = 2; k < c.size(); ++k) {
        // "inf" is how many drivers say "no return"; this format says 0.
        double r = 0;
        try {
          r = std::stod(c[k]);
        } catch (const std::out_of_range&) {
          r = 0;
        } catch (...) {
          throw InputError("bad number '" + c[k] + "' for range " + std::to_string(k - 2) + " in " +
                           where);
        }
        // nan/inf are unknown beams (never free space), 0 or less no return.
        s.ranges.push_back(!std::isfinite(r) ? std::numeric_limits<float>::quiet_NaN()
                           : r > 0           ? static_cast<float>(r)
                                             : 0.f);
      }
      scans_.push_back(std::move(s));
    }
    if (!scans_.empty() && scans_.size() != frames_.size())
      throw InputError("laser.csv has " + std::to_string(scans_.size()) + " scans for " +
                       std::to_string(frames_.size()) + " frames");
  }
}

static cv::Mat load_grey(const fs::path& p) {
  cv::Mat img = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
  if (img.empty()) throw InputError("cannot read image " + p.string());
  return img;
}

fs::path RunDir::left_path(int i) const {
  return dir_ / "left" / image_name(frames_.at(i).index);
}
fs::path RunDir::right_path(int i) const {
  return dir_ / "right" / image_name(frames_.at(i).index);
}
cv::Mat RunDir::left(int i) const {
  return load_grey(left_path(i));
}
cv::Mat RunDir::depth(int i) const {
  const fs::path p = dir_ / "depth" / image_name(frames_.at(i).index);
  cv::Mat d = cv::imread(p.string(), cv::IMREAD_ANYDEPTH);
  if (d.empty() || d.type() != CV_16U) throw InputError("cannot read depth image " + p.string());
  cv::Mat m;
  d.convertTo(m, CV_32F, 1e-3);
  return m;
}

cv::Mat RunDir::right(int i) const {
  return load_grey(right_path(i));
}

namespace {

void check_extrinsics(const RunDir& run) {
  const std::string file = (run.path() / "calibration.json").string();
  const SE3& T = run.calibration().T_robot_camera;
  const Mat3 R = T.linear();
  const Eigen::RowVector4d last = T.matrix().row(3);
  if (!is_finite(T) || (R.transpose() * R - Mat3::Identity()).norm() > 1e-3 ||
      R.determinant() < 0 || (last - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw InputError(file + ": T_robot_camera is not a rigid transform (its 3x3 part must be a " +
                     "rotation, its last row 0 0 0 1)");
  if (T.matrix().isIdentity(1e-9))
    throw InputError(file +
                     ": T_robot_camera is the identity, which points the camera's optical axis "
                     "(z) up; the camera (x right, y down, z forward) must be mapped into the "
                     "robot frame (x forward, y left, z up)");
}

void check_baseline(const RunDir& run) {
  if (!run.has_right()) return;  // depth runs need no baseline
  const double b = run.calibration().stereo.baseline;
  if (!(b > 0) || !std::isfinite(b))
    throw InputError((run.path() / "calibration.json").string() +
                     ": camera.baseline is missing, zero or negative (" + std::to_string(b) +
                     " m); stereo needs the right camera's offset along the left camera's x");
}

void check_times(const RunDir& run) {
  const auto& f = run.frames();
  for (size_t i = 1; i < f.size(); ++i)
    if (!(f[i].time_s > f[i - 1].time_s))
      throw InputError((run.path() / "frames.csv").string() + " line " + std::to_string(i + 2) +
                       " (frame " + std::to_string(f[i].index) + "): time_s " +
                       std::to_string(f[i].time_s) +
                       (f[i].time_s == f[i - 1].time_s ? " duplicates" : " is before") +
                       " the previous frame's " + std::to_string(f[i - 1].time_s));
}

void check_odometry_jumps(const RunDir& run, const TeachInputLimits& lim) {
  const auto& f = run.frames();
  std::vector<double> steps;
  std::vector<size_t> at;
  for (size_t i = 1; i < f.size(); ++i) {
    if (!f[i].odom.finite() || !f[i - 1].odom.finite()) continue;
    steps.push_back(std::hypot(f[i].odom.x - f[i - 1].odom.x, f[i].odom.y - f[i - 1].odom.y));
    at.push_back(i);
  }
  if (steps.size() < 3) return;
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double limit = std::max(lim.min_jump_m, lim.max_jump_factor * sorted[sorted.size() / 2]);
  for (size_t k = 0; k < steps.size(); ++k)
    if (steps[k] > limit) {
      const size_t i = at[k];
      throw InputError((run.path() / "frames.csv").string() + " line " + std::to_string(i + 2) +
                       " (frame " + std::to_string(f[i].index) + "): odom_x/odom_y jump " +
                       std::to_string(steps[k]) + " m from the previous frame in " +
                       std::to_string(f[i].time_s - f[i - 1].time_s) + " s (median step " +
                       std::to_string(sorted[sorted.size() / 2]) +
                       " m): frames out of order or odometry reset");
    }
}

}  // namespace

void check_run_for_teach(const RunDir& run, const TeachInputLimits& limits) {
  check_extrinsics(run);
  check_baseline(run);
  check_times(run);
  check_odometry_jumps(run, limits);
}

void check_image_size(const cv::Mat& img, const RunDir& run, int i, const fs::path& file) {
  const auto& cam = run.calibration().stereo.left;
  if (img.cols == cam.width && img.rows == cam.height) return;
  throw InputError(file.string() + " (frame " + std::to_string(run.frames().at(i).index) +
                   "): image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                   ", calibration.json camera.width x camera.height is " +
                   std::to_string(cam.width) + "x" + std::to_string(cam.height));
}

}  // namespace retrace
