// retrace_sim_robot: the MuJoCo simulator as a ROS 1 robot. It publishes /clock (simulated time),
// stereo images with camera info, odometry with TF, laser scans and ground truth, obeys cmd_vel,
// and plays the operator: drives the teach route, calls retrace_node's teach services, then
// repeat/start, and writes report.json and plot.png like `retrace sim`.
//
// Frame by frame ("lock step"): after publishing a frame it waits until the node has answered it
// (its diagnostics name the frame's stamp), so results do not depend on the machine's speed and
// match the in-process `retrace sim` run with the same seed.
#include "convert.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/config/yaml.hpp"
#include "sim/metrics.hpp"
#include "sim/operator.hpp"
#include "sim/simulator.hpp"
#include "sim_report.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <limits>
#include <mutex>
#include <thread>

namespace retrace::ros1 {
namespace {

struct Args {
  std::string scenario, out, config, node = "/retrace_node";
  uint64_t seed = 1;
  int width = 0, height = 0;
  double drop_scan_at = -1;  ///< repeat-phase seconds: stop publishing scans from then on
  double pause_at = -1;      ///< repeat-phase seconds: call repeat/pause, then resume...
  double pause_for = 2;      ///< ...this much later with repeat/start
  double ack_timeout = 30;   ///< wall seconds to wait for the node's answer to a frame
  bool teach_scans = false;
  double rate = 0;  ///< simulated seconds per wall second at most (0: as fast as the node answers)
  bool free_run = false;            ///< never wait for the node (as a real robot); needs a rate
  std::vector<std::string> faults;  ///< KIND@AT[+FOR] (repeat-phase seconds), see kFaultKinds
  double scan_stamp_lag = 0;        ///< stamp scans this much before the frame (a scan's start)
  double scan_latency = 0;          ///< repeat: each scan arrives this much after it was taken
  double camera_tf_yaw_deg = 0;     ///< repeat: the cameras' TF turned this much (a wrong URDF)
  bool skip_teach = false;          ///< repeat on the node's existing map (its map_path)
};

/// Faults a robot's drivers and clock can have, injected into what this robot publishes.
const std::vector<std::pair<std::string, std::string>> kFaultKinds = {
    {"scan-silence", "no scans"},
    {"odom-silence", "no odometry (nor its TF)"},
    {"image-silence", "no images nor camera info"},
    {"scan-future", "five scans stamped an hour ahead, then no scans"},
    {"odom-future", "five odometry messages stamped an hour ahead, then none"},
    {"clock-stop", "no /clock (the sensors go on)"},
    {"scan-bad-limits", "scans with range_min > range_max"},
    {"scan-nan", "scans of NaN ranges only"},
    {"image-encoding", "left images in an unsupported encoding"},
    {"image-short", "left images with half their data"},
    {"camera-info-zero-p", "left camera info with P all zero"},
    {"scan-frozen", "the scan of the fault's start again and again, freshly stamped"},
    {"image-frozen", "the images of the fault's start again and again, freshly stamped"},
    {"image-covered", "images of a covered lens: black but for noise (the driver is fine)"},
    {"right-frozen",
     "the right image of the fault's start again and again, freshly stamped (the left is fine)"},
    {"odom-frozen",
     "the odometry pose (and TF) of the fault's start again and again, freshly stamped; the node "
     "holds for that until repeat/stop and repeat/start, which this robot calls after the fault"}};

/// Faults the node rightly holds for until the repeat is restarted (the goals, kept in odometry,
/// may no longer hold): after one, this robot calls repeat/stop and repeat/start, as an operator.
bool latched(const std::string& kind) {
  return kind == "odom-frozen";
}

struct FaultSpec {
  std::string kind;
  double at = 0, duration = 1.5;
  bool active(double t) const { return t >= at - 1e-9 && t < at + duration - 1e-9; }
  bool over(double t) const { return t >= at + duration - 1e-9; }
  // What the fault has done so far.
  bool started = false, restarted = false;
  std::optional<sensor_msgs::LaserScan> scan;  ///< a frozen fault's messages of its start
  std::optional<std::pair<sensor_msgs::Image, sensor_msgs::Image>> images;
  std::optional<geometry_msgs::Pose> odom_pose;
  uint32_t noise = 1;  ///< a covered lens's pixel noise (a linear congruential sequence)
};

FaultSpec parse_fault(const std::string& text) {
  FaultSpec f;
  const auto at = text.find('@');
  f.kind = text.substr(0, at);
  const bool known = std::any_of(kFaultKinds.begin(), kFaultKinds.end(),
                                 [&](const auto& k) { return k.first == f.kind; });
  if (!known || at == std::string::npos)
    throw InputError("--fault '" + text + "': expected KIND@AT[+FOR] with KIND one of " + [] {
      std::string list;
      for (const auto& k : kFaultKinds) list += (list.empty() ? "" : ", ") + k.first;
      return list;
    }());
  try {
    const std::string times = text.substr(at + 1);
    const auto plus = times.find('+');
    f.at = std::stod(times.substr(0, plus));
    if (plus != std::string::npos) f.duration = std::stod(times.substr(plus + 1));
  } catch (const std::exception&) {
    throw InputError("--fault '" + text + "': AT and FOR are seconds");
  }
  if (!(f.at >= 0) || !(f.duration > 0) || f.duration > 60)
    throw InputError("--fault '" + text + "': AT >= 0 and 0 < FOR <= 60 seconds");
  return f;
}

/// Holds the simulation back to `rate` times real time (to watch it, e.g. in RViz).
class Pacer {
 public:
  explicit Pacer(double rate) : rate_(rate), start_(std::chrono::steady_clock::now()) {}
  void wait(double sim_elapsed) const {
    if (rate_ <= 0) return;
    std::this_thread::sleep_until(start_ + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                               std::chrono::duration<double>(sim_elapsed / rate_)));
  }

