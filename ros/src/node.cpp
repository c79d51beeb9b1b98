#include "node.hpp"

#include "convert.hpp"

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Path.h>
#include <visualization_msgs/MarkerArray.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

namespace retrace::ros1 {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::Idle:
      return "idle";
    case Mode::Teaching:
      return "teaching";
    case Mode::Repeating:
      return "repeating";
    case Mode::Paused:
      return "paused";
    case Mode::Finished:
      return "finished";
  }
  return "?";
}

namespace {

bool reply(std_srvs::Trigger::Response& res, bool ok, std::string message) {
  res.success = ok;
  res.message = std::move(message);
  if (ok)
    ROS_INFO("%s", res.message.c_str());
  else
    ROS_WARN("%s", res.message.c_str());
  return true;
}

/// Sensor ages are measured from the messages' stamps: receipt times would depend on when this
/// process last saw the clock (in simulation /clock arrives on its own connection).
ros::Time stamp_or_now(const ros::Time& stamp) {
  return stamp.isZero() ? ros::Time::now() : stamp;
}

Pose2 interpolate(const Pose2& a, const Pose2& b, double f) {
  const double dyaw = std::remainder(b.yaw - a.yaw, 2 * M_PI);
  return {a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.yaw + f * dyaw};
}

}  // namespace

RetraceNode::RetraceNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, ros::CallbackQueue& processing,
                         Engine& engine)
    : engine_(engine),
      cfg_(engine.settings()),
      nh_(nh),
      pnh_(pnh),
      proc_nh_(nh),
      proc_pnh_(pnh),
      tf_listener_(tf_buffer_) {
  proc_nh_.setCallbackQueue(&processing);
  proc_pnh_.setCallbackQueue(&processing);
  // Safety path (global queue): odometry, scans, watchdog.
  odom_sub_ =
      nh_.subscribe("odom", 50, &RetraceNode::on_odom, this, ros::TransportHints().tcpNoDelay());
  scan_sub_ =
      nh_.subscribe("scan", 5, &RetraceNode::on_scan, this, ros::TransportHints().tcpNoDelay());
  right_info_sub_ = nh_.subscribe("camera/right/camera_info", 2, &RetraceNode::on_right_info, this);
  watchdog_ = nh_.createTimer(ros::Duration(1.0 / std::max(1.0, cfg_.watchdog_rate_hz)),
                              &RetraceNode::on_watchdog, this);
  // Processing path: images and services.
  left_sub_.subscribe(proc_nh_, "camera/left/image_raw", 2);
  second_sub_.subscribe(proc_nh_,
                        cfg_.use_depth ? "camera/depth/image_raw" : "camera/right/image_raw", 2);
  info_sub_.subscribe(proc_nh_, "camera/left/camera_info", 2);
  sync_ = std::make_unique<message_filters::Synchronizer<SyncPolicy>>(SyncPolicy(6), left_sub_,
                                                                      second_sub_, info_sub_);
  sync_->setMaxIntervalDuration(ros::Duration(cfg_.sync_slop_s));
  sync_->registerCallback(&RetraceNode::on_frame, this);

  cmd_pub_ = nh_.advertise<geometry_msgs::Twist>("cmd_vel", 5);
  diag_pub_ = nh_.advertise<diagnostic_msgs::DiagnosticArray>("diagnostics", 20);
  goals_pub_ = pnh_.advertise<nav_msgs::Path>("goals", 2);
  route_pub_ = pnh_.advertise<nav_msgs::Path>("route", 2, true);
  map_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("map", 1, true);
  matched_pub_ = pnh_.advertise<geometry_msgs::PoseStamped>("matched_keyframe", 2);
  services_ = {proc_pnh_.advertiseService("teach/start", &RetraceNode::teach_start, this),
               proc_pnh_.advertiseService("teach/stop", &RetraceNode::teach_stop, this),
               proc_pnh_.advertiseService("repeat/start", &RetraceNode::repeat_start, this),
               proc_pnh_.advertiseService("repeat/pause", &RetraceNode::repeat_pause, this),
               proc_pnh_.advertiseService("repeat/stop", &RetraceNode::repeat_stop, this)};
}

