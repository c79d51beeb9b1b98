#include "retrace/io/run_dir.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/io/images.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>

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

/// The fields of one JSON object of a file: unknown keys are errors with the closest known key,
/// and every value is checked for its type, naming the file and the field.
class JsonObject {
 public:
  JsonObject(const json& j, const std::string& file, std::string prefix,
             const std::vector<std::string>& known)
      : j_(j), file_(file), prefix_(std::move(prefix)) {
    if (!j.is_object())
      throw InputError(file_ + ": " + (prefix_.empty() ? "the file" : "'" + path() + "'") +
                       " must be a JSON object of keys and values, not " + j.type_name());
    for (const auto& [key, v] : j.items()) {
      if (std::find(known.begin(), known.end(), key) != known.end()) continue;
      const std::string hint = closest_key(key, known);
      throw InputError(file_ + ": unknown key '" + prefix_ + key + "'" +
                       (hint.empty() ? "" : " (did you mean '" + prefix_ + hint + "'?)"));
    }
  }
  bool has(const char* key) const { return j_.contains(key); }
  const json& at(const char* key) const {
    if (!j_.contains(key)) throw InputError(file_ + ": '" + prefix_ + key + "' is missing");
    return j_.at(key);
  }
  double number(const char* key) const { return as_number(at(key), prefix_ + key); }
  double number(const char* key, double def) const { return has(key) ? number(key) : def; }
  /// An integer read as a number first: a cast of an out-of-range float would be undefined.
  int integer(const char* key, double lo, double hi) const {
    const double v = number(key);
    if (!(v >= lo && v <= hi) || v != std::floor(v))
      throw InputError(file_ + ": '" + prefix_ + key + "' must be an integer in [" +
                       std::to_string(static_cast<long long>(lo)) + ", " +
                       std::to_string(static_cast<long long>(hi)) + "], not " + text(at(key)));
    return static_cast<int>(v);
  }
  std::vector<double> numbers(const char* key, size_t n) const {
    const json& a = at(key);
    if (!a.is_array() || a.size() != n)
      throw InputError(file_ + ": '" + prefix_ + key + "' must be a list of " + std::to_string(n) +
                       " numbers, not " + text(a));
    std::vector<double> v;
    for (size_t i = 0; i < n; ++i)
      v.push_back(as_number(a[i], prefix_ + key + "[" + std::to_string(i) + "]"));
    return v;
  }

 private:
  std::string path() const { return prefix_.substr(0, prefix_.size() - 1); }
  static std::string text(const json& v) {
    std::string s = v.dump();
    if (s.size() > 40) s = s.substr(0, 37) + "...";
    return std::string(v.type_name()) + " " + s;
  }
  double as_number(const json& v, const std::string& name) const {
    if (!v.is_number())
      throw InputError(file_ + ": '" + name + "' must be a number, not " + text(v));
    return v.get<double>();
  }
  const json& j_;
  const std::string& file_;
  std::string prefix_;
};

}  // namespace

void validate_camera(const PinholeCamera& cam, const ConfigCheck& c) {
  c.in_range("width", cam.width, 1, kMaxImageSide);
  c.in_range("height", cam.height, 1, kMaxImageSide);
  check_image_dimensions(cam.width, cam.height,
                         c.context() + ": '" + c.name("width") + "' x '" + c.name("height") + "'");
  // The field of view these give: 2 atan(w / 2 fx) between 2.9 and 157 degrees.
  const double side = std::max(cam.width, cam.height);
  c.in_range("fx", cam.fx, 0.1 * side, 20 * side);
  c.in_range("fy", cam.fy, 0.1 * side, 20 * side);
  if (!(cam.fy <= 2 * cam.fx && cam.fx <= 2 * cam.fy))
    c.fail("fy", "(" + std::to_string(cam.fy) + ") must be within a factor of 2 of 'fx' (" +
                     std::to_string(cam.fx) + "): pixels are close to square");
  c.in_range("cx", cam.cx, 0, cam.width);
  c.in_range("cy", cam.cy, 0, cam.height);
}

