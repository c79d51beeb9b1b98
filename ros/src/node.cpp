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

double steady_s() {
  return ros::SteadyTime::now().toSec();
}

bool in_repeat(Mode m) {
  return m == Mode::Repeating || m == Mode::Paused;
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
      tf_listener_(tf_buffer_),
      gate_(
          [this](double v, double w) {
            geometry_msgs::Twist t;
            t.linear.x = v;
            t.angular.z = w;
            cmd_pub_.publish(t);
            stall_.commanded(live_now(), v, w);
          },
          cfg_.max_linear, cfg_.max_angular),
      stall_([this] {
        StallLimits l;
        l.commanded_m = cfg_.stall_commanded_m, l.commanded_rad = cfg_.stall_commanded_rad;
        return l;
      }()),
      scan_repeat_("scan", cfg_.repeated_content_m, cfg_.repeated_content_rad),
      image_repeat_("image", cfg_.repeated_content_m, cfg_.repeated_content_rad),
      second_repeat_("image", cfg_.repeated_content_m, cfg_.repeated_content_rad),
      scan_live_("laser scan", cfg_.scan_timeout_s, cfg_.timeout_periods),
      odom_live_("odometry", cfg_.odom_timeout_s, cfg_.timeout_periods),
      image_live_("camera images", cfg_.image_timeout_s, cfg_.timeout_periods),
      clock_(cfg_.clock_timeout_s) {
  motion_limits_ = MotionLimits::for_commands(cfg_.max_linear, cfg_.max_angular);
  sim_time_ = ros::Time::isSimTime();
  proc_nh_.setCallbackQueue(&processing);
  proc_pnh_.setCallbackQueue(&processing);
  // Safety path (global queue): odometry, scans, watchdog.
  odom_sub_ =
      nh_.subscribe("odom", 50, &RetraceNode::on_odom, this, ros::TransportHints().tcpNoDelay());
  scan_sub_ =
      nh_.subscribe("scan", 5, &RetraceNode::on_scan, this, ros::TransportHints().tcpNoDelay());
  right_info_sub_ = nh_.subscribe("camera/right/camera_info", 2, &RetraceNode::on_right_info, this);
  watchdog_ = nh_.createWallTimer(ros::WallDuration(1.0 / std::max(1.0, cfg_.watchdog_rate_hz)),
                                  &RetraceNode::on_watchdog, this);
  // Processing path: images and services.
  left_sub_.subscribe(proc_nh_, "camera/left/image_rect", 2);
  second_sub_.subscribe(
      proc_nh_, cfg_.use_depth ? "camera/depth_registered/image_rect" : "camera/right/image_rect",
      2);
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

double RetraceNode::live_now() const {
  return sim_time_ ? ros::Time::now().toSec() : steady_s();
}

std::string RetraceNode::stamp_fault(const char* sensor, const ros::Time& stamp) const {
  return stamp_problem(sensor, stamp.toSec(), ros::Time::now().toSec(),
                       cfg_.future_stamp_tolerance_s);
}

void RetraceNode::guard(const char* name, const std::function<void()>& body) {
  guarded(name, body, [this](const std::string& what) { fatal(what); });
}

void RetraceNode::on_odom(const nav_msgs::Odometry::ConstPtr& msg) {
  guard("odometry callback", [&] { take_odom(*msg); });
}

void RetraceNode::take_odom(const nav_msgs::Odometry& msg) {
  const Pose2 p = to_pose2(msg.pose.pose);
  const double t = msg.header.stamp.toSec();
  const std::string bad = stamp_fault("odometry", msg.header.stamp);
  {
    std::lock_guard lock(mutex_);
    odom_fault_ = bad;
    if (!bad.empty()) return;  // neither stored nor counted as alive
    check_odom_jump_locked(t, p);
    odom_.add(t, p);  // a stamp going back starts the history afresh
    // A non-finite pose is kept (the repeater stops on it) but does not count as alive.
    if (p.finite()) {
      odom_live_.arrived(live_now());
      odom_ref_ = std::make_pair(t, p);
      stall_.odometry(live_now(), p);
      check_stall_locked();
    }
  }
  sensors_cv_.notify_all();
}

void RetraceNode::check_odom_jump_locked(double stamp_s, const Pose2& pose) {
  if (!in_repeat(mode_) || !odom_jump_.empty() || !odom_ref_) return;
  const std::string jump =
      odom_jump(odom_ref_->first, odom_ref_->second, stamp_s, pose, motion_limits_);
  if (jump.empty()) return;
  // The goals are positions in the odometry frame: after a reset they point elsewhere.
  odom_jump_ = jump +
               ": the goals (kept in odometry) no longer hold; call repeat/stop and "
               "repeat/start";
  ROS_ERROR("%s: the robot is held", odom_jump_.c_str());
}

void RetraceNode::check_stall_locked() {
  if (mode_ != Mode::Repeating || !odom_stall_.empty()) return;
  const std::string why = stall_.fault();
  if (why.empty()) return;
  odom_stall_ = why +
                ": the goals (kept in odometry) may no longer hold; call repeat/stop and "
                "repeat/start";
  ROS_ERROR("%s: the robot is held", odom_stall_.c_str());
}

void RetraceNode::on_scan(const sensor_msgs::LaserScan::ConstPtr& msg) {
  guard("scan callback", [&] { take_scan(*msg); });
}

std::string RetraceNode::repeat_scan_change_locked(const sensor_msgs::LaserScan& msg,
                                                   const LaserGeometry& g) const {
  if (msg.header.frame_id != repeat_laser_frame_)
    return fmt::format("its frame changed from '{}' to '{}' during the repeat", repeat_laser_frame_,
                       msg.header.frame_id);
  return repeat_scan_geometry_ ? scan_geometry_change(*repeat_scan_geometry_, g) : "";
}

void RetraceNode::take_scan(const sensor_msgs::LaserScan& msg) {
  std::string why = stamp_fault("laser scan", msg.header.stamp);
  if (why.empty()) why = scan_problem(msg, cfg_.scan_min_valid_fraction);
  const auto geometry = to_laser_geometry(msg);
  {
    std::lock_guard lock(mutex_);
    // The repeater keeps the laser of the repeat's start: any other would be misread.
    if (why.empty() && in_repeat(mode_)) why = repeat_scan_change_locked(msg, *geometry);
    // A scan with no return in range is the same each time when nothing is in range.
    const bool any_return = std::any_of(msg.ranges.begin(), msg.ranges.end(), [&](float r) {
      return std::isfinite(r) && r > 0 && r >= msg.range_min && r <= msg.range_max;
    });
    if (!any_return) scan_repeat_.reset();
    // Judged at the scan's own odometry pose: the newest one may be from before the robot
    // stopped (odometry silent meanwhile), and a noiseless laser's scans of a standing robot are
    // the same.
    if (why.empty() && any_return) {
      const double end_s = msg.header.stamp.toSec() + scan_duration(msg);
      const auto pose = odom_.at(end_s, cfg_.max_stamp_lag_s, cfg_.odom_timeout_s);
      const uint64_t hash = content_hash(msg.ranges.data(), msg.ranges.size() * sizeof(float));
      why = scan_repeat_.observe(hash, pose, live_now());
    }
    if (!why.empty()) why = "scan refused: " + why;
    if (why != scan_fault_ && !why.empty()) ROS_ERROR_THROTTLE(2, "%s", why.c_str());
    scan_fault_ = why;
    if (!why.empty()) return;  // a refused scan is no scan: the robot holds until a good one
    auto scan = std::make_shared<LaserScan>(to_scan(msg, laser_mirrored_));
    // A scan from long before the newest odometry shows where obstacles were, not are.
    scan_unusable_ = odom_.empty() ? ""
                                   : odom_.no_pose(scan->time_s, cfg_.max_stamp_lag_s,
                                                   std::numeric_limits<double>::infinity());
    if (!scan_unusable_.empty()) {
      ++scans_skipped_;
      ROS_WARN_THROTTLE(2, "laser scan skipped: %s", scan_unusable_.c_str());
      return;  // not alive: stale after its timeout
    }
    scan_geometry_ = geometry;
    laser_frame_from_msg_ = msg.header.frame_id;
    scan_ = std::move(scan);
    scan_live_.arrived(live_now());
  }
  sensors_cv_.notify_all();
}

void RetraceNode::on_right_info(const Info::ConstPtr& msg) {
  guard("right camera info callback", [&] {
    const auto b = stereo_baseline(*msg);
    std::lock_guard lock(mutex_);
    if (b) baseline_ = b;
  });
}

RetraceNode::Fault RetraceNode::fault_locked() const {
  constexpr int kError = diagnostic_msgs::DiagnosticStatus::ERROR;
  if (!fatal_.empty()) return {fatal_, kError, "fatal"};
  if (sim_time_)
    if (auto why = clock_.fault(steady_s(), processing_since_); !why.empty()) {
      const bool back = clock_.went_backwards();  // latched, and logged when it happened
      return {why + ": stopped", kError, back ? "clock back" : "clock", back};
    }
  if (!odom_jump_.empty()) return {odom_jump_ + ": stopped", kError, "odom jump", true};
  if (!odom_stall_.empty()) return {odom_stall_ + ": stopped", kError, "odom stall", true};
  for (const auto& [fault, key] : {std::pair<const std::string*, const char*>{&scan_fault_, "scan"},
                                   {&odom_fault_, "odom"},
                                   {&camera_fault_, "camera"}})
    if (!fault->empty()) return {*fault + ": stopped", kError, key};
  const double now = live_now();
  for (const SensorLiveness* s : {&scan_live_, &odom_live_}) {
    if (!s->stale(now)) continue;
    const std::string skipped = s == &scan_live_ && !scan_unusable_.empty()
                                    ? "; the newest skipped: " + scan_unusable_
                                    : "";
    return {s->seen() ? fmt::format("{} stale (nothing for {:.2f} s > {:.2f} s{}): stopped",
                                    s->name(), s->age(now), s->timeout_s(), skipped)
                      : s->name() + " never received" + skipped + ": stopped",
            kError, "stale " + s->name()};
  }
  if (image_live_.stale(now)) {
    if (!image_unusable_.empty())
      return {fmt::format("degraded: no usable camera image for {:.2f} s ({}): stopped",
                          image_live_.age(now), image_unusable_),
              diagnostic_msgs::DiagnosticStatus::WARN, "degraded"};
    return {fmt::format("camera images stale (nothing for {:.2f} s > {:.2f} s): stopped",
                        image_live_.age(now), image_live_.timeout_s()),
            kError, "stale images"};
  }
  return {};
}

void RetraceNode::on_watchdog(const ros::WallTimerEvent&) {
  guard("watchdog", [this] { watchdog(); });
}

void RetraceNode::watchdog() {
  if (shutting_down_) return;
  Fault f;
  {
    std::lock_guard lock(mutex_);
    if (sim_time_ && clock_.observe(steady_s(), ros::Time::now().toSec()))
      ROS_ERROR("%s", clock_.fault(steady_s()).c_str());
    if (mode_ != Mode::Repeating) return;
    check_stall_locked();
    f = fault_locked();
    if (f.why.empty() && !watchdog_reason_.empty())
      ROS_INFO("sensors healthy again (was: %s): resuming", watchdog_reason_.c_str());
    if (!f.why.empty() && f.key != watchdog_key_ && !f.logged) {
      if (f.level == diagnostic_msgs::DiagnosticStatus::ERROR)
        ROS_ERROR("%s", f.why.c_str());
      else
        ROS_WARN("%s", f.why.c_str());
    }
    watchdog_reason_ = f.why;
    watchdog_key_ = f.key;
  }
  if (f.why.empty()) {
    gate_.release_if(CommandGate::kWatchdog);
    return;
  }
  gate_.hold(CommandGate::kWatchdog + f.why);
  publish_status(ros::Time::now(), nullptr, f.why, false);
}

void RetraceNode::shutdown(const std::string& why) {
  shutting_down_ = true;  // frames in progress publish nothing from now on
  ROS_INFO("%s: stopping the robot", why.c_str());
  gate_.shutdown();
}

void RetraceNode::emergency_stop() noexcept {
  run_for_at_most([this] { cmd_pub_.publish(geometry_msgs::Twist()); }, 0.2);
}

void RetraceNode::fatal(const std::string& what) {
  std::string why;
  bool first = false;
  {
    std::lock_guard lock(mutex_);
    first = fatal_.empty();
    if (first) fatal_ = "internal error: " + what;
    why = fatal_;
    if (in_repeat(mode_)) mode_ = Mode::Finished;
  }
  // A callback failing at 50 Hz says so once; every failure holds the robot again.
  if (first) ROS_ERROR("%s: the robot is held (restart the node)", why.c_str());
  gate_.hold(why);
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
  {
    std::lock_guard lock(mutex_);
    if (!camera_fault_.empty()) return camera_fault_;
  }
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

std::string RetraceNode::laser_geometry(RepeatLaser& laser) {
  std::string frame;
  {
    std::lock_guard lock(mutex_);
    if (!scan_geometry_) return "no laser scan received yet";
    laser.received = *scan_geometry_;
    laser.frame = laser_frame_from_msg_;
    frame = cfg_.laser_frame.empty() ? laser_frame_from_msg_ : cfg_.laser_frame;
  }
  const auto T = lookup(cfg_.base_frame, frame);
  if (!T) return "no TF from " + cfg_.base_frame + " to the laser frame '" + frame + "'";
  // Only the yaw of a tilted laser would be kept: one upside down would be read mirrored.
  PlanarLaser mount;
  if (auto why = planar_laser(*T, frame, mount); !why.empty()) return why;
  laser.mirrored = mount.upside_down;
  laser.planar = mount.upside_down ? mirrored(laser.received) : laser.received;
  laser.planar.T_robot_laser = mount.pose;
  return {};
}

std::optional<Pose2> RetraceNode::odom_at(const ros::Time& stamp, bool need_scan,
                                          std::string& why) {
  const double t = stamp.toSec();
  std::unique_lock lock(mutex_);
  // In simulation (and on robots with a slow laser driver) the scan and odometry of an image's
  // instant may arrive just after it: wait a little for them.
  sensors_cv_.wait_for(lock, std::chrono::duration<double>(cfg_.sensor_wait_s), [&] {
    const bool odom_ok = !odom_.empty() && odom_.newest_s() >= t;
    const bool scan_ok = !need_scan || (scan_ && scan_->time_s >= t - 1e-6);
    return odom_ok && scan_ok;
  });
  why = odom_.no_pose(t, cfg_.max_stamp_lag_s, cfg_.odom_timeout_s);
  return odom_.at(t, cfg_.max_stamp_lag_s, cfg_.odom_timeout_s);
}

void RetraceNode::on_frame(const Image::ConstPtr& left, const Image::ConstPtr& second,
                           const Info::ConstPtr& info) {
  if (shutting_down_) return;
  struct Busy {  // the clock monitor excuses a clock that waits for this frame
    RetraceNode& n;
    explicit Busy(RetraceNode& node) : n(node) {
      std::lock_guard lock(n.mutex_);
      n.processing_since_ = steady_s();
    }
    ~Busy() {
      std::lock_guard lock(n.mutex_);
      n.clock_.busy(n.processing_since_, steady_s());
      n.processing_since_ = -1;
    }
  } busy(*this);
  guard("frame processing", [&] { process_frame(left, second, info); });
}

void RetraceNode::process_frame(const Image::ConstPtr& left, const Image::ConstPtr& second,
                                const Info::ConstPtr& info) {
  const ros::Time stamp = left->header.stamp;
  const std::string future = stamp_fault("camera image", stamp);
  const std::string info_problem = camera_info_problem(*info);
  if (info_problem.empty()) {
    camera_ = to_pinhole(*info);
    camera_frame_from_msg_ =
        info->header.frame_id.empty() ? left->header.frame_id : info->header.frame_id;
  } else {
    ROS_ERROR_THROTTLE(2, "%s", info_problem.c_str());
  }
  Mode mode;
  {
    std::lock_guard lock(mutex_);
    camera_fault_ = !future.empty() ? future : info_problem;
    mode = mode_;
  }
  std::string why;
  cv::Mat grey = to_grey(*left, &why), other;
  if (!grey.empty() && camera_ && (grey.cols != camera_->width || grey.rows != camera_->height)) {
    why = fmt::format("image {}x{} differs from the camera info's {}x{}", grey.cols, grey.rows,
                      camera_->width, camera_->height);
    grey.release();
  }
  // The repeat reads no depth: only teaching needs the depth image.
  const bool need_other = !cfg_.use_depth || mode == Mode::Teaching;
  if (!grey.empty() && need_other) {
    other = cfg_.use_depth ? to_depth(*second, &why) : to_grey(*second, &why);
    if (!other.empty() && other.size() != grey.size()) {
      why = fmt::format("{} image {}x{} differs from the left image's {}x{}",
                        cfg_.use_depth ? "depth" : "right", other.cols, other.rows, grey.cols,
                        grey.rows);
      other.release();
    } else if (other.empty()) {
      why = (cfg_.use_depth ? "depth image: " : "right image: ") + why;
    }
  } else if (grey.empty()) {
    why = "left image: " + why;
  }
  bool usable =
      !grey.empty() && (!need_other || !other.empty()) && info_problem.empty() && future.empty();
  // Teaching and repeating, a frame needs the robot's pose at its stamp; without one it is
  // skipped (an old pose would place it where the robot was seconds ago).
  const bool driving = mode == Mode::Teaching || mode == Mode::Repeating;
  std::string no_pose;
  const auto odom = driving ? odom_at(stamp, mode == Mode::Repeating, no_pose) : std::nullopt;
  if (usable && odom) {  // a camera driver that repeats its last image keeps the camera alive
    std::lock_guard lock(mutex_);
    why =
        image_repeat_.observe(content_hash(left->data.data(), left->data.size()), odom, live_now());
    if (!why.empty()) usable = false, why = "left image: " + why;
  }
  // The second image's driver may freeze on its own. Its old content would give the teach's
  // keyframes, and the repeat's expanded frames, 3D points of another place: a teach skips the
  // frame; a repeat, which localises on the left image alone, goes on without it.
  if (usable && odom && !other.empty()) {
    std::string old;
    {
      std::lock_guard lock(mutex_);
      old = second_repeat_.observe(content_hash(second->data.data(), second->data.size()), odom,
                                   live_now());
    }
    if (!old.empty()) {
      const std::string which = cfg_.use_depth ? "depth image: " : "right image: ";
      if (mode == Mode::Teaching) {
        usable = false, why = which + old;
      } else {
        ROS_WARN_THROTTLE(2, "%s%s: the frame is not kept for the map", which.c_str(), old.c_str());
        other.release();
      }
    }
  }
  std::string unusable = usable ? "" : why;
  if (driving && !odom)
    unusable += (unusable.empty() ? "" : "; ") + ("no odometry at its stamp: " + no_pose);
  if (!unusable.empty() && mode != Mode::Idle && mode != Mode::Finished)
    ROS_WARN_THROTTLE(2, "camera image unusable: %s", unusable.c_str());
  {
    std::lock_guard lock(mutex_);
    image_unusable_ = unusable;
    if (unusable.empty()) image_live_.arrived(live_now());
    if (driving && !odom) ++frames_without_odom_;
  }
  // Idle and paused, images are checked too: a repeat starts (or resumes) on a live camera only.
  if (mode == Mode::Idle || mode == Mode::Finished) {
    publish_status(stamp, mode == Mode::Finished ? &last_out_ : nullptr, last_why_, true);
    return;
  }
  if (mode == Mode::Paused) {
    gate_.command(0, 0, "paused");
    publish_status(stamp, nullptr, "paused", true);
    return;
  }
  // The repeater gets no image from an unusable pair: it follows its goals on odometry, and the
  // watchdog stops it when no usable image came for image_timeout_s.
  if (!usable) grey.release(), other.release();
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
  if (!odom) {  // not given to the repeater: the robot stands until frames have a pose again
    std::string stop;
    {
      std::lock_guard lock(mutex_);
      stop = fault_locked().why;  // a sensor fault says it first (stale odometry, say)
    }
    if (stop.empty()) stop = "frame skipped: " + unusable;
    gate_.command(0, 0, stop);
    publish_status(stamp, nullptr, stop, true);
    return;
  }
  repeat_frame(grey, cfg_.use_depth ? cv::Mat() : other, *odom, stamp);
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
  std::optional<Pose2> scan_odom;
  std::string held;
  {
    std::lock_guard lock(mutex_);
    held = fault_locked().why;
    // A stale or refused scan is not given to the repeater: without a scan it stops safely.
    if (scan_fault_.empty() && !scan_live_.stale(live_now())) scan = scan_;
    // The scan is placed where the robot was when it was taken (a late laser's is not of now).
    if (scan) scan_odom = odom_.at(scan->time_s, cfg_.max_stamp_lag_s, cfg_.odom_timeout_s);
  }
  EngineFrame in;
  in.left = left;
  in.right = right;
  in.odom = odom;
  in.scan = scan.get();
  in.scan_odom = scan_odom;
  in.time_s = stamp.toSec();
  const EngineOutput out = engine_.repeat_step(in);
  if (shutting_down_) return;
  last_out_ = out;
  std::string why = held;  // a sensor fault overrides whatever the repeater says
  if (out.finished) {
    if (why.empty()) why = out.message.empty() ? out.status : out.message;
    std::lock_guard lock(mutex_);
    mode_ = Mode::Finished;
  }
  // The gate also refuses motion while the watchdog holds the robot (a fault seen after `held`).
  gate_.command(out.v, out.w, why);
  if (out.finished)
    ROS_INFO("repeat finished: %s%s%s", out.status.c_str(), out.message.empty() ? "" : " (",
             out.message.empty() ? "" : (out.message + ")").c_str());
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
    // The drive's last frame: one that cannot be added loses that frame, not the drive.
    try {
      if (pending_teach_frame_) engine_.teach_add(*pending_teach_frame_, true);
    } catch (const std::exception& e) {
      ROS_WARN("the drive's last frame was not added (%s): saving the drive without it", e.what());
    }
    pending_teach_frame_.reset();
    TeachSave save;  // read now, as the goal is at repeat/start
    pnh_.param<bool>("teach_into", save.into, cfg_.teach_into);
    pnh_.param<std::string>("route_name", save.route_name, cfg_.route_name);
    pnh_.param<std::string>("start_place", save.start_place, cfg_.start_place);
    pnh_.param<std::string>("end_place", save.end_place, cfg_.end_place);
    message = engine_.teach_finish(engine_.resolve(cfg_.map_path), geometry, save);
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
      clock_.restart(steady_s());
      if (const Fault f = fault_locked(); !f.why.empty())
        return reply(res, false, "cannot resume: " + f.why);
      mode_ = Mode::Repeating;
      return reply(res, true, "repeat resumed");
    }
    if (mode_ == Mode::Teaching) return reply(res, false, "teaching: call teach/stop first");
    if (mode_ == Mode::Repeating) return reply(res, false, "already repeating");
    // A new repeat builds its goals from what the sensors say now: a clock that went back or
    // odometry that jumped before it is past (resuming a paused repeat does not forget them).
    clock_.clear_backwards();
    odom_jump_.clear();
    odom_stall_.clear();
    stall_.reset();
    odom_ref_.reset();  // the next message starts the jump check (a new run may restart time)
    // Nothing starts on a sensor or clock fault: the watchdog would stop it at once anyway.
    clock_.restart(steady_s());
    if (const Fault f = fault_locked(); !f.why.empty())
      return reply(res, false, "cannot repeat: " + f.why);
  }
  StereoCamera stereo;
  SE3 T_r_c;
  RepeatLaser laser;
  if (auto why = calibration(stereo, T_r_c); !why.empty())
    return reply(res, false, "cannot repeat: " + why);
  if (auto why = laser_geometry(laser); !why.empty())
    return reply(res, false, "cannot repeat: " + why);
  MapGeometry geometry;
  std::string message;
  try {
    // A mission's goal is read when the repeat starts (set it, then call repeat/start): Debian's
    // ROS 1 has no message generation for a service or action of our own.
    std::string goal;
    pnh_.param<std::string>("goal", goal, cfg_.goal);
    message = engine_.repeat_start(engine_.resolve(cfg_.map_path), stereo, T_r_c, laser.planar,
                                   geometry, goal);
  } catch (const std::exception& e) {
    return reply(res, false, std::string("cannot repeat: ") + e.what());
  }
  map_pub_.publish(map_markers(geometry, cfg_.map_frame, ros::Time(0)));
  last_why_.clear();
  last_out_ = {};
  {
    std::lock_guard lock(mutex_);
    watchdog_reason_.clear();
    watchdog_key_.clear();
    clock_.restart(steady_s());  // the map took its time to load
    repeat_laser_frame_ = laser.frame;
    repeat_scan_geometry_ = laser.received;
    use_mirrored_scans_locked(laser.mirrored);
    mode_ = Mode::Repeating;
  }
  gate_.release_if(CommandGate::kWatchdog);
  return reply(res, true, message);
}

bool RetraceNode::repeat_pause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  {
    std::lock_guard lock(mutex_);
    if (mode_ != Mode::Repeating) return reply(res, false, "not repeating");
    mode_ = Mode::Paused;
  }
  gate_.command(0, 0, "paused");
  return reply(res, true, "repeat paused (repeat/start resumes)");
}