// ---------------------------------------------------------------- safety path (global queue)

void RetraceNode::on_odom(const nav_msgs::Odometry::ConstPtr& msg) {
  const Pose2 p = to_pose2(msg->pose.pose);
  {
    std::lock_guard lock(mutex_);
    if (!odom_.empty() && msg->header.stamp < odom_.back().first)
      odom_.clear();  // time jumped back
    odom_.emplace_back(msg->header.stamp, p);
    while (odom_.size() > 400) odom_.pop_front();
    // A non-finite pose is kept (the repeater stops on it) but does not count as fresh.
    if (p.finite()) odom_stamp_ = stamp_or_now(msg->header.stamp);
  }
  sensors_cv_.notify_all();
}

void RetraceNode::on_scan(const sensor_msgs::LaserScan::ConstPtr& msg) {
  auto geometry = to_laser_geometry(*msg);
  auto scan = std::make_shared<const LaserScan>(to_scan(*msg));
  {
    std::lock_guard lock(mutex_);
    if (!geometry) {
      ROS_WARN_THROTTLE(5, "scan with inconsistent geometry ignored");
      return;
    }
    if (scan_geometry_ && scan_geometry_->count != geometry->count) {
      ROS_WARN_THROTTLE(5, "scan beam count changed (%d -> %d): ignored", scan_geometry_->count,
                        geometry->count);
      return;
    }
    scan_geometry_ = geometry;
    laser_frame_from_msg_ = msg->header.frame_id;
    scan_ = std::move(scan);
    scan_stamp_ = stamp_or_now(msg->header.stamp);
  }
  sensors_cv_.notify_all();
}

void RetraceNode::on_right_info(const Info::ConstPtr& msg) {
  const auto b = stereo_baseline(*msg);
  std::lock_guard lock(mutex_);
  if (b) baseline_ = b;
}

std::string RetraceNode::stale_sensor(const ros::Time& now) const {
  auto age = [&](const ros::Time& t) { return t.isZero() ? 1e9 : (now - t).toSec(); };
  if (age(scan_stamp_) > cfg_.scan_timeout_s)
    return fmt::format("laser scan stale ({:.2f} s > {:.2f} s): stopped", age(scan_stamp_),
                       cfg_.scan_timeout_s);
  if (age(odom_stamp_) > cfg_.odom_timeout_s)
    return fmt::format("odometry stale ({:.2f} s > {:.2f} s): stopped", age(odom_stamp_),
                       cfg_.odom_timeout_s);
  if (age(image_stamp_) > cfg_.image_timeout_s)
    return fmt::format("camera images stale ({:.2f} s > {:.2f} s): stopped", age(image_stamp_),
                       cfg_.image_timeout_s);
  return {};
}

void RetraceNode::on_watchdog(const ros::TimerEvent&) {
  std::string why;
  {
    std::lock_guard lock(mutex_);
    if (mode_ != Mode::Repeating) return;
    why = stale_sensor(ros::Time::now());
    if (why.empty() && !watchdog_reason_.empty()) ROS_INFO("sensors fresh again: resuming");
    if (!why.empty() && watchdog_reason_.empty()) ROS_WARN("%s", why.c_str());
    watchdog_reason_ = why;
  }
  if (why.empty()) return;
  publish_command(0, 0, why);
  publish_status(ros::Time::now(), nullptr, why, false);
}

void RetraceNode::stop_robot(const std::string& why) {
  publish_command(0, 0, why);
}

// ---------------------------------------------------------------- processing path

