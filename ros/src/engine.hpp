#pragma once
// The library behind retrace_node, seen through types that ROS code can include: ROS 1's
// generated messages do not compile as C++20 (std::allocator<void>::rebind is gone), the library
// needs C++20, so the node's ROS units (C++17) talk to Teacher and Repeater only through this.
#include "retrace/config/yaml.hpp"
#include "retrace/geometry/camera.hpp"
#include "retrace/sensors/laser.hpp"

#include <yaml-cpp/yaml.h>
#include <opencv2/core.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace retrace {
class ConfigCheck;
}

namespace retrace::ros1 {

/// The node's own parameters (beside the `teach` and `repeat` sections of the library's config).
struct NodeSettings {
  std::string base_frame = "base_link";
  std::string odom_frame = "odom";
  std::string map_frame = "retrace_map";  ///< published: the map's first keyframe (robot base)
  std::string camera_frame;               ///< left optical frame; empty = the CameraInfo's frame_id
  std::string laser_frame;                ///< empty = the scan's frame_id
  std::string vocabulary;  ///< empty = $RETRACE_VOCAB, else the shipped data/vocab/default.rvoc
  std::string map_path = "route.rmap";  ///< written by teach/stop, read by repeat/start
  /// A place of a route network: repeat/start makes a mission to it (empty: drive the route
  /// to its end). Read again from the parameter server at every repeat/start.
  std::string goal;
  /// teach/stop adds the new route to the map at map_path (a route network, linked by
  /// junctions where the route starts on, meets or runs along a taught one) instead of
  /// replacing it; with its name and places. Read again at every teach/stop.
  bool teach_into = false;
  std::string route_name, start_place, end_place;
  /// Relative map_path and vocabulary are resolved against this folder (the launch file passes
  /// the directory roslaunch was started in); empty = the node's working directory.
  std::string working_dir;
  bool use_depth = false;  ///< subscribe depth (registered to left) instead of the right image
  // Liveness: a sensor is stale when nothing usable arrived for timeout_periods of its measured
  // period, and never sooner than its floor below. Arrival times, not header stamps, count.
  double scan_timeout_s = 0.3;
  double odom_timeout_s = 0.3;
  double image_timeout_s = 0.4;  ///< also the longest drive on odometry alone (unusable images)
  double timeout_periods = 3;
  double future_stamp_tolerance_s = 0.5;  ///< stamps further ahead of the ROS clock are faults
  double clock_timeout_s = 0.5;  ///< sim time: a ROS clock standing still this long is a fault
  double scan_min_valid_fraction = 0.1;  ///< fewer valid beams than this: the scan is refused
  double watchdog_rate_hz = 50;
  double sync_slop_s = 0.02;    ///< stereo pair (and camera info) approximate-time tolerance
  double sensor_wait_s = 0.05;  ///< wait this long for odometry and scan at an image's stamp
  /// An image or scan stamped further behind the newest odometry gets no pose: it is skipped.
  double max_stamp_lag_s = 1.0;
  /// Odometry must follow the commands: this much travel (m) or turning (rad) commanded since
  /// it last moved 2 cm (turned 0.02 rad) holds the robot until repeat/stop and repeat/start
  /// (StallMonitor). 0 = that check off.
  double stall_commanded_m = 0.2, stall_commanded_rad = 0.4;
  /// A scan or image the same as one the robot saw this far away (m) or turned (rad) is old: its
  /// driver repeats it (RepeatedContent). 0 = that motion never makes one old.
  double repeated_content_m = 0.1, repeated_content_rad = 0.1;
  double max_linear = 1.0;  ///< hard limits on published commands (m/s, rad/s)
  double max_angular = 2.0;
  bool publish_tf = true;  ///< odom_frame -> map_frame (planar) on every match

