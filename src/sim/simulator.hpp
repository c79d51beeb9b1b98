#pragma once
// The simulated robot in its world: physics, stereo camera, 2D laser, wheel odometry, contacts.
#include "retrace/common/config.hpp"
#include "retrace/io/run_dir.hpp"
#include "sim/scenario.hpp"
#include "sim/world.hpp"

#include <memory>
#include <random>

struct mjModel_;
struct mjData_;

namespace retrace::sim {

class Renderer;

/// Largest image side the simulator renders (MuJoCo's offscreen buffer; software rendering).
constexpr int kMaxImageSide = 4096;

/// One contact of the robot with the world (counted once per touch, at its onset).
struct Contact {
  double time_s = 0;
  std::string kind;                   ///< wall, furniture, obstacle, person
  std::string name;                   ///< the geom touched
  double robot_speed = 0;             ///< m/s, ground truth, at the onset
  bool robot_moving_towards = false;  ///< the robot's velocity pointed at the contact point
};

/// What a geom of the world is, from its name (see world.cpp).
std::string contact_kind(const std::string& geom_name);

struct SimConfig {
  int width = 640;
  int height = 480;
  double camera_rate_hz = 10;
  double laser_noise_m = 0.01;  ///< standard deviation of range noise
  double laser_fov_deg = 180;
  double laser_resolution_deg = 0.5;
  double laser_range_max = 10;
  // Wheel odometry noise (scaled by the scenario's odometry_noise in the repeat phase):
  double odom_scale_sigma = 0.01;      ///< per-run wheel radius error, both wheels
  double odom_diff_sigma = 0.0015;     ///< per-run left/right radius mismatch
  double odom_white_sigma = 0.03;      ///< white noise on wheel speed, relative
  double odom_baseline_sigma = 0.005;  ///< per-run wheel separation error, relative
  double max_accel = 0.6;              ///< m/s^2 applied to commands
  double max_angular_accel = 2.0;      ///< rad/s^2
  // Bounds that end every drive: scenarios beyond them are refused before driving.
  double max_route_m = 5000;      ///< longest teach route accepted
  double max_duration_s = 36000;  ///< longest simulated drive (teach at the scenario's speed)

  template <class V>
  void visit(V& v) {
    v("width", width), v("height", height), v("camera_rate_hz", camera_rate_hz);
    v("laser_noise_m", laser_noise_m), v("laser_fov_deg", laser_fov_deg);
    v("laser_resolution_deg", laser_resolution_deg), v("laser_range_max", laser_range_max);
    v("odom_scale_sigma", odom_scale_sigma), v("odom_diff_sigma", odom_diff_sigma);
    v("odom_white_sigma", odom_white_sigma), v("odom_baseline_sigma", odom_baseline_sigma);
    v("max_accel", max_accel), v("max_angular_accel", max_angular_accel);
    v("max_route_m", max_route_m), v("max_duration_s", max_duration_s);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

struct StereoImages {
  cv::Mat left, right;  ///< 8-bit grey; right empty when not rendered
  cv::Mat left_colour;  ///< BGR
  cv::Mat depth;        ///< metres (CV_32F), when asked
};

class Simulator {
 public:
  /// Builds the world for `phase`; the robot starts at the scenario start (plus the repeat offset).
  Simulator(const Scenario& scenario, Phase phase, const SimConfig& cfg, uint64_t seed);
  ~Simulator();

  /// Commands body velocities (m/s, rad/s); converted to wheel speeds, rate-limited.
  void set_command(double v, double omega);
  /// Advances physics by `seconds` (whole physics steps).
  void step(double seconds);
  /// The cameras' images now; black but for noise once the scenario's camera is covered.
  StereoImages render(bool right, bool depth = false);
  /// Throws InputError when driving `scenario`'s teach route would exceed `cfg`'s bounds.
  static void check_drive_bounds(const Scenario& scenario, const SimConfig& cfg);
  LaserScan laser();

  Pose2 odometry() const { return odom_; }  ///< T_o_r; o is the start pose
  Pose2 ground_truth() const;               ///< T_w_r
  double time() const;
  int collisions() const { return static_cast<int>(contacts_.size()); }
  const std::vector<Contact>& contacts() const { return contacts_; }
  double distance() const { return distance_; }  ///< ground-truth distance driven
  Calibration calibration() const;
  const RobotGeometry& robot() const { return robot_; }
  const Scenario& scenario() const { return scenario_; }
  Pose2 start_pose() const { return start_; }

 private:
  void physics_step();
  void integrate_odometry(double dt);
  void update_contacts();
  void update_movers();
  void cover(cv::Mat& grey);  ///< a covered lens's image in place of the rendered one

  Scenario scenario_;
  Phase phase_;
  SimConfig cfg_;
  RobotGeometry robot_;
  Pose2 start_;
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  std::unique_ptr<Renderer> renderer_;
  CameraModel camera_model_;
  int robot_body_ = -1, laser_site_ = -1, cam_left_ = -1, cam_right_ = -1;
  int floor_geom_ = -1, qvel_left_ = -1, qvel_right_ = -1, act_left_ = 0, act_right_ = 1;
  std::vector<int> mover_mocap_;
  std::vector<double> mover_clock_;  ///< each mover's time along its cycle (stands still when held)
  std::mt19937_64 rng_;
  double scale_left_ = 1, scale_right_ = 1, baseline_scale_ = 1, white_ = 0;
  Pose2 odom_;
  double cmd_v_ = 0, cmd_w_ = 0, applied_v_ = 0, applied_w_ = 0;
  std::vector<Contact> contacts_;
  bool in_contact_ = false;
  double distance_ = 0;
  Pose2 last_gt_;
};

}  // namespace retrace::sim