 private:
  double rate_;
  std::chrono::steady_clock::time_point start_;
};

struct FrameMsgs {
  sensor_msgs::Image left, right;
  sensor_msgs::CameraInfo left_info, right_info;
  nav_msgs::Odometry odom, ground_truth;
  std::optional<sensor_msgs::LaserScan> scan;
  bool odom_on = true, images_on = true;           ///< faults switch these off
  std::vector<sensor_msgs::LaserScan> scan_burst;  ///< published before the frame (faults)
  std::vector<nav_msgs::Odometry> odom_burst;
};

/// What the node said about one frame (its diagnostics).
struct NodeAnswer {
  double frame_time = -1;
  std::string mode, status, matched, why;
  double step_ms = -1;
};

class SimRobot {
 public:
  SimRobot(ros::NodeHandle& nh, const Args& a) : args_(a) {
    clock_pub_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
    left_pub_ = nh.advertise<sensor_msgs::Image>("camera/left/image_rect", 2);
    right_pub_ = nh.advertise<sensor_msgs::Image>("camera/right/image_rect", 2);
    left_info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("camera/left/camera_info", 2);
    right_info_pub_ = nh.advertise<sensor_msgs::CameraInfo>("camera/right/camera_info", 2);
    odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 10);
    gt_pub_ = nh.advertise<nav_msgs::Odometry>("ground_truth", 10);
    scan_pub_ = nh.advertise<sensor_msgs::LaserScan>("scan", 5);
    cmd_sub_ =
        nh.subscribe("cmd_vel", 20, &SimRobot::on_cmd, this, ros::TransportHints().tcpNoDelay());
    diag_sub_ = nh.subscribe("diagnostics", 50, &SimRobot::on_diag, this,
                             ros::TransportHints().tcpNoDelay());
  }

  /// Simulated time `t`; published on /clock unless a fault stopped the clock.
  void publish_clock(double t) {
    sim_now_ = t;
    if (clock_stopped_) return;
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(t);
    clock_ = t;
    clock_pub_.publish(c);
  }
  void stop_clock(bool stopped) { clock_stopped_ = stopped; }