std::optional<SE3> RetraceNode::lookup(const std::string& target, const std::string& source) {
  try {
    const auto t = tf_buffer_.lookupTransform(target, source, ros::Time(0), ros::Duration(0.2));
    const SE3 T = to_se3(t.transform);
    if (is_finite(T)) return T;
  } catch (const tf2::TransformException& e) {
    ROS_WARN_THROTTLE(5, "TF %s -> %s: %s", target.c_str(), source.c_str(), e.what());
  }
  return std::nullopt;
}

std::string RetraceNode::calibration(StereoCamera& stereo, SE3& T_robot_camera) {
  if (!camera_) return "no camera info received yet (camera/left/camera_info with images)";
  stereo.left = *camera_;
  {
    std::lock_guard lock(mutex_);
    if (!cfg_.use_depth && !baseline_)
      return "no stereo baseline yet (camera/right/camera_info with P[3] = -fx * baseline)";
    if (baseline_) stereo.baseline = *baseline_;
  }
  const std::string frame = cfg_.camera_frame.empty() ? camera_frame_from_msg_ : cfg_.camera_frame;
  const auto T = lookup(cfg_.base_frame, frame);
  if (!T) return "no TF from " + cfg_.base_frame + " to the camera frame '" + frame + "'";
  T_robot_camera = *T;
  return {};
}

std::string RetraceNode::laser_geometry(LaserGeometry& g) {
  std::string frame;
  {
    std::lock_guard lock(mutex_);
    if (!scan_geometry_) return "no laser scan received yet";
    g = *scan_geometry_;
    frame = cfg_.laser_frame.empty() ? laser_frame_from_msg_ : cfg_.laser_frame;
  }
  const auto T = lookup(cfg_.base_frame, frame);
  if (!T) return "no TF from " + cfg_.base_frame + " to the laser frame '" + frame + "'";
  g.T_robot_laser = Pose2::from_se3(*T);
  return {};
}

std::optional<Pose2> RetraceNode::odom_at(const ros::Time& stamp, bool need_scan) {
  std::unique_lock lock(mutex_);
  // In simulation (and on robots with a slow laser driver) the scan and odometry of an image's
  // instant may arrive just after it: wait a little for them.
  sensors_cv_.wait_for(lock, std::chrono::duration<double>(cfg_.sensor_wait_s), [&] {
    const bool odom_ok = !odom_.empty() && odom_.back().first >= stamp;
    const bool scan_ok = !need_scan || (scan_ && scan_->time_s >= stamp.toSec() - 1e-6);
    return odom_ok && scan_ok;
  });
  if (odom_.empty()) return std::nullopt;
  if (stamp >= odom_.back().first) {
    if ((stamp - odom_.back().first).toSec() > cfg_.odom_timeout_s) return std::nullopt;
    return odom_.back().second;
  }
  if (stamp <= odom_.front().first) return odom_.front().second;
  const auto after =
      std::find_if(odom_.begin(), odom_.end(), [&](const auto& o) { return o.first >= stamp; });
  const auto before = std::prev(after);
  const double span = (after->first - before->first).toSec();
  const double f = span > 0 ? (stamp - before->first).toSec() / span : 1.0;
  return interpolate(before->second, after->second, f);
}