  template <class V>
  void visit(V& v) {
    v("base_frame", base_frame), v("odom_frame", odom_frame), v("map_frame", map_frame);
    v("camera_frame", camera_frame), v("laser_frame", laser_frame);
    v("vocabulary", vocabulary), v("map_path", map_path), v("goal", goal);
    v("teach_into", teach_into), v("route_name", route_name);
    v("start_place", start_place), v("end_place", end_place);
    v("working_dir", working_dir);
    v("use_depth", use_depth);
    v("scan_timeout_s", scan_timeout_s), v("odom_timeout_s", odom_timeout_s);
    v("image_timeout_s", image_timeout_s), v("timeout_periods", timeout_periods);
    v("future_stamp_tolerance_s", future_stamp_tolerance_s);
    v("clock_timeout_s", clock_timeout_s);
    v("scan_min_valid_fraction", scan_min_valid_fraction);
    v("watchdog_rate_hz", watchdog_rate_hz);
    v("sync_slop_s", sync_slop_s), v("sensor_wait_s", sensor_wait_s);
    v("max_stamp_lag_s", max_stamp_lag_s);
    v("stall_commanded_m", stall_commanded_m), v("stall_commanded_rad", stall_commanded_rad);
    v("repeated_content_m", repeated_content_m), v("repeated_content_rad", repeated_content_rad);
    v("max_linear", max_linear), v("max_angular", max_angular), v("publish_tf", publish_tf);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the parameter
};

struct EngineFrame {
  cv::Mat left, right, depth;  ///< 8-bit grey; right or depth (metres, CV_32F) may be empty
  Pose2 odom;                  ///< T_o_r; non-finite = unknown
  double time_s = 0;
  const LaserScan* scan = nullptr;  ///< repeat: null = no fresh scan (safe stop)
  std::optional<Pose2> scan_odom;   ///< repeat: T_o_r when the scan was taken (unset: `odom`)
};

/// One repeat step, in message-ready form.
struct EngineOutput {
  double v = 0, w = 0;
  std::string status;  ///< the repeater's status name
  bool finished = false, arrived = false, failed = false;
  std::string message;
  size_t goals = 0;
  std::optional<uint32_t> matched_keyframe;
  int inliers = 0;
  double step_ms = 0;
  std::vector<Vec2> goal_positions_o;  ///< goal list in the odometry frame
  // On a match: the taught route (keyframe robot poses), the matched keyframe's robot pose and
  // the map frame, all in the odometry frame.
  std::vector<SE3> route_o;
  std::optional<SE3> matched_o, T_o_map;
};

/// Keyframe robot positions in the map frame (the first keyframe's robot base) and loop edges.
struct MapGeometry {
  std::vector<Vec3> keyframes;
  std::vector<std::pair<size_t, size_t>> loops;
};

/// How teach/stop saves: a new map, or a route added to the map there.
struct TeachSave {
  bool into = false;
  std::string route_name, start_place, end_place;
};

class Engine {
 public:
  /// `params`: the node's private parameter tree; throws InputError naming unknown or mistyped
  /// parameters (`ns` prefixes them in messages). Loads the vocabulary.
  Engine(const YAML::Node& params, const std::string& ns);
  ~Engine();
  const NodeSettings& settings() const;
  /// A path from the parameters, absolute: relative ones against working_dir.
  std::string resolve(const std::string& path) const;
  std::string config_yaml() const;  ///< every parameter with its value
  std::string vocabulary_info() const;

  void teach_start(const StereoCamera& camera, const SE3& T_robot_camera);
  /// Returns true when the frame became a keyframe. `final`: the drive's last frame.
  bool teach_add(const EngineFrame& frame, bool final);
  int teach_frames() const;
  int teach_keyframes() const;
  /// Clusters, saves the map (atomically) and describes it; throws on failure.
  std::string teach_finish(const std::string& path, MapGeometry& geometry,
                           const TeachSave& save = TeachSave());
  bool teaching() const;

  /// Loads the map and starts a repeat; throws InputError (bad map, camera mismatch, an unknown
  /// goal). `goal` names a place of a route network: a mission (the robot is localised on the
  /// whole network standing still, then drives the shortest path there); empty: the route to its
  /// end (a map of one route). `T_robot_camera` is the camera's mount now (TF): one further
  /// from the map's than the repeat's mount tolerance is refused.
  std::string repeat_start(const std::string& map_path, const StereoCamera& camera,
                           const SE3& T_robot_camera, const LaserGeometry& laser,
                           MapGeometry& geometry, const std::string& goal = {});
  EngineOutput repeat_step(const EngineFrame& frame);
  void repeat_stop();
  bool repeating() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace::ros1
