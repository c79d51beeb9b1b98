#include "convert.hpp"
#include "retrace/config/yaml.hpp"

#include <sensor_msgs/image_encodings.h>

#include <opencv2/imgproc.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace retrace::ros1 {
namespace enc = sensor_msgs::image_encodings;
namespace {

void set_why(std::string* why, std::string text) {
  if (why) *why = std::move(text);
}

/// Wraps the message's pixels (no copy) after checking the size fields against the data.
cv::Mat wrap(const sensor_msgs::Image& msg, int type, std::string* why) {
  const size_t row = static_cast<size_t>(msg.width) * CV_ELEM_SIZE(type);
  if (msg.width == 0 || msg.height == 0) {
    set_why(why, "empty image");
    return {};
  }
  if (msg.step < row || msg.data.size() < static_cast<size_t>(msg.step) * msg.height) {
    set_why(why, "image data shorter than height * step");
    return {};
  }
  if (msg.is_bigendian && CV_ELEM_SIZE1(type) > 1) {
    set_why(why, "big-endian images are not supported");
    return {};
  }
  return cv::Mat(static_cast<int>(msg.height), static_cast<int>(msg.width), type,
                 const_cast<uint8_t*>(msg.data.data()), msg.step);
}

}  // namespace

cv::Mat to_grey(const sensor_msgs::Image& msg, std::string* why) {
  const std::string& e = msg.encoding;
  cv::Mat out;
  if (e == enc::MONO8 || e == enc::TYPE_8UC1) {
    const cv::Mat m = wrap(msg, CV_8UC1, why);
    if (!m.empty()) out = m.clone();
  } else if (e == enc::BGR8 || e == enc::RGB8) {
    const cv::Mat m = wrap(msg, CV_8UC3, why);
    if (!m.empty()) cv::cvtColor(m, out, e == enc::BGR8 ? cv::COLOR_BGR2GRAY : cv::COLOR_RGB2GRAY);
  } else if (e == enc::BGRA8 || e == enc::RGBA8) {
    const cv::Mat m = wrap(msg, CV_8UC4, why);
    if (!m.empty())
      cv::cvtColor(m, out, e == enc::BGRA8 ? cv::COLOR_BGRA2GRAY : cv::COLOR_RGBA2GRAY);
  } else {
    set_why(why, "unsupported image encoding '" + e + "' (mono8, bgr8, rgb8, bgra8, rgba8)");
  }
  return out;
}

cv::Mat to_depth(const sensor_msgs::Image& msg, std::string* why) {
  cv::Mat out;
  if (msg.encoding == enc::TYPE_32FC1) {
    const cv::Mat m = wrap(msg, CV_32FC1, why);
    if (!m.empty()) out = m.clone();
  } else if (msg.encoding == enc::TYPE_16UC1 || msg.encoding == enc::MONO16) {
    const cv::Mat m = wrap(msg, CV_16UC1, why);
    if (!m.empty()) m.convertTo(out, CV_32F, 1e-3);
  } else {
    set_why(why, "unsupported depth encoding '" + msg.encoding + "' (32FC1 m, 16UC1 mm)");
  }
  return out;
}

sensor_msgs::Image from_image(const cv::Mat& image, const std_msgs::Header& header) {
  sensor_msgs::Image msg;
  msg.header = header;
  msg.height = image.rows;
  msg.width = image.cols;
  msg.encoding = image.channels() == 1 ? enc::MONO8 : enc::BGR8;
  msg.is_bigendian = 0;
  msg.step = image.cols * image.elemSize();
  msg.data.resize(static_cast<size_t>(msg.step) * image.rows);
  for (int r = 0; r < image.rows; ++r)
    std::memcpy(msg.data.data() + static_cast<size_t>(r) * msg.step, image.ptr(r), msg.step);
  return msg;
}

std::optional<PinholeCamera> to_pinhole(const sensor_msgs::CameraInfo& info) {
  PinholeCamera c;
  c.width = static_cast<int>(info.width);
  c.height = static_cast<int>(info.height);
  c.fx = info.P[0], c.fy = info.P[5], c.cx = info.P[2], c.cy = info.P[6];
  const bool finite =
      std::isfinite(c.fx) && std::isfinite(c.fy) && std::isfinite(c.cx) && std::isfinite(c.cy);
  if (!finite || !c.valid()) return std::nullopt;
  return c;
}