void RetraceNode::on_frame(const Image::ConstPtr& left, const Image::ConstPtr& second,
                           const Info::ConstPtr& info) {
  const ros::Time stamp = left->header.stamp;
  {
    std::lock_guard lock(mutex_);
    image_stamp_ = stamp_or_now(stamp);
  }
  if (const auto cam = to_pinhole(*info)) {
    camera_ = cam;
    camera_frame_from_msg_ =
        info->header.frame_id.empty() ? left->header.frame_id : info->header.frame_id;
  }
  Mode mode;
  {
    std::lock_guard lock(mutex_);
    mode = mode_;
  }
  if (mode == Mode::Idle || mode == Mode::Finished) {
    publish_status(stamp, mode == Mode::Finished ? &last_out_ : nullptr, last_why_, true);
    return;
  }
  if (mode == Mode::Paused) {
    publish_command(0, 0, "paused");
    publish_status(stamp, nullptr, "paused", true);
    return;
  }
  std::string why;
  cv::Mat grey = to_grey(*left, &why), other;
  if (!grey.empty() && camera_ && (grey.cols != camera_->width || grey.rows != camera_->height)) {
    why = "image size differs from the camera info";
    grey.release();
  }
  if (grey.empty()) ROS_WARN_THROTTLE(2, "left image unusable: %s", why.c_str());
  other = cfg_.use_depth ? to_depth(*second, &why) : to_grey(*second, &why);
  if (!other.empty() && other.size() != grey.size()) other.release();
  const auto odom = odom_at(stamp, mode == Mode::Repeating);
  if (mode == Mode::Teaching) {
    EngineFrame f;
    f.left = grey;
    (cfg_.use_depth ? f.depth : f.right) = other;
    // No odometry at this instant: a non-finite pose makes the teacher skip (and count) the frame.
    f.odom = odom.value_or(Pose2{NAN, NAN, NAN});
    f.time_s = stamp.toSec();
    teach_frame(std::move(f));
    publish_status(stamp, nullptr, odom ? "" : "no odometry at the image's stamp", true);
    return;
  }
  repeat_frame(grey, cfg_.use_depth ? cv::Mat() : other, odom.value_or(Pose2{NAN, NAN, NAN}),
               stamp);
}

void RetraceNode::teach_frame(EngineFrame frame) {
  // One frame of delay: the newest frame is held back so that the last one of the drive can be
  // given to the teacher as the final frame (always a keyframe) when teaching stops.
  if (pending_teach_frame_ && engine_.teach_add(*pending_teach_frame_, false)) {
    nav_msgs::Path path;
    path.header.frame_id = cfg_.odom_frame;
    path.header.stamp = ros::Time(frame.time_s);
    for (const Pose2& p : teach_path_) {
      geometry_msgs::PoseStamped ps;
      ps.header = path.header;
      ps.pose = to_pose(p);
      path.poses.push_back(ps);
    }
    route_pub_.publish(path);
  }
  if (frame.odom.finite() &&
      (teach_path_.empty() ||
       std::hypot(frame.odom.x - teach_path_.back().x, frame.odom.y - teach_path_.back().y) > 0.05))
    teach_path_.push_back(frame.odom);
  pending_teach_frame_ = std::move(frame);
}

void RetraceNode::repeat_frame(const cv::Mat& left, const cv::Mat& right, const Pose2& odom,
                               const ros::Time& stamp) {
  std::shared_ptr<const LaserScan> scan;
  std::string stale;
  {
    std::lock_guard lock(mutex_);
    stale = stale_sensor(ros::Time::now());
    // A stale scan is not given to the repeater: without a scan it stops safely.
    if (stale.rfind("laser", 0) != 0) scan = scan_;
  }
  EngineFrame in;
  in.left = left;
  in.right = right;
  in.odom = odom;
  in.scan = scan.get();
  in.time_s = stamp.toSec();
  const EngineOutput out = engine_.repeat_step(in);
  last_out_ = out;
  std::string why = stale;  // a stale sensor overrides whatever the repeater says
  if (out.finished) {
    if (why.empty()) why = out.message.empty() ? out.status : out.message;
    std::lock_guard lock(mutex_);
    mode_ = Mode::Finished;
  }
  publish_command(out.v, out.w, why);
  if (why.empty() && out.v == 0 && out.w == 0) why = out.message;  // standing still: say why
  last_why_ = why;
  publish_status(stamp, &out, why, true);
  if (out.matched_o) publish_match(out, stamp);
  publish_goals(out, stamp);
}

// ---------------------------------------------------------------- services

