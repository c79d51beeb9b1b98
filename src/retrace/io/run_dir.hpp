#pragma once
// The run directory: one recorded drive (simulated or real), the input of offline teach/repeat.
// Layout (documented in docs/run-directory.md):
//   calibration.json  camera intrinsics, stereo baseline, T_robot_camera, laser geometry
//   frames.csv        index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw (gt_* empty when
//   unknown) left/NNNNNN.png   rectified left images (8-bit grey or colour) right/NNNNNN.png
//   rectified right images (optional) laser.csv         index,time_s,range_0,...,range_{n-1}
//   (metres; 0 = no return) summary.json      what the recorder measured
#include "retrace/common/config.hpp"
#include "retrace/geometry/camera.hpp"
#include "retrace/geometry/se3.hpp"
#include "retrace/sensors/laser.hpp"

#include <opencv2/core.hpp>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace retrace {

struct Calibration {
  StereoCamera stereo;
  SE3 T_robot_camera = SE3::Identity();  ///< left camera in the robot base frame
  LaserGeometry laser;
};

struct FrameRecord {
  int index = 0;
  double time_s = 0;
  Pose2 odom;                         ///< T_o_r from wheel odometry
  std::optional<Pose2> ground_truth;  ///< T_w_r, evaluation only
};

/// Writes a run directory frame by frame.
class RunDirWriter {
 public:
  RunDirWriter(const std::filesystem::path& dir, const Calibration& calib, bool with_right);
  ~RunDirWriter();
  RunDirWriter(const RunDirWriter&) = delete;  // owns open files
  RunDirWriter& operator=(const RunDirWriter&) = delete;
  /// `depth`: metres (CV_32F) or empty.
  void add(const FrameRecord& rec, const cv::Mat& left, const cv::Mat& right, const LaserScan& scan,
           const cv::Mat& depth = {});
  /// Flushes; throws InputError naming the CSV file that could not be written (add() throws the
  /// same at the frame a write fails).
  void close();
  int frames() const { return frames_; }

 private:
  void check_streams() const;
  std::filesystem::path dir_;
  bool with_right_;
  int frames_ = 0;
  struct Files;
  std::unique_ptr<Files> files_;
};

/// Most frames a run directory may have (28 hours at 10 Hz): frames.csv is refused beyond.
inline constexpr size_t kMaxRunFrames = 1000000;
/// Bound on odometry and ground-truth coordinates (metres) in frames.csv.
inline constexpr double kMaxCoordinate = 1e6;

/// Reads a run directory; images are loaded on demand. frames.csv and laser.csv are read by the
/// names in their header line (any order of frames.csv's columns; gt_* optional); laser.csv
/// rows must follow frames.csv's, with calibration.json's laser.count ranges each. Images are
/// checked by their header against calibration.json's size before they are decoded.
class RunDir {
 public:
  explicit RunDir(const std::filesystem::path& dir);  ///< throws InputError on bad layout
  const Calibration& calibration() const { return calib_; }
  const std::vector<FrameRecord>& frames() const { return frames_; }
  bool has_right() const { return has_right_; }
  bool has_laser() const { return !scans_.empty(); }
  bool has_depth() const { return has_depth_; }
  cv::Mat depth(int i) const;  ///< metres (CV_32F); throws InputError when unreadable
  cv::Mat left(int i) const;   ///< 8-bit grey; throws InputError when unreadable
  cv::Mat right(int i) const;  ///< 8-bit grey; throws InputError when unreadable
  const LaserScan& laser(int i) const { return scans_.at(i); }
  const std::filesystem::path& path() const { return dir_; }
  /// Frames whose odometry is not finite (NaN in frames.csv): kept, for callers to skip.
  int non_finite_odometry() const { return non_finite_odometry_; }
  std::filesystem::path left_path(int i) const;
  std::filesystem::path right_path(int i) const;
  std::filesystem::path depth_path(int i) const;

 private:
  std::filesystem::path dir_;
  Calibration calib_;
  std::vector<FrameRecord> frames_;
  std::vector<LaserScan> scans_;
  bool has_right_ = false;
  bool has_depth_ = false;
  int non_finite_odometry_ = 0;
  void read_frames();
  void read_laser();
};

/// Refuses a run directory that cannot make a correct map, with an InputError naming the file,
/// frame and field: a T_robot_camera that is not a rotation or is the identity (camera axes not
/// mapped to the robot's), a zero, negative or missing stereo baseline when teaching from stereo,
/// decreasing or duplicate timestamps, and odometry jumps implausible between consecutive frames
/// (shuffled frames): a step beyond `max_jump_factor` times the median step and `min_jump_m`.
struct TeachInputLimits {
  double max_jump_factor = 10;
  double min_jump_m = 1.0;
};
void check_run_for_teach(const RunDir& run, const TeachInputLimits& limits = {});

/// Refuses a run that cannot be repeated correctly (InputError naming the file and frame):
/// decreasing or duplicate timestamps (the controller's rate limits and timers need time to
/// advance), odometry jumps as check_run_for_teach refuses them, and check_run_images.
void check_run_for_repeat(const RunDir& run, const TeachInputLimits& limits = {});

/// Refuses a run in which more than half the frames have no image file (left, and right or
/// depth when the run has them): a frames.csv that does not describe its images. Only looks the
/// files up; part of check_run_for_teach, and run by repeat.
void check_run_images(const RunDir& run);

/// Plausible intrinsics for the image size: width and height within the image caps, fx and fy
/// between 0.1 and 20 times the longer side (a field of view of 157 to 2.9 degrees) and within a
/// factor of 2 of each other, the principal point inside the image. Errors name
/// `c`'s file and section ("camera.fx").
void validate_camera(const PinholeCamera& cam, const ConfigCheck& c);

/// Reads calibration.json (at most kMaxCalibrationBytes): unknown keys are errors with the
/// closest known key, every value is type- and range-checked (validate_camera, the baseline in
/// [0, 10] m, T_robot_camera finite, validate_laser_geometry), errors naming the file and field.
void save_calibration(const std::filesystem::path& file, const Calibration& c);
Calibration load_calibration(const std::filesystem::path& file);
std::string image_name(int index);

}  // namespace retrace
