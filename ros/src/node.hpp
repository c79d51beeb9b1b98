#pragma once
// retrace_node: the ROS 1 front of the library. It converts messages to library types, runs the
// Teacher or the Repeater on the processing thread, and keeps the safety layer (sensor liveness
// by arrival, sensor validation, the clock, the command gate) on the global queue's threads, so
// that image processing never delays a safety stop.
#include "engine.hpp"
#include "safety.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/synchronizer.h>
#include <nav_msgs/Odometry.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>

namespace retrace::ros1 {

enum class Mode { Idle, Teaching, Repeating, Paused, Finished };
const char* to_string(Mode m);

class RetraceNode {
 public:
  /// `processing` is the callback queue for images and services (its own spinner thread);
  /// sensors for the watchdog and the watchdog timer use the global queue.
  RetraceNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, ros::CallbackQueue& processing,
              Engine& engine);
  /// Shutdown, before the publishers go away: image processing stops first, then zero is
  /// published several times; no command leaves the node after the first zero.
  void shutdown(const std::string& why);
  /// A last zero on cmd_vel from a dying process (std::terminate), past the gate whose lock the
  /// failing thread may hold; waits at most 0.2 s for it. Best effort.
  void emergency_stop() noexcept;

 private:
  using Image = sensor_msgs::Image;
  using Info = sensor_msgs::CameraInfo;
  using SyncPolicy = message_filters::sync_policies::ApproximateTime<Image, Image, Info>;

  // Main queue: odometry, scans, watchdog. An exception never leaves them (guard).
  void on_odom(const nav_msgs::Odometry::ConstPtr& msg);
  void on_scan(const sensor_msgs::LaserScan::ConstPtr& msg);
  void on_right_info(const Info::ConstPtr& msg);
  void on_watchdog(const ros::WallTimerEvent&);
  void take_odom(const nav_msgs::Odometry& msg);
  void take_scan(const sensor_msgs::LaserScan& msg);
  void watchdog();
  /// Runs a callback's body; an exception in it holds the robot for good (fatal).
  void guard(const char* name, const std::function<void()>& body);
  /// During a repeat, odometry that jumped (or went back in time) is latched in odom_jump_: the
  /// goals are kept in the odometry frame. Called with mutex_ held.
  void check_odom_jump_locked(double stamp_s, const Pose2& pose);
  /// During a repeat, odometry that stopped following the commands is latched in odom_stall_.
  /// Called with mutex_ held.
  void check_stall_locked();
  /// Why a scan's frame or geometry is not the repeat's (empty: it is). With mutex_ held.
  std::string repeat_scan_change_locked(const sensor_msgs::LaserScan& msg,
                                        const LaserGeometry& g) const;
  /// Why the robot must not move now (a sensor fault or the clock); empty when it may. Called
  /// with mutex_ held.
  struct Fault {
    std::string why;
    int level = 0;        ///< diagnostic level: WARN for degraded images, ERROR for the rest
    std::string key;      ///< which fault (the text has changing numbers): logged once per key
    bool logged = false;  ///< logged where it was found (a latched fault): not again
  };
  Fault fault_locked() const;
  double live_now() const;  ///< the liveness clock: steady, or the ROS clock under sim time
  /// A zero stamp, or one too far ahead of the ROS clock: a fault (empty when it is not).
  std::string stamp_fault(const char* sensor, const ros::Time& stamp) const;
  /// An internal error: hold the robot for good (logged once).
  void fatal(const std::string& what);