bool RetraceNode::teach_start(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  Mode mode;
  {
    std::lock_guard lock(mutex_);
    mode = mode_;
  }
  if (mode == Mode::Teaching) return reply(res, false, "already teaching");
  if (mode == Mode::Repeating || mode == Mode::Paused)
    return reply(res, false, "repeating: call repeat/stop first");
  StereoCamera stereo;
  SE3 T_r_c;
  if (const auto why = calibration(stereo, T_r_c); !why.empty())
    return reply(res, false, "cannot teach: " + why);
  engine_.teach_start(stereo, T_r_c);
  pending_teach_frame_.reset();
  teach_path_.clear();
  {
    std::lock_guard lock(mutex_);
    mode_ = Mode::Teaching;
  }
  last_why_.clear();
  return reply(res, true,
               fmt::format("teaching: camera {}x{} fx {:.1f}, baseline {:.3f} m", stereo.left.width,
                           stereo.left.height, stereo.left.fx, stereo.baseline));
}

bool RetraceNode::teach_stop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  {
    std::lock_guard lock(mutex_);
    if (mode_ != Mode::Teaching) return reply(res, false, "not teaching");
    mode_ = Mode::Idle;
  }
  std::string message;
  MapGeometry geometry;
  try {
    if (pending_teach_frame_) engine_.teach_add(*pending_teach_frame_, true);
    pending_teach_frame_.reset();
    message = engine_.teach_finish(cfg_.map_path, geometry);
  } catch (const std::exception& e) {
    return reply(res, false, std::string("teach failed: ") + e.what());
  }
  // Stamp zero: viewers place the latched map with the newest odom -> map transform.
  map_pub_.publish(map_markers(geometry, cfg_.map_frame, ros::Time(0)));
  return reply(res, true, message);
}

bool RetraceNode::repeat_start(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  {
    std::lock_guard lock(mutex_);
    if (mode_ == Mode::Paused) {
      mode_ = Mode::Repeating;
      return reply(res, true, "repeat resumed");
    }
    if (mode_ == Mode::Teaching) return reply(res, false, "teaching: call teach/stop first");
    if (mode_ == Mode::Repeating) return reply(res, false, "already repeating");
  }
  StereoCamera stereo;
  SE3 T_r_c;
  LaserGeometry laser;
  if (auto why = calibration(stereo, T_r_c); !why.empty())
    return reply(res, false, "cannot repeat: " + why);
  if (auto why = laser_geometry(laser); !why.empty())
    return reply(res, false, "cannot repeat: " + why);
  MapGeometry geometry;
  std::string message;
  try {
    message = engine_.repeat_start(cfg_.map_path, stereo, laser, geometry);
  } catch (const std::exception& e) {
    return reply(res, false, std::string("cannot repeat: ") + e.what());
  }
  map_pub_.publish(map_markers(geometry, cfg_.map_frame, ros::Time(0)));
  last_why_.clear();
  last_out_ = {};
  {
    std::lock_guard lock(mutex_);
    watchdog_reason_.clear();
    mode_ = Mode::Repeating;
  }
  return reply(res, true, message);
}

bool RetraceNode::repeat_pause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  {
    std::lock_guard lock(mutex_);
    if (mode_ != Mode::Repeating) return reply(res, false, "not repeating");
    mode_ = Mode::Paused;
  }
  publish_command(0, 0, "paused");
  return reply(res, true, "repeat paused (repeat/start resumes)");
}

bool RetraceNode::repeat_stop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  {
    std::lock_guard lock(mutex_);
    if (mode_ != Mode::Repeating && mode_ != Mode::Paused && mode_ != Mode::Finished)
      return reply(res, false, "not repeating");
    mode_ = Mode::Idle;
  }
  publish_command(0, 0, "repeat stopped");
  engine_.repeat_stop();
  return reply(res, true, "repeat stopped");
}

// ---------------------------------------------------------------- outputs

void RetraceNode::publish_command(double v, double w, const std::string& why_zero) {
  geometry_msgs::Twist t;  // zero unless the command is finite and nothing says stop
  const bool finite = std::isfinite(v) && std::isfinite(w);
  if (!finite) ROS_ERROR_THROTTLE(1, "non-finite command (%f, %f): publishing zero", v, w);
  if (finite && why_zero.empty()) {
    t.linear.x = std::clamp(v, -cfg_.max_linear, cfg_.max_linear);
    t.angular.z = std::clamp(w, -cfg_.max_angular, cfg_.max_angular);
  }
  cmd_pub_.publish(t);
}

