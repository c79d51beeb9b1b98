#pragma once
// Conversions between ROS 1 messages and Retrace's types. Nothing here decides anything: bad
// messages become empty results with a reason, the caller stops safely.
#include "engine.hpp"
#include "retrace/config/yaml.hpp"
#include "retrace/geometry/camera.hpp"
#include "retrace/sensors/laser.hpp"

#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <nav_msgs/Path.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <visualization_msgs/MarkerArray.h>
#include <xmlrpcpp/XmlRpcValue.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/core.hpp>

#include <optional>
#include <string>

namespace retrace::ros1 {

/// 8-bit grey image from mono8/bgr8/rgb8/bgra8/rgba8 (copied; the message may go away).
/// Empty on a bad message, with the reason in `why`.
cv::Mat to_grey(const sensor_msgs::Image& msg, std::string* why = nullptr);
/// Metric depth (CV_32F, metres) from 32FC1 (metres) or 16UC1 (millimetres); empty when bad.
cv::Mat to_depth(const sensor_msgs::Image& msg, std::string* why = nullptr);
/// mono8 or bgr8 message of an 8-bit image.
sensor_msgs::Image from_image(const cv::Mat& image, const std_msgs::Header& header);

/// Rectified pinhole intrinsics from the projection matrix P; nothing when P is unusable.
std::optional<PinholeCamera> to_pinhole(const sensor_msgs::CameraInfo& info);
/// Stereo baseline (metres) from the right camera's P (Tx = -fx * baseline).
std::optional<double> stereo_baseline(const sensor_msgs::CameraInfo& right);
sensor_msgs::CameraInfo from_pinhole(const PinholeCamera& cam, double baseline_tx_m,
                                     const std_msgs::Header& header);

/// Why a camera info cannot describe rectified images (zero or unusable P, no size, non-zero
/// distortion D); empty when it can.
std::string camera_info_problem(const sensor_msgs::CameraInfo& info);

/// Why a scan's geometry makes no sense (no beams, angles, range_min >= range_max, non-finite
/// limits); empty when it does.
std::string scan_geometry_problem(const sensor_msgs::LaserScan& msg);
/// scan_geometry_problem, or fewer than `min_valid_fraction` of the beams valid. Valid beams are
/// measurements (REP 117): a return, no return (+inf, or beyond range_max) and too close (-inf).
/// NaN, zero, negative ranges and ranges below range_min are not.
std::string scan_problem(const sensor_msgs::LaserScan& msg, double min_valid_fraction);
/// Beam geometry of a scan (the laser's pose comes from TF); nothing when inconsistent.
std::optional<LaserGeometry> to_laser_geometry(const sensor_msgs::LaserScan& msg);
/// Why a scan's geometry `now` is not the repeat's `start` (angles beyond 1e-6 rad, ranges beyond
/// 1e-4 m, another beam count): the repeater keeps the geometry of the repeat's start, so a moved
/// angle_min would rotate obstacles and a lowered range_max make returns free space. Empty when
/// it is the same.
std::string scan_geometry_change(const LaserGeometry& start, const LaserGeometry& now);
/// How long the scan took (scan_time, else time_increment over the beams; 0 when not given).
double scan_duration(const sensor_msgs::LaserScan& msg);
/// Ranges in the library's convention, stamped at the scan's end: a return in [range_min,
/// range_max]; 0 = no return (REP 117's +inf, or a finite range beyond range_max); -inf = too
/// close to measure; NaN = invalid (NaN, zero, negative, below range_min). `mirrored`: the laser
/// is upside down (planar_laser), its beams in reverse order (see mirrored()).
LaserScan to_scan(const sensor_msgs::LaserScan& msg, bool mirrored = false);
/// The inverse of to_scan (REP 117): no return as +inf.
sensor_msgs::LaserScan from_scan(const LaserScan& scan, const LaserGeometry& g,
                                 const std_msgs::Header& header);

/// A laser's mount in the plane of the robot's base.
struct PlanarLaser {
  Pose2 pose;                ///< position, and the direction of the laser's x axis
  bool upside_down = false;  ///< z axis down: a beam at angle a lies at -a (scans read mirrored)
};
/// The laser at `T_base_laser` (frame `frame`) in the base's plane, in `out`; or why it cannot
/// be read as a planar scan: its z axis more than `max_tilt_rad` from the base's +z and -z.
std::string planar_laser(const SE3& T_base_laser, const std::string& frame, PlanarLaser& out,
                         double max_tilt_rad = 10 * M_PI / 180);
/// The geometry of an upside-down laser's scans read mirrored (to_scan(msg, true)): beam j of the
/// reversed scan at angle -(angle_min + (count - 1 - j) increment), counter-clockwise again.
LaserGeometry mirrored(const LaserGeometry& g);

SE3 to_se3(const geometry_msgs::Transform& t);
SE3 to_se3(const geometry_msgs::Pose& p);
geometry_msgs::Transform to_transform(const SE3& T);
geometry_msgs::Pose to_pose(const SE3& T);
geometry_msgs::Pose to_pose(const Pose2& p);
Pose2 to_pose2(const geometry_msgs::Pose& p);

/// The parameter tree as YAML (structs become maps, arrays sequences).
YAML::Node to_yaml(XmlRpc::XmlRpcValue& value);

/// The map as markers in `frame` (the first keyframe's robot base): keyframes, chain, loop edges.
visualization_msgs::MarkerArray map_markers(const MapGeometry& map, const std::string& frame,
                                            const ros::Time& stamp);

}  // namespace retrace::ros1