Calibration load_calibration(const fs::path& path) {
  const std::string file = path.string();
  const std::string text = read_text_file(path, "calibration file", kMaxCalibrationBytes);
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(file + ": not valid JSON (at byte " + std::to_string(e.byte) + ")");
  }
  Calibration c;
  const JsonObject root(j, file, "", {"camera", "T_robot_camera", "laser"});
  const JsonObject cam(root.at("camera"), file, "camera.",
                       {"width", "height", "fx", "fy", "cx", "cy", "baseline"});
  auto& K = c.stereo.left;
  K.width = cam.integer("width", 1, kMaxImageSide);
  K.height = cam.integer("height", 1, kMaxImageSide);
  K.fx = cam.number("fx"), K.fy = cam.number("fy");
  K.cx = cam.number("cx"), K.cy = cam.number("cy");
  c.stereo.baseline = cam.number("baseline", 0.0);
  const ConfigCheck cam_check(file, "camera.");
  validate_camera(K, cam_check);
  cam_check.in_range("baseline", c.stereo.baseline, 0, 10);
  const auto T = root.numbers("T_robot_camera", 16);
  for (size_t i = 0; i < T.size(); ++i)
    ConfigCheck(file).finite(("T_robot_camera[" + std::to_string(i) + "]").c_str(), T[i]);
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) c.T_robot_camera.matrix()(r, k) = T[r * 4 + k];
  for (int r = 0; r < 3; ++r)
    ConfigCheck(file).in_range(("T_robot_camera[" + std::to_string(r * 4 + 3) + "]").c_str(),
                               T[r * 4 + 3], -100, 100);
  if (root.has("laser")) {
    const JsonObject l(
        root.at("laser"), file, "laser.",
        {"angle_min", "angle_increment", "count", "range_min", "range_max", "T_robot_laser"});
    auto& g = c.laser;
    g.angle_min = l.number("angle_min");
    g.angle_increment = l.number("angle_increment");
    g.count = l.integer("count", 1, 100000);
    g.range_min = l.number("range_min");
    g.range_max = l.number("range_max");
    const auto p = l.numbers("T_robot_laser", 3);
    g.T_robot_laser = {p[0], p[1], p[2]};
    validate_laser_geometry(g, ConfigCheck(file, "laser."));
  }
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
  errno = 0;  // what a failing write below leaves is the reason given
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
  // A full disk (or a file size limit) shows at the frame it happens, not after the whole drive.
  check_streams();
}

void RunDirWriter::check_streams() const {
  const int err = errno;
  for (const auto& [stream, name] :
       {std::pair<const std::ofstream*, const char*>{&files_->frames, "frames.csv"},
        {&files_->laser, "laser.csv"}})
    if (!*stream)
      throw InputError("failed writing " + (dir_ / name).string() + ": " +
                       (err == ENOSPC ? std::string("no space left on the device")
                        : err != 0    ? std::string(std::strerror(err))
                                      : std::string("write error (disk full?)")));
}

void RunDirWriter::close() {
  if (!files_) return;
  errno = 0;
  files_->frames.flush();
  files_->laser.flush();
  check_streams();
}

namespace {

/// Cells of a CSV line, split in place (no copy of a long line into a vector of strings); a
/// trailing '\r' dropped, spaces around cells trimmed.
class CsvCells {
 public:
  explicit CsvCells(std::string_view line) : rest_(line) {
    if (!rest_.empty() && rest_.back() == '\r') rest_.remove_suffix(1);
    done_ = rest_.empty();
  }
  /// The next cell, or false at the end of the line.
  bool next(std::string_view& cell) {
    if (done_) return false;
    const size_t comma = rest_.find(',');
    cell = rest_.substr(0, comma);
    if (comma == std::string_view::npos)
      done_ = true;
    else
      rest_.remove_prefix(comma + 1);
    while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.remove_prefix(1);
    while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t')) cell.remove_suffix(1);
    return true;
  }