bool RetraceNode::repeat_stop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  {
    std::lock_guard lock(mutex_);
    if (mode_ != Mode::Repeating && mode_ != Mode::Paused && mode_ != Mode::Finished)
      return reply(res, false, "not repeating");
    mode_ = Mode::Idle;
  }
  gate_.command(0, 0, "repeat stopped");
  engine_.repeat_stop();
  return reply(res, true, "repeat stopped");
}

void RetraceNode::use_mirrored_scans_locked(bool mirrored) {
  // The scan kept now was read for the old mount: mirrored once more, it is read for the new.
  if (scan_ && mirrored != laser_mirrored_) {
    auto scan = std::make_shared<LaserScan>(*scan_);
    std::reverse(scan->ranges.begin(), scan->ranges.end());
    scan_ = std::move(scan);
  }
  laser_mirrored_ = mirrored;
}

// ---------------------------------------------------------------- outputs

void RetraceNode::publish_status(const ros::Time& stamp, const EngineOutput* out,
                                 const std::string& why, bool frame) {
  diagnostic_msgs::DiagnosticArray arr;
  arr.header.stamp = stamp;
  diagnostic_msgs::DiagnosticStatus s;
  s.name = ros::this_node::getName() + ": navigation";
  s.hardware_id = "retrace";
  Mode mode;
  std::string watchdog;
  Fault fault;
  struct Sensor {
    const char* name;
    double age, rate, timeout;
  };
  std::vector<Sensor> sensors;
  std::pair<int, int> skipped;
  {
    std::lock_guard lock(mutex_);
    skipped = {frames_without_odom_, scans_skipped_};
    mode = mode_;
    watchdog = watchdog_reason_;
    fault = fault_locked();
    const double now = live_now();
    for (const auto& [name, live] :
         {std::pair<const char*, const SensorLiveness*>{"scan", &scan_live_},
          {"odom", &odom_live_},
          {"image", &image_live_}})
      sensors.push_back({name, live->age(now), live->rate_hz(), live->timeout_s()});
  }
  auto kv = [&](const char* key, std::string value) {
    diagnostic_msgs::KeyValue k;
    k.key = key;
    k.value = std::move(value);
    s.values.push_back(k);
  };
  const std::string reason = !why.empty() ? why : watchdog;
  // Levels mean what they say: OK when all is well (arrived, paused and idle included), WARN
  // when the robot waits or drives degraded, ERROR when a fault holds it or the repeat failed.
  using DS = diagnostic_msgs::DiagnosticStatus;
  s.level = DS::OK;
  const bool quiet = mode == Mode::Paused || (out && out->arrived);
  if (!reason.empty() && !quiet) s.level = DS::WARN;
  if (!fault.why.empty() && (mode == Mode::Repeating || mode == Mode::Paused))
    s.level = static_cast<uint8_t>(fault.level);
  if (out && out->failed) s.level = DS::ERROR;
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
  for (const Sensor& x : sensors) {
    const std::string n = x.name;
    kv((n + "_age_s").c_str(), std::isfinite(x.age) ? fmt::format("{:.3f}", x.age) : "never");
    kv((n + "_rate_hz").c_str(), fmt::format("{:.1f}", x.rate));
    kv((n + "_timeout_s").c_str(), fmt::format("{:.2f}", x.timeout));
  }
  kv("frames_without_odom", std::to_string(skipped.first));
  kv("scans_skipped", std::to_string(skipped.second));
  kv("clock", sim_time_ ? "sim" : "wall");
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
  // Planar (a robot's odometry frame and the map's first keyframe base share their plane), as
  // a child of odom_frame: it never gives odom a second parent (AMCL's map -> odom).
  t.transform = to_transform(Pose2::from_se3(*out.T_o_map).to_se3());
  if (!cfg_.publish_tf || tf_refused_) return;
  std::string parent;
  if (tf_buffer_._getParent(cfg_.map_frame, ros::Time(0), parent) && parent != cfg_.odom_frame) {
    tf_refused_ = true;
    ROS_ERROR(
        "map_frame '%s' already has the parent '%s' from another node: not publishing "
        "%s -> %s (set map_frame to a free name, or publish_tf false)",
        cfg_.map_frame.c_str(), parent.c_str(), cfg_.odom_frame.c_str(), cfg_.map_frame.c_str());
    return;
  }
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