std::string camera_info_problem(const sensor_msgs::CameraInfo& info) {
  if (info.width == 0 || info.height == 0)
    return fmt::format("camera info {}x{}: no image size", info.width, info.height);
  if (std::all_of(info.P.begin(), info.P.end(), [](double p) { return p == 0; }))
    return "camera info P is all zero (an uncalibrated camera: calibrate it and publish the "
           "rectified projection)";
  if (!to_pinhole(info))
    return fmt::format(
        "camera info P gives no usable intrinsics (fx {} fy {} cx {} cy {} for {}x{})", info.P[0],
        info.P[5], info.P[2], info.P[6], info.width, info.height);
  for (double d : info.D)
    if (d != 0)
      return "camera info has non-zero distortion D on a rectified topic (image_rect): subscribe "
             "to the rectified images (image_proc) or publish D = 0 for them";
  return {};
}

std::optional<double> stereo_baseline(const sensor_msgs::CameraInfo& right) {
  const double fx = right.P[0], tx = right.P[3];
  if (!(fx > 0) || !std::isfinite(tx) || !(-tx / fx > 0)) return std::nullopt;
  return -tx / fx;
}

sensor_msgs::CameraInfo from_pinhole(const PinholeCamera& cam, double baseline_tx_m,
                                     const std_msgs::Header& header) {
  sensor_msgs::CameraInfo info;
  info.header = header;
  info.width = cam.width;
  info.height = cam.height;
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);
  info.K = {cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {cam.fx, 0, cam.cx, -cam.fx * baseline_tx_m, 0, cam.fy, cam.cy, 0, 0, 0, 1, 0};
  return info;
}

namespace {
/// The scan's beam geometry, counter-clockwise (a laser mounted upside down, or one that scans
/// clockwise, gives a negative increment: its beams are read in reverse).
LaserGeometry geometry_of(const sensor_msgs::LaserScan& msg) {
  LaserGeometry g;
  const auto n = static_cast<double>(msg.ranges.size());
  const bool clockwise = msg.angle_increment < 0;
  g.angle_min = clockwise ? msg.angle_min + msg.angle_increment * (n - 1) : msg.angle_min;
  g.angle_increment = clockwise ? -msg.angle_increment : msg.angle_increment;
  g.count = static_cast<int>(std::min<size_t>(msg.ranges.size(), 1u << 30));
  g.range_min = msg.range_min;
  g.range_max = msg.range_max;
  return g;
}
}  // namespace