 private:
  std::string_view rest_;
  bool done_ = false;
};

/// A number of a cell: strtod over the whole cell (inf and nan spelt out are numbers).
bool parse_number(std::string_view s, double& v) {
  if (s.empty() || s.size() > 64) return false;
  char buf[72];
  std::memcpy(buf, s.data(), s.size());
  buf[s.size()] = 0;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(buf, &end);
  if (end != buf + s.size()) return false;
  if (errno == ERANGE && std::abs(v) > 1) v = v > 0 ? HUGE_VAL : -HUGE_VAL;  // overflow: inf
  return true;
}

std::string cell_text(std::string_view s) {
  return s.size() > 40 ? std::string(s.substr(0, 37)) + "..." : std::string(s);
}

/// A finite number, or InputError naming the file, line and column.
double to_double(std::string_view s, const std::string& where, const std::string& column,
                 bool allow_non_finite = false) {
  double v = 0;
  if (!parse_number(s, v) || (!allow_non_finite && !std::isfinite(v)))
    throw InputError(where + ": bad number '" + cell_text(s) + "' for column " + column +
                     (allow_non_finite ? "" : " (a finite number)"));
  return v;
}

constexpr double kMaxFrameIndex = 99999999;  // image names have (at least) six digits

/// The column names of a CSV header line; unknown, repeated or missing names are errors.
std::vector<std::string> header_columns(const std::string& line, const std::string& file,
                                        const std::vector<std::string>& known,
                                        const std::vector<std::string>& required) {
  std::vector<std::string> cols;
  CsvCells cells(line);
  std::string_view cell;
  while (cells.next(cell)) {
    if (cols.size() > known.size())
      throw InputError(file + " line 1: more columns than the " + std::to_string(known.size()) +
                       " known ones");
    const std::string name(cell);
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      const std::string hint = closest_key(name, known);
      std::string all;
      for (const auto& k : known) all += (all.empty() ? "" : ",") + k;
      throw InputError(file + " line 1: unknown column '" + cell_text(cell) + "'" +
                       (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                       "; the header names the columns, of " + all);
    }
    if (std::find(cols.begin(), cols.end(), name) != cols.end())
      throw InputError(file + " line 1: column '" + name + "' named twice");
    cols.push_back(name);
  }
  for (const auto& r : required)
    if (std::find(cols.begin(), cols.end(), r) == cols.end())
      throw InputError(file + " line 1: the header has no column '" + r +
                       "' (the first line names the columns: index,time_s,...)");
  return cols;
}

/// Opens a run directory's CSV file, refusing a folder, device, FIFO or symbolic-link loop.
std::ifstream open_csv(const fs::path& file, const std::string& what) {
  check_input_file(file, what, std::numeric_limits<uintmax_t>::max());
  std::ifstream in(file);
  if (!in) throw InputError("cannot read " + what + " " + file.string());
  return in;
}

}  // namespace

RunDir::RunDir(const fs::path& dir) : dir_(dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw InputError("run directory " + dir.string() +
                     (ec && ec.value() == ELOOP ? " is a loop of symbolic links"
                      : fs::exists(dir, ec)     ? " is not a folder"
                                                : " does not exist"));
  calib_ = load_calibration(dir / "calibration.json");
  read_frames();
  has_right_ = fs::exists(dir / "right" / image_name(frames_.front().index), ec);
  has_depth_ = fs::exists(dir / "depth" / image_name(frames_.front().index), ec);
  if (fs::exists(fs::symlink_status(dir / "laser.csv", ec))) read_laser();
}