  // Processing queue: frames and services.
  void on_frame(const Image::ConstPtr& left, const Image::ConstPtr& second,
                const Info::ConstPtr& info);
  void process_frame(const Image::ConstPtr& left, const Image::ConstPtr& second,
                     const Info::ConstPtr& info);
  void teach_frame(EngineFrame frame);
  void repeat_frame(const cv::Mat& left, const cv::Mat& right, const Pose2& odom,
                    const ros::Time& stamp);
  bool teach_start(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool teach_stop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool repeat_start(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool repeat_pause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool repeat_stop(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  /// Camera intrinsics, baseline and T_robot_camera, when all are known; else the reason.
  std::string calibration(StereoCamera& stereo, SE3& T_robot_camera);
  /// The laser for a repeat: as the repeater reads it and as its scans arrive.
  struct RepeatLaser {
    LaserGeometry planar;    ///< in the base's plane (mirrored when the laser is upside down)
    LaserGeometry received;  ///< the scans' own geometry, which must not change in the repeat
    std::string frame;       ///< the scans' frame_id
    bool mirrored = false;   ///< upside down: scans are read mirrored
  };
  std::string laser_geometry(RepeatLaser& laser);
  /// Scans are read mirrored from now on, or not; with mutex_ held.
  void use_mirrored_scans_locked(bool mirrored);
  std::optional<SE3> lookup(const std::string& target, const std::string& source);
  /// Odometry at `stamp`, waiting up to sensor_wait_s for it (and for a scan when `need_scan`);
  /// nothing, with the reason in `why`, when the odometry kept does not cover the stamp.
  std::optional<Pose2> odom_at(const ros::Time& stamp, bool need_scan, std::string& why);

  // Outputs.
  void publish_status(const ros::Time& stamp, const EngineOutput* out, const std::string& why,
                      bool frame);
  void publish_match(const EngineOutput& out, const ros::Time& stamp);
  void publish_goals(const EngineOutput& out, const ros::Time& stamp);

  Engine& engine_;
  const NodeSettings& cfg_;
  ros::NodeHandle nh_, pnh_, proc_nh_, proc_pnh_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  ros::Subscriber odom_sub_, scan_sub_, right_info_sub_;
  message_filters::Subscriber<Image> left_sub_, second_sub_;
  message_filters::Subscriber<Info> info_sub_;
  std::unique_ptr<message_filters::Synchronizer<SyncPolicy>> sync_;
  ros::Publisher cmd_pub_, diag_pub_, goals_pub_, route_pub_, map_pub_, matched_pub_;
  std::vector<ros::ServiceServer> services_;
  ros::WallTimer watchdog_;  ///< wall time: it runs when a simulated clock stops
  CommandGate gate_;         ///< the only way to cmd_vel
  std::atomic<bool> shutting_down_{false};

  // Shared between the two threads (guarded by mutex_).
  mutable std::mutex mutex_;
  std::condition_variable sensors_cv_;
  OdomHistory odom_;
  std::optional<std::pair<double, Pose2>> odom_ref_;  ///< the newest finite odometry (stamp, pose)
  MotionLimits motion_limits_;                        ///< faster odometry has jumped
  std::string odom_jump_;  ///< latched in a repeat until repeat/stop and repeat/start
  /// Odometry that does not follow the commands (its own lock: fed by the gate too).
  StallMonitor stall_;
  std::string odom_stall_;  ///< latched as odom_jump_
  /// Scans and images the same as long ago: their drivers repeat an old one.
  RepeatedContent scan_repeat_, image_repeat_;
  RepeatedContent second_repeat_;  ///< the right (or depth) image's
  int frames_without_odom_ = 0, scans_skipped_ = 0;
  // Arrivals of usable messages (liveness never reads header stamps).
  SensorLiveness scan_live_, odom_live_, image_live_;
  ClockMonitor clock_;
  bool sim_time_ = false;
  double processing_since_ = -1;  ///< steady time the current frame started; -1: none
  // Faults a message itself showed; each holds until a good message of that sensor arrives.
  std::string scan_fault_, odom_fault_, camera_fault_;
  std::string image_unusable_;  ///< why the newest image could not be used (empty: it could)
  std::string scan_unusable_;   ///< why the newest valid scan was skipped (empty: it was not)
  std::string fatal_;           ///< an internal error: held for good
  std::shared_ptr<const LaserScan> scan_;
  std::optional<LaserGeometry> scan_geometry_;
  std::string laser_frame_from_msg_;
  std::string repeat_laser_frame_;                     ///< the scan frame when the repeat started
  std::optional<LaserGeometry> repeat_scan_geometry_;  ///< the scans' geometry then
  bool laser_mirrored_ = false;  ///< the repeat's laser is upside down: scans read mirrored
  std::optional<double> baseline_;
  Mode mode_ = Mode::Idle;
  std::string watchdog_reason_;  ///< set while the watchdog holds the robot
  std::string watchdog_key_;
  bool tf_refused_ = false;  ///< map_frame belongs to someone else: not published

  // Processing thread only.
  std::optional<PinholeCamera> camera_;
  std::string camera_frame_from_msg_;
  std::optional<EngineFrame> pending_teach_frame_;  ///< the newest frame; the last one is final
  std::vector<Pose2> teach_path_;
  EngineOutput last_out_;
  std::string last_why_;
};

}  // namespace retrace::ros1