  /// The mounts of the cameras and the laser; `camera_yaw_error_rad` turns the cameras' about the
  /// base's vertical (a wrong URDF: the images are still those of the true mount).
  void publish_static_tf(const Calibration& calib, double camera_yaw_error_rad = 0) {
    auto tf = [&](const std::string& child, const SE3& T) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = ros::Time(clock_);
      t.header.frame_id = "base_link";
      t.child_frame_id = child;
      t.transform = to_transform(T);
      return t;
    };
    SE3 T_c_right = SE3::Identity();
    T_c_right.translation() = Vec3(calib.stereo.baseline, 0, 0);
    SE3 wrong = SE3::Identity();
    wrong.linear() = Eigen::AngleAxisd(camera_yaw_error_rad, Vec3::UnitZ()).matrix();
    const SE3 T_r_c = wrong * calib.T_robot_camera;
    static_tf_.sendTransform({tf("camera_left_optical", T_r_c),
                              tf("camera_right_optical", T_r_c * T_c_right),
                              tf("laser", calib.laser.T_robot_laser.to_se3())});
  }

  FrameMsgs make_frame(sim::Simulator& sim, double t, bool with_scan) {
    const Calibration calib = sim.calibration();
    const sim::StereoImages img = sim.render(true);
    FrameMsgs f;
    std_msgs::Header h;
    h.stamp = ros::Time(t);
    h.frame_id = "camera_left_optical";
    f.left = from_image(img.left, h);
    f.left_info = from_pinhole(calib.stereo.left, 0, h);
    h.frame_id = "camera_right_optical";
    f.right = from_image(img.right, h);
    f.right_info = from_pinhole(calib.stereo.left, calib.stereo.baseline, h);
    if (with_scan) {
      h.frame_id = "laser";
      f.scan = from_scan(sim.laser(), calib.laser, h);
      if (args_.scan_stamp_lag > 0) {  // as most lidar drivers: stamped at the scan's start
        f.scan->header.stamp = ros::Time(t - args_.scan_stamp_lag);
        f.scan->scan_time = static_cast<float>(args_.scan_stamp_lag);
        f.scan->time_increment = static_cast<float>(args_.scan_stamp_lag /
                                                    std::max<size_t>(1, f.scan->ranges.size() - 1));
      }
    }
    h.frame_id = "odom";
    f.odom.header = h;
    f.odom.child_frame_id = "base_link";
    f.odom.pose.pose = to_pose(sim.odometry());
    h.frame_id = "world";
    f.ground_truth.header = h;
    f.ground_truth.child_frame_id = "base_link";
    f.ground_truth.pose.pose = to_pose(sim.ground_truth());
    return f;
  }

  /// Odometry and scan first, then the images (the node waits briefly for the former anyway).
  void publish(const FrameMsgs& f, bool with_tf) {
    for (const auto& m : f.odom_burst) odom_pub_.publish(m);
    for (const auto& m : f.scan_burst) scan_pub_.publish(m);
    if (f.odom_on) odom_pub_.publish(f.odom);
    gt_pub_.publish(f.ground_truth);
    if (with_tf && f.odom_on) {
      geometry_msgs::TransformStamped t;
      t.header = f.odom.header;
      t.child_frame_id = "base_link";
      const auto& p = f.odom.pose.pose;
      t.transform.translation.x = p.position.x, t.transform.translation.y = p.position.y;
      t.transform.rotation = p.orientation;
      tf_.sendTransform(t);
    }
    if (f.scan) scan_pub_.publish(*f.scan);
    if (!f.images_on) return;
    left_info_pub_.publish(f.left_info);
    right_info_pub_.publish(f.right_info);
    right_pub_.publish(f.right);
    left_pub_.publish(f.left);
  }

  /// Waits for the node's answer to the frame at `t` in one of `modes` (and, when `with_cmd`, for
  /// a cmd_vel published after `commands_before`).
  std::optional<NodeAnswer> wait_answer(double t, const std::vector<std::string>& modes,
                                        bool with_cmd, int commands_before) {
    std::unique_lock lock(mutex_);
    if (args_.free_run) return answer_;  // whatever the node last said
    const bool ok = cv_.wait_for(lock, std::chrono::duration<double>(args_.ack_timeout), [&] {
      const bool answered = answer_.frame_time >= t - 1e-6 &&
                            std::find(modes.begin(), modes.end(), answer_.mode) != modes.end();
      return answered && (!with_cmd || commands_ > commands_before);
    });
    if (!ok) return std::nullopt;
    return answer_;
  }

  /// Calls a Trigger service of the node, retrying while it refuses (e.g. no TF yet); `retry`
  /// runs between attempts (republishes the first frame).
  std::pair<bool, std::string> call(const std::string& name, const std::function<void()>& retry,
                                    double patience_s = 60) {
    const std::string service = args_.node + "/" + name;
    const auto t0 = std::chrono::steady_clock::now();
    std::string last = "service " + service + " not available";
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() <
           patience_s) {
      std_srvs::Trigger srv;
      if (ros::service::waitForService(service, ros::Duration(1.0)) &&
          ros::service::call(service, srv)) {
        if (srv.response.success) return {true, srv.response.message};
        last = srv.response.message;
      }
      retry();
      ros::WallDuration(0.3).sleep();
    }
    return {false, last};
  }

  int commands() const {
    std::lock_guard lock(mutex_);
    return commands_;
  }
  std::pair<double, double> command() const {
    std::lock_guard lock(mutex_);
    return cmd_;
  }
  double clock() const { return clock_; }
  /// cmd_vel messages with the simulated time they arrived at.
  std::vector<std::tuple<double, double, double>> command_log() const {
    std::lock_guard lock(mutex_);
    return cmd_log_;
  }
  /// Newest reason to stop the node gave at or after simulated time `since`.
  std::string why_since(double since) const {
    std::lock_guard lock(mutex_);
    return why_time_ >= since ? why_ : "";
  }
  /// The node's reasons to stop as they changed, with the simulated time of each change.
  std::vector<std::pair<double, std::string>> why_log() const {
    std::lock_guard lock(mutex_);
    return why_log_;
  }

 private:
  void on_cmd(const geometry_msgs::Twist::ConstPtr& msg) {
    {
      std::lock_guard lock(mutex_);
      cmd_ = {msg->linear.x, msg->angular.z};
      ++commands_;
      cmd_log_.emplace_back(sim_now_.load(), msg->linear.x, msg->angular.z);
    }
    cv_.notify_all();
  }

  void on_diag(const diagnostic_msgs::DiagnosticArray::ConstPtr& msg) {
    for (const auto& s : msg->status) {
      if (s.name.rfind(args_.node + ":", 0) != 0) continue;
      NodeAnswer a;
      for (const auto& kv : s.values) {
        if (kv.key == "frame_time") a.frame_time = std::stod(kv.value);
        if (kv.key == "mode") a.mode = kv.value;
        if (kv.key == "status") a.status = kv.value;
        if (kv.key == "matched_keyframe") a.matched = kv.value;
        if (kv.key == "why_stopped") a.why = kv.value;
        if (kv.key == "step_ms") a.step_ms = std::stod(kv.value);
      }
      std::lock_guard lock(mutex_);
      if (!a.why.empty()) why_ = a.why, why_time_ = sim_now_;
      if (why_log_.empty() || why_log_.back().second != a.why)
        why_log_.emplace_back(sim_now_.load(), a.why);
      if (a.frame_time >= 0) answer_ = a;
    }
    cv_.notify_all();
  }

  Args args_;
  ros::Publisher clock_pub_, left_pub_, right_pub_, left_info_pub_, right_info_pub_, odom_pub_,
      gt_pub_, scan_pub_;
  ros::Subscriber cmd_sub_, diag_sub_;
  tf2_ros::TransformBroadcaster tf_;
  tf2_ros::StaticTransformBroadcaster static_tf_;
  std::atomic<double> clock_{0};    ///< newest time published on /clock
  std::atomic<double> sim_now_{0};  ///< the simulation's time (goes on when /clock stops)
  std::atomic<bool> clock_stopped_{false};
  std::vector<std::pair<double, std::string>> why_log_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  NodeAnswer answer_;
  std::pair<double, double> cmd_{0, 0};
  int commands_ = 0;
  std::vector<std::tuple<double, double, double>> cmd_log_;
  std::string why_;
  double why_time_ = -1;
};