std::string scan_geometry_problem(const sensor_msgs::LaserScan& msg) {
  if (msg.ranges.empty()) return "scan has no beams";
  // The library's own check of a laser's geometry, the one laser.csv calibrations get.
  try {
    validate_laser_geometry(geometry_of(msg), ConfigCheck("scan geometry"));
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

namespace {
/// One range of a message as the library reads it (classify_beam, REP 117), but for zero: REP
/// 117 has no "0 = no return" (that is laser.csv's and the library's), so a zero or negative
/// range is no distance, also with range_min 0 (neither a return at the laser nor free).
Beam classify(float r, const sensor_msgs::LaserScan& msg) {
  if (r == 0) return Beam::Unknown;
  LaserGeometry g;
  g.range_min = msg.range_min;
  g.range_max = msg.range_max;
  return classify_beam(r, g);
}
}  // namespace

std::string scan_problem(const sensor_msgs::LaserScan& msg, double min_valid_fraction) {
  if (auto why = scan_geometry_problem(msg); !why.empty()) return why;
  size_t valid = 0;
  for (float r : msg.ranges) valid += classify(r, msg) != Beam::Unknown;
  const size_t n = msg.ranges.size();
  if (static_cast<double>(valid) < min_valid_fraction * static_cast<double>(n))
    return fmt::format(
        "only {} of {} beams valid (returns, no returns and -inf; not NaN, zero or below "
        "range_min {}); at least {:.0f} % needed (scan_min_valid_fraction)",
        valid, n, msg.range_min, 100 * min_valid_fraction);
  return {};
}

std::optional<LaserGeometry> to_laser_geometry(const sensor_msgs::LaserScan& msg) {
  if (!scan_geometry_problem(msg).empty()) return std::nullopt;
  return geometry_of(msg);
}

std::string scan_geometry_change(const LaserGeometry& start, const LaserGeometry& now) {
  constexpr double kRad = 1e-6, kMetre = 1e-4;
  if (start.count != now.count)
    return fmt::format("its beam count changed ({} -> {}) during the repeat", start.count,
                       now.count);
  const struct {
    const char* name;
    double was, is, tolerance;
  } fields[] = {{"angle_min", start.angle_min, now.angle_min, kRad},
                {"angle_increment", start.angle_increment, now.angle_increment, kRad},
                {"range_min", start.range_min, now.range_min, kMetre},
                {"range_max", start.range_max, now.range_max, kMetre}};
  for (const auto& f : fields)
    if (!(std::abs(f.is - f.was) <= f.tolerance))
      return fmt::format("its {} changed ({} -> {}) during the repeat", f.name, f.was, f.is);
  return {};
}

double scan_duration(const sensor_msgs::LaserScan& msg) {
  double d = 0;
  if (std::isfinite(msg.scan_time) && msg.scan_time > 0)
    d = msg.scan_time;
  else if (std::isfinite(msg.time_increment) && msg.time_increment > 0 && msg.ranges.size() > 1)
    d = msg.time_increment * static_cast<double>(msg.ranges.size() - 1);
  return d <= 1.0 ? d : 0;  // a scan takes well under a second; anything else is not a duration
}

LaserScan to_scan(const sensor_msgs::LaserScan& msg, bool mirrored) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  constexpr float kInf = std::numeric_limits<float>::infinity();
  LaserScan s;
  // Drivers stamp a scan at its first beam: it is complete, and as new as it gets, at its end.
  s.time_s = msg.header.stamp.toSec() + scan_duration(msg);
  s.ranges.resize(msg.ranges.size());
  for (size_t i = 0; i < msg.ranges.size(); ++i) {
    const float r = msg.ranges[i];
    switch (classify(r, msg)) {
      case Beam::Return:
        s.ranges[i] = r;
        break;
      case Beam::NoReturn:
        s.ranges[i] = 0.0f;  // free along the beam, up to range_max
        break;
      case Beam::TooClose:
        s.ranges[i] = -kInf;  // an obstacle nearer than range_min
        break;
      case Beam::Unknown:
        s.ranges[i] = kNaN;  // neither an obstacle nor free space
        break;
    }
  }
  // A clockwise scan is read counter-clockwise (geometry_of); an upside-down laser's mirror
  // image reverses the order once more.
  if ((msg.angle_increment < 0) != mirrored) std::reverse(s.ranges.begin(), s.ranges.end());
  return s;
}

sensor_msgs::LaserScan from_scan(const LaserScan& scan, const LaserGeometry& g,
                                 const std_msgs::Header& header) {
  sensor_msgs::LaserScan msg;
  msg.header = header;
  msg.angle_min = static_cast<float>(g.angle_min);
  msg.angle_increment = static_cast<float>(g.angle_increment);
  msg.angle_max = static_cast<float>(g.angle_min + g.angle_increment * (g.count - 1));
  msg.range_min = static_cast<float>(g.range_min);
  msg.range_max = static_cast<float>(g.range_max);
  msg.ranges.resize(scan.ranges.size());
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const float r = scan.ranges[i];
    // REP 117: no return is +inf; too close (-inf) and invalid (NaN) go out as they are.
    msg.ranges[i] = r == 0                   ? std::numeric_limits<float>::infinity()
                    : r > 0 || std::isinf(r) ? r
                                             : std::numeric_limits<float>::quiet_NaN();
  }
  return msg;
}

std::string planar_laser(const SE3& T_base_laser, const std::string& frame, PlanarLaser& out,
                         double max_tilt_rad) {
  const Mat3& R = T_base_laser.linear();
  const double up = std::clamp(R(2, 2), -1.0, 1.0);  // the laser's z axis, on the base's z
  const double tilt = std::acos(std::abs(up));
  if (!(tilt <= max_tilt_rad))
    return fmt::format(
        "the laser frame '{}' is tilted {:.1f} degrees from the base's plane (TF, more than "
        "{:.0f} degrees): its scans cannot be read as planar",
        frame, tilt * 180 / M_PI, max_tilt_rad * 180 / M_PI);
  out.upside_down = up < 0;
  // The laser's x axis in the base: the beam at angle 0, upright or not.
  out.pose = {T_base_laser.translation().x(), T_base_laser.translation().y(),
              std::atan2(R(1, 0), R(0, 0))};
  return {};
}

LaserGeometry mirrored(const LaserGeometry& g) {
  // Upside down, the laser's y axis points to the base's -y: its beam at a lies at -a. Reversed,
  // those angles run counter-clockwise from -(the last beam's angle).
  LaserGeometry m = g;
  m.angle_min = -(g.angle_min + g.angle_increment * (g.count - 1));
  return m;
}