void RetraceNode::publish_status(const ros::Time& stamp, const EngineOutput* out,
                                 const std::string& why, bool frame) {
  diagnostic_msgs::DiagnosticArray arr;
  arr.header.stamp = stamp;
  diagnostic_msgs::DiagnosticStatus s;
  s.name = ros::this_node::getName() + ": navigation";
  s.hardware_id = "retrace";
  Mode mode;
  std::string watchdog;
  {
    std::lock_guard lock(mutex_);
    mode = mode_;
    watchdog = watchdog_reason_;
  }
  auto kv = [&](const char* key, std::string value) {
    diagnostic_msgs::KeyValue k;
    k.key = key;
    k.value = std::move(value);
    s.values.push_back(k);
  };
  const std::string reason = !why.empty() ? why : watchdog;
  s.level = reason.empty() ? diagnostic_msgs::DiagnosticStatus::OK
                           : diagnostic_msgs::DiagnosticStatus::WARN;
  if (out && out->failed) s.level = diagnostic_msgs::DiagnosticStatus::ERROR;
  s.message = reason.empty() ? to_string(mode) : reason;
  kv("mode", to_string(mode));
  if (out) {
    kv("status", out->status);
    kv("goals", std::to_string(out->goals));
    kv("matched_keyframe", out->matched_keyframe ? std::to_string(*out->matched_keyframe) : "none");
    kv("inliers", std::to_string(out->inliers));
    kv("step_ms", fmt::format("{:.2f}", out->step_ms));
    kv("v", fmt::format("{:.4f}", out->v));
    kv("w", fmt::format("{:.4f}", out->w));
  }
  if (mode == Mode::Teaching) {
    kv("frames", std::to_string(engine_.teach_frames()));
    kv("keyframes", std::to_string(engine_.teach_keyframes()));
  }
  kv("why_stopped", reason);
  // The stamp of the frame this status answers (tools that drive the node frame by frame wait
  // for it); watchdog statuses carry none.
  if (frame) kv("frame_time", fmt::format("{:.9f}", stamp.toSec()));
  arr.status.push_back(s);
  diag_pub_.publish(arr);
}

void RetraceNode::publish_match(const EngineOutput& out, const ros::Time& stamp) {
  nav_msgs::Path path;
  path.header.frame_id = cfg_.odom_frame;
  path.header.stamp = stamp;
  for (const SE3& T : out.route_o) {
    geometry_msgs::PoseStamped ps;
    ps.header = path.header;
    ps.pose = to_pose(T);
    path.poses.push_back(ps);
  }
  route_pub_.publish(path);
  geometry_msgs::PoseStamped matched;
  matched.header = path.header;
  matched.pose = to_pose(*out.matched_o);
  matched_pub_.publish(matched);
  // The map frame (first keyframe's robot base) in odometry, as of this match.
  geometry_msgs::TransformStamped t;
  t.header = path.header;
  t.child_frame_id = cfg_.map_frame;
  t.transform = to_transform(*out.T_o_map);
  tf_broadcaster_.sendTransform(t);
}

void RetraceNode::publish_goals(const EngineOutput& out, const ros::Time& stamp) {
  nav_msgs::Path path;
  path.header.frame_id = cfg_.odom_frame;
  path.header.stamp = stamp;
  for (const Vec2& g : out.goal_positions_o) {
    geometry_msgs::PoseStamped ps;
    ps.header = path.header;
    ps.pose.position.x = g.x();
    ps.pose.position.y = g.y();
    ps.pose.orientation.w = 1;
    path.poses.push_back(ps);
  }
  goals_pub_.publish(path);
}

}  // namespace retrace::ros1