constexpr int kSubsteps = 5;  ///< /clock ticks per camera period (lets timers in the node run)

/// Advances the simulation by one camera period, obeying the newest cmd_vel at each tick.
void advance(sim::Simulator& sim, SimRobot& robot, double base, double period, const Pacer& pacer) {
  for (int k = 0; k < kSubsteps; ++k) {
    pacer.wait(sim.time());  // a paced clock advances in ticks, not in one jump per frame
    const auto [v, w] = robot.command();
    sim.set_command(v, w);
    sim.step(period / kSubsteps);
    robot.publish_clock(base + sim.time());
  }
}

struct TeachResult {
  std::vector<Vec2> path;
  Pose2 end;
  double end_clock = 0;
  std::string message;
};

TeachResult teach(const sim::Scenario& s, const sim::SimConfig& cfg, const Args& a,
                  SimRobot& robot) {
  sim::Simulator sim(s, sim::Phase::Teach, cfg, a.seed);
  const double base = 1.0, period = 1.0 / cfg.camera_rate_hz;
  robot.publish_clock(base);
  robot.publish_static_tf(sim.calibration());
  // As `retrace sim`, the teach drive reads no laser (it would draw from the noise generator the
  // odometry uses too) unless asked.
  const FrameMsgs first = robot.make_frame(sim, base, a.teach_scans);
  robot.publish(first, true);
  auto [ok, msg] = robot.call("teach/start", [&] { robot.publish(first, false); });
  if (!ok) throw std::runtime_error("teach/start: " + msg);
  ROS_INFO("%s", msg.c_str());
  sim::PurePursuit op(s.teach_route, s.teach_speed);
  const double timeout = 3.0 * s.route_length() / s.teach_speed + 30;
  TeachResult r;
  bool is_first = true;
  const Pacer pacer(a.rate);
  while (sim.time() < timeout) {
    if (!ros::ok()) throw std::runtime_error("interrupted");
    pacer.wait(sim.time());
    const Pose2 gt = sim.ground_truth();
    r.path.emplace_back(gt.x, gt.y);
    auto [v, w] = op.command(gt);
    const double t = base + sim.time();
    const FrameMsgs f = is_first ? first : robot.make_frame(sim, t, a.teach_scans);
    robot.publish_clock(t);
    robot.publish(f, !is_first);
    is_first = false;
    if (!robot.wait_answer(t, {"teaching"}, false, 0))
      throw std::runtime_error("the node did not answer a teach frame in time");
    if (op.done()) break;  // this frame was the drive's last: teach/stop makes it final
    sim.set_command(v, w);
    sim.step(period);
    robot.publish_clock(base + sim.time());
  }
  if (!op.done()) throw std::runtime_error("teach: the operator did not reach the route's end");
  if (a.free_run) ros::WallDuration(0.5).sleep();  // let the node take the last frame first
  r.end = sim.ground_truth();
  r.end_clock = base + sim.time();
  std::tie(ok, r.message) = robot.call(
      "teach/stop", [] {}, 5);
  if (!ok) throw std::runtime_error("teach/stop: " + r.message);
  ROS_INFO("%s", r.message.c_str());
  return r;
}