void RunDir::read_frames() {
  const fs::path path = dir_ / "frames.csv";
  const std::string file = path.string();
  std::ifstream in = open_csv(path, "frames file");
  static const std::vector<std::string> known{"index",    "time_s", "odom_x", "odom_y",
                                              "odom_yaw", "gt_x",   "gt_y",   "gt_yaw"};
  std::string line;
  if (!std::getline(in, line)) throw InputError(file + " is empty (no header, no frames)");
  const auto cols =
      header_columns(line, file, known, {"index", "time_s", "odom_x", "odom_y", "odom_yaw"});
  const auto has = [&](const char* c) {
    return std::find(cols.begin(), cols.end(), c) != cols.end();
  };
  const int gt_columns = has("gt_x") + has("gt_y") + has("gt_yaw");
  if (gt_columns != 0 && gt_columns != 3)
    throw InputError(file + " line 1: ground truth needs all of gt_x, gt_y, gt_yaw, or none");
  int lineno = 1;
  std::vector<std::string_view> cells(cols.size());
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line == "\r") continue;
    const std::string where = file + " line " + std::to_string(lineno);
    if (frames_.size() >= kMaxRunFrames)
      throw InputError(where + ": more than " + std::to_string(kMaxRunFrames) +
                       " frames; split the run into pieces");
    CsvCells split(line);
    size_t n = 0;
    std::string_view cell;
    while (split.next(cell)) {
      if (n == cols.size())
        throw InputError(where + ": more cells than the header's " + std::to_string(cols.size()) +
                         " columns");
      cells[n++] = cell;
    }
    // Cells missing at the end of a row are empty (allowed for the optional ground truth).
    for (size_t k = n; k < cols.size(); ++k) {
      if (cols[k].rfind("gt_", 0) != 0)
        throw InputError(where + ": " + std::to_string(n) + " cells, the header names " +
                         std::to_string(cols.size()) + " columns (no " + cols[k] + ")");
      cells[k] = {};
    }
    FrameRecord r;
    double gt[3] = {0, 0, 0};
    int gt_given = 0;
    double odom[3] = {0, 0, 0};
    for (size_t k = 0; k < cols.size(); ++k) {
      const std::string& c = cols[k];
      if (c == "index") {
        const double index = to_double(cells[k], where, c);
        if (index < 0 || index > kMaxFrameIndex || index != std::floor(index))
          throw InputError(where + ": index must be an integer in [0, 99999999], not '" +
                           cell_text(cells[k]) + "'");
        r.index = static_cast<int>(index);
      } else if (c == "time_s") {
        r.time_s = to_double(cells[k], where, c);
      } else if (c.rfind("odom_", 0) == 0) {
        // Non-finite odometry (a dropout of the source) is read, then skipped by teach, counted.
        const double v = to_double(cells[k], where, c, true);
        if (std::isfinite(v) && std::abs(v) > kMaxCoordinate)
          throw InputError(where + ": " + c + " " + cell_text(cells[k]) + " is beyond +-" +
                           std::to_string(static_cast<int>(kMaxCoordinate)) + " m");
        odom[c == "odom_x" ? 0 : c == "odom_y" ? 1 : 2] = v;
      } else if (!cells[k].empty()) {
        const double v = to_double(cells[k], where, c);
        if (std::abs(v) > kMaxCoordinate)
          throw InputError(where + ": " + c + " " + cell_text(cells[k]) + " is beyond +-" +
                           std::to_string(static_cast<int>(kMaxCoordinate)) + " m");
        gt[c == "gt_x" ? 0 : c == "gt_y" ? 1 : 2] = v;
        ++gt_given;
      }
    }
    if (gt_given != 0 && gt_given != 3)
      throw InputError(where + ": gt_x, gt_y, gt_yaw must be all given or all empty");
    r.odom = {odom[0], odom[1], odom[2]};
    if (gt_given == 3) r.ground_truth = Pose2{gt[0], gt[1], gt[2]};
    if (!frames_.empty() && r.index <= frames_.back().index)
      throw InputError(where + ": index " + std::to_string(r.index) +
                       " does not follow the previous frame's " +
                       std::to_string(frames_.back().index) + " (indices increase)");
    if (!r.odom.finite()) ++non_finite_odometry_;  // skipped by teach, counted
    frames_.push_back(r);
  }
  if (in.bad()) throw InputError("cannot read " + file + ": read error");
  if (frames_.empty()) throw InputError(file + " has no frames (a header only)");
}

void RunDir::read_laser() {
  const fs::path path = dir_ / "laser.csv";
  const std::string file = path.string();
  std::ifstream in = open_csv(path, "laser file");
  std::string line;
  if (!std::getline(in, line)) throw InputError(file + " is empty (no header, no scans)");
  // The header: index and time_s by name, then the ranges ("ranges..." or range_0, range_1, ...).
  int index_col = -1, time_col = -1, col = 0;
  {
    CsvCells cells(line);
    std::string_view cell;
    while (cells.next(cell) && col < 2) {
      if (cell == "index")
        index_col = col;
      else if (cell == "time_s")
        time_col = col;
      else
        throw InputError(file + " line 1: column " + std::to_string(col + 1) + " is '" +
                         cell_text(cell) + "'; the header starts with index and time_s");
      ++col;
    }
    if (index_col < 0 || time_col < 0)
      throw InputError(file + " line 1: the header must name index and time_s, then the ranges");
  }
  const size_t count = static_cast<size_t>(calib_.laser.count);
  const std::string count_field = (dir_ / "calibration.json").string() + " laser.count";
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line == "\r") continue;
    const std::string where = file + " line " + std::to_string(lineno);
    if (scans_.size() >= frames_.size())
      throw InputError(where + ": more scans than frames.csv's " + std::to_string(frames_.size()) +
                       " frames");
    CsvCells cells(line);
    std::string_view cell;
    LaserScan s;
    s.ranges.reserve(count);
    int k = 0;
    while (cells.next(cell)) {
      if (k == index_col) {
        const double index = to_double(cell, where, "index");
        if (index != frames_[scans_.size()].index)
          throw InputError(where + ": index " + cell_text(cell) + ", but frames.csv row " +
                           std::to_string(scans_.size() + 1) + " is frame " +
                           std::to_string(frames_[scans_.size()].index) +
                           " (one scan per frame, in the same order)");
      } else if (k == time_col) {
        s.time_s = to_double(cell, where, "time_s");
      } else {
        if (s.ranges.size() == count)
          throw InputError(where + ": more than the " + std::to_string(count) + " ranges of " +
                           count_field);
        double r = 0;
        if (!parse_number(cell, r))
          throw InputError(where + ": bad number '" + cell_text(cell) + "' for range " +
                           std::to_string(s.ranges.size()));
        // nan, inf and negative ranges are unknown beams (never free space), 0 no return. inf
        // stays unknown, as this format has always said, though ROS reads +inf as no return.
        s.ranges.push_back(!std::isfinite(r) || r < 0 ? NAN
                                                      : static_cast<float>(std::min(r, 1e30)));
      }
      ++k;
    }
    if (s.ranges.size() != count)
      throw InputError(where + ": " + std::to_string(s.ranges.size()) + " ranges, " + count_field +
                       " is " + std::to_string(count));
    scans_.push_back(std::move(s));
  }
  if (in.bad()) throw InputError("cannot read " + file + ": read error");
  if (!scans_.empty() && scans_.size() != frames_.size())
    throw InputError(file + " has " + std::to_string(scans_.size()) + " scans for " +
                     std::to_string(frames_.size()) + " frames");
}