SE3 to_se3(const geometry_msgs::Transform& t) {
  SE3 T = SE3::Identity();
  T.linear() = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Vec3(t.translation.x, t.translation.y, t.translation.z);
  return T;
}

SE3 to_se3(const geometry_msgs::Pose& p) {
  SE3 T = SE3::Identity();
  T.linear() =
      Eigen::Quaterniond(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z)
          .normalized()
          .toRotationMatrix();
  T.translation() = Vec3(p.position.x, p.position.y, p.position.z);
  return T;
}

geometry_msgs::Transform to_transform(const SE3& T) {
  geometry_msgs::Transform t;
  const Eigen::Quaterniond q(T.linear());
  t.translation.x = T.translation().x(), t.translation.y = T.translation().y();
  t.translation.z = T.translation().z();
  t.rotation.w = q.w(), t.rotation.x = q.x(), t.rotation.y = q.y(), t.rotation.z = q.z();
  return t;
}

geometry_msgs::Pose to_pose(const SE3& T) {
  const geometry_msgs::Transform t = to_transform(T);
  geometry_msgs::Pose p;
  p.position.x = t.translation.x, p.position.y = t.translation.y, p.position.z = t.translation.z;
  p.orientation = t.rotation;
  return p;
}

geometry_msgs::Pose to_pose(const Pose2& p2) {
  geometry_msgs::Pose p;
  p.position.x = p2.x, p.position.y = p2.y;
  p.orientation.w = std::cos(p2.yaw / 2), p.orientation.z = std::sin(p2.yaw / 2);
  return p;
}

Pose2 to_pose2(const geometry_msgs::Pose& p) {
  const auto& q = p.orientation;
  // Yaw of the rotation (robots move in the plane; roll and pitch are ignored).
  const double yaw = std::atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
  return {p.position.x, p.position.y, yaw};
}

YAML::Node to_yaml(XmlRpc::XmlRpcValue& v) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return YAML::Node(static_cast<bool>(v));
    case XmlRpc::XmlRpcValue::TypeInt:
      return YAML::Node(static_cast<int>(v));
    case XmlRpc::XmlRpcValue::TypeDouble:
      return YAML::Node(static_cast<double>(v));
    case XmlRpc::XmlRpcValue::TypeString:
      return YAML::Node(static_cast<std::string>(v));
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node n(YAML::NodeType::Sequence);
      for (int i = 0; i < v.size(); ++i) n.push_back(to_yaml(v[i]));
      return n;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node n(YAML::NodeType::Map);
      for (auto& [key, value] : v) n[key] = to_yaml(value);
      return n;
    }
    default:
      return YAML::Node();
  }
}

visualization_msgs::MarkerArray map_markers(const MapGeometry& map, const std::string& frame,
                                            const ros::Time& stamp) {
  std::vector<geometry_msgs::Point> positions;
  for (const Vec3& t : map.keyframes) {
    geometry_msgs::Point p;
    p.x = t.x(), p.y = t.y(), p.z = t.z();
    positions.push_back(p);
  }
  auto marker = [&](int id, const char* ns, int type, float r, float g, float b) {
    visualization_msgs::Marker m;
    m.header.frame_id = frame;
    m.header.stamp = stamp;
    m.ns = ns;
    m.id = id;
    m.type = type;
    m.action = visualization_msgs::Marker::ADD;
    m.frame_locked = true;  // follow the map frame as new matches move it
    m.pose.orientation.w = 1;
    m.color.r = r, m.color.g = g, m.color.b = b, m.color.a = 1;
    return m;
  };
  visualization_msgs::MarkerArray out;
  auto kf = marker(0, "keyframes", visualization_msgs::Marker::SPHERE_LIST, 0.1f, 0.7f, 0.1f);
  kf.scale.x = kf.scale.y = kf.scale.z = 0.08;
  kf.points = positions;
  auto chain = marker(1, "chain", visualization_msgs::Marker::LINE_STRIP, 0.1f, 0.5f, 0.1f);
  chain.scale.x = 0.02;
  chain.points = positions;
  auto loops = marker(2, "loops", visualization_msgs::Marker::LINE_LIST, 0.9f, 0.2f, 0.9f);
  loops.scale.x = 0.02;
  for (const auto& [a, b] : map.loops) {
    if (a >= positions.size() || b >= positions.size()) continue;
    loops.points.push_back(positions[a]);
    loops.points.push_back(positions[b]);
  }
  out.markers = {kf, chain};
  if (!loops.points.empty()) out.markers.push_back(loops);
  return out;
}

}  // namespace retrace::ros1