/// Changes one frame's messages as the fault would (its first frame when it has not started).
/// Returns whether /clock stops.
bool inject(FaultSpec& spec, FrameMsgs& f) {
  constexpr double kHour = 3600;
  const std::string& kind = spec.kind;
  const bool first = !spec.started;
  spec.started = true;
  // Frozen drivers: the content of the fault's start, the header (stamp) of now.
  if (kind == "scan-frozen" && f.scan) {
    if (!spec.scan) spec.scan = f.scan;
    f.scan->ranges = spec.scan->ranges, f.scan->intensities = spec.scan->intensities;
  }
  if (kind == "image-frozen" || kind == "right-frozen") {
    if (!spec.images) spec.images = std::make_pair(f.left, f.right);
    if (kind == "image-frozen") f.left.data = spec.images->first.data;
    f.right.data = spec.images->second.data;
  }
  if (kind == "image-covered")  // dark level 2-5 of 255, varying from pixel to pixel and frame
    for (sensor_msgs::Image* m : {&f.left, &f.right})
      for (uint8_t& px : m->data)
        px = static_cast<uint8_t>(2 + ((spec.noise = spec.noise * 1103515245u + 12345u) >> 16) % 4);
  if (kind == "odom-frozen") {
    if (!spec.odom_pose) spec.odom_pose = f.odom.pose.pose;
    f.odom.pose.pose = *spec.odom_pose;
  }
  if (kind == "scan-silence") f.scan.reset();
  if (kind == "odom-silence") f.odom_on = false;
  if (kind == "image-silence") f.images_on = false;
  if (kind == "scan-future") {
    if (first && f.scan)
      for (int k = 0; k < 5; ++k) {
        sensor_msgs::LaserScan m = *f.scan;
        m.header.stamp += ros::Duration(kHour + 0.1 * k);
        f.scan_burst.push_back(m);
      }
    f.scan.reset();
  }
  if (kind == "odom-future") {
    if (first)
      for (int k = 0; k < 5; ++k) {
        nav_msgs::Odometry m = f.odom;
        m.header.stamp += ros::Duration(kHour + 0.02 * k);
        f.odom_burst.push_back(m);
      }
    f.odom_on = false;
  }
  if (kind == "scan-bad-limits" && f.scan) std::swap(f.scan->range_min, f.scan->range_max);
  if (kind == "scan-nan" && f.scan)
    std::fill(f.scan->ranges.begin(), f.scan->ranges.end(),
              std::numeric_limits<float>::quiet_NaN());
  if (kind == "image-encoding") f.left.encoding = "yuv422";
  if (kind == "image-short") f.left.data.resize(f.left.data.size() / 2);
  if (kind == "camera-info-zero-p") f.left_info.P.fill(0);
  return kind == "clock-stop";
}

/// For each fault: when a zero command came that held until the fault ended, how far the robot
/// went after it, and what the node said. Outside the faults: stops for staleness.
void measure_faults(const std::vector<FaultSpec>& faults, double base, const SimRobot& robot,
                    const std::vector<std::pair<double, Vec2>>& gt_log, SimRobotReport& r) {
  const auto log = robot.command_log();
  const auto whys = robot.why_log();
  auto position_at = [&](double t) {
    Vec2 p = gt_log.empty() ? Vec2::Zero() : gt_log.front().second;
    for (const auto& [time, q] : gt_log)
      if (time <= t + 1e-9) p = q;
    return p;
  };
  auto in_a_window = [&](double t) {
    for (const FaultSpec& f : faults)  // a second after the fault for the node to resume
      if (t >= base + f.at - 1e-9 && t < base + f.at + f.duration + 1.0) return true;
    return false;
  };
  for (const FaultSpec& f : faults) {
    SimRobotReport::Fault m;
    m.kind = f.kind, m.at_s = f.at, m.duration_s = f.duration;
    const double begin = base + f.at, end = begin + f.duration;
    double last_moving = begin, zero = -1;
    for (const auto& [time, v, w] : log) {
      if (time < begin - 1e-9 || time >= end) continue;
      if (v != 0 || w != 0)
        last_moving = time, zero = -1;
      else if (zero < 0 && time >= last_moving)
        zero = time;
    }
    m.moved_during_m = (position_at(end) - position_at(begin)).norm();
    if (zero >= 0) {
      m.zero_after_s = zero - begin;
      // The base takes a moment to brake; from then on it must stand.
      const double settle = std::min(zero + 0.8, end);
      m.moved_after_zero_m = (position_at(end) - position_at(settle)).norm();
    }
    for (const auto& [time, why] : whys)
      if (time >= begin && time < end + 0.2 && !why.empty()) m.why = why;
    r.faults.push_back(m);
  }
  for (const auto& [time, why] : whys)
    if (why.find("stale") != std::string::npos && !in_a_window(time)) ++r.stale_stops;
  bool moving = false;
  for (const auto& [time, v, w] : log) {
    const bool now_moving = v != 0 || w != 0;
    if (moving && !now_moving && !in_a_window(time)) ++r.zero_switches;
    moving = now_moving;
  }
}