namespace {
/// Image `i` of a run with its header checked against the calibration before decoding.
cv::Mat load_checked(const RunDir& run, const fs::path& p, int flags, int i) {
  const auto& cam = run.calibration().stereo.left;
  try {
    return read_image(p, flags, cv::Size(cam.width, cam.height),
                      (run.path() / "calibration.json").string() + " camera.width x camera.height");
  } catch (const ImageSizeError& e) {
    throw ImageSizeError(std::string(e.what()) + " (frame " +
                         std::to_string(run.frames().at(i).index) + ")");
  }
}
}  // namespace

fs::path RunDir::left_path(int i) const {
  return dir_ / "left" / image_name(frames_.at(i).index);
}
fs::path RunDir::right_path(int i) const {
  return dir_ / "right" / image_name(frames_.at(i).index);
}
cv::Mat RunDir::left(int i) const {
  return load_checked(*this, left_path(i), cv::IMREAD_GRAYSCALE, i);
}
fs::path RunDir::depth_path(int i) const {
  return dir_ / "depth" / image_name(frames_.at(i).index);
}
cv::Mat RunDir::depth(int i) const {
  const fs::path p = depth_path(i);
  const cv::Mat d = load_checked(*this, p, cv::IMREAD_ANYDEPTH, i);
  if (d.type() != CV_16U)
    throw InputError("depth image " + p.string() +
                     " is not a 16-bit PNG of millimetres (one channel)");
  cv::Mat m;
  d.convertTo(m, CV_32F, 1e-3);
  return m;
}

cv::Mat RunDir::right(int i) const {
  return load_checked(*this, right_path(i), cv::IMREAD_GRAYSCALE, i);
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

void check_run_images(const RunDir& run) {
  const auto& f = run.frames();
  size_t missing = 0;
  fs::path first;
  const char* folder = run.has_right() ? "right" : run.has_depth() ? "depth" : nullptr;
  for (size_t i = 0; i < f.size(); ++i) {
    std::error_code ec;
    const fs::path l = run.left_path(static_cast<int>(i));
    const fs::path o = folder ? run.path() / folder / image_name(f[i].index) : fs::path();
    const bool has = fs::is_regular_file(l, ec) && (o.empty() || fs::is_regular_file(o, ec));
    if (has) continue;
    if (missing++ == 0) first = fs::is_regular_file(l, ec) ? o : l;
  }
  if (missing * 2 > f.size())
    throw InputError("run directory " + run.path().string() + ": " + std::to_string(missing) +
                     " of " + std::to_string(f.size()) +
                     " frames have no image file (first missing: " + first.string() +
                     "); frames.csv does not describe these images");
}

void check_run_for_repeat(const RunDir& run, const TeachInputLimits& limits) {
  check_times(run);
  check_odometry_jumps(run, limits);
  check_run_images(run);
}

void check_run_for_teach(const RunDir& run, const TeachInputLimits& limits) {
  check_extrinsics(run);
  check_baseline(run);
  check_times(run);
  check_odometry_jumps(run, limits);
  check_run_images(run);
}

}  // namespace retrace
