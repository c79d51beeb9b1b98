#pragma once
// The library behind retrace_node, seen through types that ROS code can include: ROS 1's
// generated messages do not compile as C++20 (std::allocator<void>::rebind is gone), the library
// needs C++20, so the node's ROS units (C++17) talk to Teacher and Repeater only through this.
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
  bool use_depth = false;        ///< subscribe depth (aligned with left) instead of the right image
  double scan_timeout_s = 0.15;  ///< watchdog: stop when the newest scan is older than this
  double odom_timeout_s = 0.15;
  double image_timeout_s = 0.5;
  double watchdog_rate_hz = 50;
  double sync_slop_s = 0.02;    ///< stereo pair (and camera info) approximate-time tolerance
  double sensor_wait_s = 0.05;  ///< wait this long for odometry and scan at an image's stamp
  double max_linear = 1.0;      ///< hard limits on published commands (m/s, rad/s)
  double max_angular = 2.0;

  template <class V>
  void visit(V& v) {
    v("base_frame", base_frame), v("odom_frame", odom_frame), v("map_frame", map_frame);
    v("camera_frame", camera_frame), v("laser_frame", laser_frame);
    v("vocabulary", vocabulary), v("map_path", map_path), v("use_depth", use_depth);
    v("scan_timeout_s", scan_timeout_s), v("odom_timeout_s", odom_timeout_s);
    v("image_timeout_s", image_timeout_s), v("watchdog_rate_hz", watchdog_rate_hz);
    v("sync_slop_s", sync_slop_s), v("sensor_wait_s", sensor_wait_s);
    v("max_linear", max_linear), v("max_angular", max_angular);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the parameter
};

struct EngineFrame {
  cv::Mat left, right, depth;  ///< 8-bit grey; right or depth (metres, CV_32F) may be empty
  Pose2 odom;                  ///< T_o_r; non-finite = unknown
  double time_s = 0;
  const LaserScan* scan = nullptr;  ///< repeat: null = no fresh scan (safe stop)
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

class Engine {
 public:
  /// `params`: the node's private parameter tree; throws InputError naming unknown or mistyped
  /// parameters (`ns` prefixes them in messages). Loads the vocabulary.
  Engine(const YAML::Node& params, const std::string& ns);
  ~Engine();
  const NodeSettings& settings() const;
  std::string config_yaml() const;  ///< every parameter with its value
  std::string vocabulary_info() const;

  void teach_start(const StereoCamera& camera, const SE3& T_robot_camera);
  /// Returns true when the frame became a keyframe. `final`: the drive's last frame.
  bool teach_add(const EngineFrame& frame, bool final);
  int teach_frames() const;
  int teach_keyframes() const;
  /// Clusters, saves the map (atomically) and describes it; throws on failure.
  std::string teach_finish(const std::string& path, MapGeometry& geometry);
  bool teaching() const;

  /// Loads the map and starts a repeat; throws InputError (bad map, camera mismatch).
  std::string repeat_start(const std::string& map_path, const StereoCamera& camera,
                           const LaserGeometry& laser, MapGeometry& geometry);
  EngineOutput repeat_step(const EngineFrame& frame);
  void repeat_stop();
  bool repeating() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace::ros1