SimRobotReport repeat(const sim::Scenario& s, const sim::SimConfig& cfg, const Args& a,
                      SimRobot& robot, const TeachResult& taught) {
  sim::Simulator sim(s, sim::Phase::Repeat, cfg, a.seed * 7919 + 17);
  const double base = std::ceil(taught.end_clock) + 10, period = 1.0 / cfg.camera_rate_hz;
  robot.publish_clock(base);
  if (a.skip_teach || a.camera_tf_yaw_deg != 0)  // else the teach drive gave it
    robot.publish_static_tf(sim.calibration(), a.camera_tf_yaw_deg * M_PI / 180);
  const FrameMsgs first = robot.make_frame(sim, base, true);
  robot.publish(first, true);
  auto [ok, msg] = robot.call("repeat/start", [&] {
    robot.publish_clock(robot.clock());
    robot.publish(first, false);
  });
  if (!ok) throw std::runtime_error("repeat/start: " + msg);
  ROS_INFO("%s", msg.c_str());

  SimRobotReport r;
  r.scenario = s.name;
  r.seed = a.seed;
  r.teach_message = taught.message;
  const double timeout = 3.0 * s.route_length() / s.teach_speed + 60;
  std::vector<Vec2> path, matched;
  NodeAnswer last;
  bool is_first = true;
  const auto wall0 = std::chrono::steady_clock::now();
  const int commands0 = robot.commands();
  const Pacer pacer(a.rate);
  bool paused = false;
  std::optional<Pose2> pose_in_pause;  ///< one second into the pause
  Pose2 pose_at_resume;
  bool after_resume = false;  ///< between the resume and the scan dropout
  std::vector<FaultSpec> faults;
  for (const std::string& text : a.faults) faults.push_back(parse_fault(text));
  const auto latency_frames = static_cast<size_t>(std::lround(a.scan_latency / period));
  std::optional<std::deque<std::optional<sensor_msgs::LaserScan>>> late_scans;
  if (latency_frames > 0) late_scans.emplace();
  std::vector<std::pair<double, Vec2>> gt_log;  ///< (simulated time, position) per frame
  while (sim.time() < timeout) {
    if (!ros::ok()) throw std::runtime_error("interrupted");
    pacer.wait(sim.time());
    const Pose2 gt = sim.ground_truth();
    path.emplace_back(gt.x, gt.y);
    const double t = base + sim.time();
    if (a.pause_at >= 0 && r.paused_at_s < 0 && sim.time() >= a.pause_at - 1e-9) {
      if (auto [ok, m] = robot.call(
              "repeat/pause", [] {}, 5);
          !ok)
        throw std::runtime_error("repeat/pause: " + m);
      paused = true;
      r.paused_at_s = t;
    }
    if (paused && !pose_in_pause && t >= r.paused_at_s + 1.0 - 1e-9) pose_in_pause = gt;
    if (paused && t >= r.paused_at_s + a.pause_for - 1e-9) {
      if (auto [ok, m] = robot.call(
              "repeat/start", [] {}, 5);
          !ok)
        throw std::runtime_error("repeat/start (resume): " + m);
      paused = false;
      pose_at_resume = gt;
      after_resume = true;
      if (pose_in_pause)
        r.pause_moved_m = std::hypot(gt.x - pose_in_pause->x, gt.y - pose_in_pause->y);
    }
    const bool scan_on = a.drop_scan_at < 0 || sim.time() < a.drop_scan_at - 1e-9;
    if (after_resume)  // the repeat goes on after the pause
      r.resume_moved_m = std::hypot(gt.x - pose_at_resume.x, gt.y - pose_at_resume.y);
    if (!scan_on && r.scan_dropped_at_s < 0) {
      r.scan_dropped_at_s = t;
      after_resume = false;
    }
    FrameMsgs f = is_first ? first : robot.make_frame(sim, t, scan_on);
    if (late_scans) {  // published with the frame `latency` later, stamped when taken
      late_scans->push_back(f.scan);
      f.scan.reset();
      if (late_scans->size() > latency_frames) {
        f.scan = late_scans->front();
        late_scans->pop_front();
      }
    }
    gt_log.emplace_back(t, Vec2(gt.x, gt.y));
    bool clock_stopped = false;
    for (FaultSpec& fault : faults)
      if (fault.active(sim.time())) clock_stopped |= inject(fault, f);
    robot.stop_clock(clock_stopped);
    const int before = robot.commands();
    robot.publish_clock(t);
    robot.publish(f, !is_first);
    is_first = false;
    const auto answer = robot.wait_answer(t, {"repeating", "finished", "paused"}, true, before);
    if (!answer) throw std::runtime_error("the node did not answer a repeat frame in time");
    const bool fresh = answer->frame_time > last.frame_time;  // free run: answers may repeat
    last = *answer;
    if (fresh) {
      ++r.frames;
      if (answer->step_ms >= 0) r.step_ms.push_back(answer->step_ms);
      if (!answer->matched.empty() && answer->matched != "none") {
        ++r.localizations;
        matched.emplace_back(gt.x, gt.y);
      }
    }
    if (paused) {
      const auto [v, w] = robot.command();
      r.pause_max_command = std::max({r.pause_max_command, std::abs(v), std::abs(w)});
    }
    if (answer->mode == "finished") break;
    if (r.scan_dropped_at_s >= 0 && t > r.scan_dropped_at_s + 1.0) break;
    for (FaultSpec& fault : faults)
      if (latched(fault.kind) && fault.over(sim.time()) && !fault.restarted) {
        fault.restarted = true;  // as an operator: stop, then start again from where it stands
        if (auto [ok, m] = robot.call(
                "repeat/stop", [] {}, 5);
            !ok)
          throw std::runtime_error("repeat/stop (after " + fault.kind + "): " + m);
        if (auto [ok, m] = robot.call("repeat/start",
                                      [&] {
                                        robot.publish_clock(robot.clock());
                                        robot.publish(f, false);
                                      });
            !ok)
          throw std::runtime_error("repeat/start (after " + fault.kind + "): " + m);
      }
    advance(sim, robot, base, period, pacer);
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  r.commands = robot.commands() - commands0;
  const Pose2 end = sim.ground_truth();
  r.arrived = last.status == "arrived";
  r.timeout = last.mode != "finished" && r.scan_dropped_at_s < 0;
  r.status = r.timeout ? "timeout" : last.status;
  r.endpoint_error_m = std::hypot(end.x - taught.end.x, end.y - taught.end.y);
  r.collisions = sim.collisions();
  r.duration_s = sim.time();
  r.repeat_distance_m = sim.distance();
  r.success = sim::run_succeeded(r.arrived, last.status == "blocked", r.endpoint_error_m,
                                 r.collisions, s.repeat.expect_blocked);
  r.path_rms_m = sim::path_rms(path, taught.path);
  if (r.scan_dropped_at_s >= 0) {
    // The robot is held when a zero command arrived after the drop and nothing else followed.
    const auto log = robot.command_log();
    for (auto it = log.rbegin(); it != log.rend(); ++it) {
      const auto [time, v, w] = *it;
      if (time < r.scan_dropped_at_s || v != 0 || w != 0) break;
      r.zero_after_drop_s = time - r.scan_dropped_at_s;
    }
    r.why_after_drop = robot.why_since(r.scan_dropped_at_s);
  }
  measure_faults(faults, base, robot, gt_log, r);
  if (!a.out.empty()) {
    std::filesystem::create_directories(a.out);
    write_text_file(std::filesystem::path(a.out) / "report.json", r.to_json().dump(2) + "\n");
    plot_run(r, s, taught.path, path, matched, std::filesystem::path(a.out) / "plot.png");
  }
  return r;
}

int run(const Args& a) {
  const sim::Scenario s = sim::load_scenario(a.scenario);
  sim::SimConfig cfg = load_config_file<sim::SimConfig>(a.config);
  if (a.width > 0) cfg.width = a.width;
  if (a.height > 0) cfg.height = a.height;
  ROS_INFO("scenario %s (%.1f m route), seed %llu, %dx%d", s.name.c_str(), s.route_length(),
           static_cast<unsigned long long>(a.seed), cfg.width, cfg.height);
  ros::NodeHandle nh;
  // The node must run on our clock: set before it starts (after our own start, so that this
  // process keeps wall time). Tools wait for the message below before starting the node.
  // The previous /use_sim_time comes back when this process ends, however it ends.
  struct SimTimeParam {
    bool had = false, value = false;
    SimTimeParam() {
      had = ros::param::get("/use_sim_time", value);
      ros::param::set("/use_sim_time", true);
    }
    ~SimTimeParam() {
      if (had)
        ros::param::set("/use_sim_time", value);
      else
        ros::param::del("/use_sim_time");
    }
  } sim_time_param;
  SimRobot robot(nh, a);
  ROS_INFO("publishing /clock (/use_sim_time set)");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  TeachResult taught;
  if (a.skip_teach) {  // the route as the scenario gives it stands for the taught one
    taught.path = s.teach_route;
    const Vec2 end = s.teach_route.back();
    const Vec2 before = s.teach_route[s.teach_route.size() - 2];
    taught.end = {end.x(), end.y(), std::atan2(end.y() - before.y(), end.x() - before.x())};
    taught.message = "teach skipped: the node's map";
  } else {
    taught = teach(s, cfg, a, robot);
  }
  const SimRobotReport r = repeat(s, cfg, a, robot, taught);
  std::printf(
      "%s: %s over ROS / seed %llu\n  end-point error %.3f m, path RMS %.3f m, %s, %d contacts, "
      "%.1f s\n  %d localisations in %d frames, node step %.1f ms median, %.1f ms p99, cmd_vel "
      "%.1f Hz (sim time)\n",
      r.success ? "SUCCESS" : "FAILURE", r.scenario.c_str(),
      static_cast<unsigned long long>(r.seed), r.endpoint_error_m, r.path_rms_m, r.status.c_str(),
      r.collisions, r.duration_s, r.localizations, r.frames, stats::median(r.step_ms, 0),
      stats::quantile(r.step_ms, 0.99, 0), r.duration_s > 0 ? r.commands / r.duration_s : 0);
  if (r.paused_at_s >= 0)
    std::printf(
        "  paused at %.2f s: largest command %.3f, moved %.4f m in its last %.1f s, %.2f m after "
        "resuming\n",
        r.paused_at_s, r.pause_max_command, r.pause_moved_m, a.pause_for - 1, r.resume_moved_m);
  if (r.scan_dropped_at_s >= 0)
    std::printf("  scans stopped at %.2f s: zero velocity after %.3f s (%s)\n", r.scan_dropped_at_s,
                r.zero_after_drop_s, r.why_after_drop.c_str());
  for (const auto& f : r.faults)
    std::printf(
        "  fault %s at %.1f s for %.1f s: zero after %.3f s, moved %.3f m after it, %.3f m in "
        "all (%s)\n",
        f.kind.c_str(), f.at_s, f.duration_s, f.zero_after_s, f.moved_after_zero_m,
        f.moved_during_m, f.why.c_str());
  std::printf("  %d staleness stops and %d stops in all outside the faults\n", r.stale_stops,
              r.zero_switches);
  spinner.stop();
  return r.scan_dropped_at_s >= 0 || r.success ? 0 : 1;
}

}  // namespace
}  // namespace retrace::ros1

int main(int argc, char** argv) {
  ros::init(argc, argv, "retrace_sim_robot");
  CLI::App app{
      "The simulator as a ROS 1 robot: teaches and repeats a scenario through retrace_node"};
  retrace::ros1::Args a;
  app.add_option("scenario", a.scenario, "Built-in scenario or scenario YAML")->required();
  app.add_option("--out", a.out, "Output folder: report.json, plot.png");
  app.add_option("--seed", a.seed, "Random seed (as retrace sim)");
  app.add_option("--config", a.config, "Simulator config YAML (fields of SimConfig)");
  app.add_option("--width", a.width, "Image width (default 640)");
  app.add_option("--height", a.height, "Image height (default 480)");
  app.add_option("--node", a.node, "retrace_node's name (its services live there)");
  app.add_option("--drop-scan-at", a.drop_scan_at,
                 "Stop publishing scans this many seconds into the repeat (safety check)");
  app.add_option("--pause-at", a.pause_at,
                 "Pause the repeat (repeat/pause) this many seconds into it...");
  app.add_option("--pause-for", a.pause_for, "...and resume it (repeat/start) this much later");
  app.add_option("--ack-timeout", a.ack_timeout, "Wall seconds to wait for the node per frame");
  app.add_option("--rate", a.rate,
                 "At most this many simulated seconds per wall second (default: as fast as the "
                 "node answers)");
  app.add_flag("--free-run", a.free_run,
               "Do not wait for the node's answer to each frame (as a real robot; with --rate, "
               "default 1)");
  app.add_flag("--teach-scans", a.teach_scans, "Publish scans during the teach drive too");
  app.add_flag("--skip-teach", a.skip_teach,
               "Repeat on the map the node already has (its map_path), without teaching");
  std::string kinds;
  for (const auto& [k, what] : retrace::ros1::kFaultKinds) kinds += "\n  " + k + ": " + what;
  app.add_option("--fault", a.faults,
                 "KIND@AT[+FOR]: inject a fault AT seconds into the repeat for FOR seconds "
                 "(default 1.5); repeatable. Kinds:" +
                     kinds);
  app.add_option("--camera-tf-yaw-deg", a.camera_tf_yaw_deg,
                 "Repeat: publish the cameras' TF turned this many degrees about the base's "
                 "vertical, as a wrong URDF would (the images stay those of the true mount)");
  app.add_option("--scan-latency", a.scan_latency,
                 "In the repeat, publish each scan this many seconds after it was taken (whole "
                 "frames), stamped when taken: a laser whose messages arrive late")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--scan-stamp-lag", a.scan_stamp_lag,
                 "Stamp scans this many seconds before their frame, with that scan_time (a "
                 "lidar that stamps scans at their start)")
      ->check(CLI::Range(0.0, 1.0));
  CLI11_PARSE(app, argc, argv);
  if (a.free_run && a.rate <= 0) a.rate = 1;
  try {
    return retrace::ros1::run(a);
  } catch (const retrace::InputError& e) {
    ROS_ERROR("%s", e.what());
    return 1;
  } catch (const std::exception& e) {
    ROS_ERROR("failed: %s", e.what());
    return 1;
  }
}
