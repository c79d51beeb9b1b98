#pragma once
// What the dataset importers (KITTI, TUM RGB-D, EuRoC MAV) share: the conversion of a 6-DoF
// camera pose into planar robot odometry, the odometry drift model, and the loop that writes the
// run directory (images, calibration.json, frames.csv, summary.json); docs/real-data.md.
//
// A data set gives 6-DoF poses of the camera, T_c0_ci (camera i in camera 0). A ground robot's
// odometry is planar, T_o_r = (x, y, yaw). With T_robot_camera (the camera in the robot frame):
//   T_w_ri = T_robot_camera * T_c0_ci * T_robot_camera^-1     (the world = robot frame at frame 0)
// and the planar pose keeps x, y and the heading atan2(R10, R00) and drops height, roll and
// pitch. Odometry is that ground truth exactly, ground truth with injected drift, or our stereo
// visual odometry over the imported images.
#include "retrace/geometry/se3.hpp"
#include "retrace/io/run_dir.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace retrace {

/// Odometry error model applied per step to the true planar increment (dx, dy, dyaw) over the
/// step's length d: dx, dy scaled by (1 + scale_bias + N(0, scale_noise)); dyaw plus
/// yaw_bias_deg_per_m * d + N(0, yaw_noise_deg * sqrt(d)). A systematic part (wrong wheel radius,
/// gyro bias) plus a random walk, as wheel odometry drifts.
struct OdometryDrift {
  double scale_bias = 0.02;
  double scale_noise = 0.01;
  double yaw_bias_deg_per_m = 0.1;
  double yaw_noise_deg = 0.05;
  uint32_t seed = 1;
};

/// Where an importer's odometry comes from.
enum class ImportOdometry {
  GroundTruth,  ///< odometry = ground truth exactly
  Drift,        ///< ground truth with the drift model injected
  Vision        ///< stereo visual odometry (src/retrace/vo) over the imported frames
};

/// The drift model's options checked (finite, within ranges a wheel odometry could have),
/// errors naming the option (--drift-scale-noise ...); `what` is "import kitti" or the like.
void check_import_options(const OdometryDrift& d, const std::string& what);

/// "gt", "drift" or "vo"; throws InputError naming the option otherwise.
ImportOdometry parse_import_odometry(const std::string& s);
const char* describe(ImportOdometry o);  ///< "ground truth", ...

struct ImportReport {
  int frames = 0;
  double distance_m = 0;
  double odometry_drift_percent = 0;  ///< end-point odometry error over the distance
  int vo_failures = 0;                ///< frames visual odometry could not track
  double vo_ms_per_frame = 0;         ///< median time of a visual odometry step
  int dropped_frames = 0;             ///< source frames not imported (set by the importer)
};

/// Planar robot pose from a camera pose in the first camera's frame (see the header comment).
Pose2 planar_robot_pose(const SE3& T_c0_ci, const SE3& T_robot_camera);

/// Odometry from true planar poses with the drift model (first pose kept exactly).
std::vector<Pose2> drifted_odometry(const std::vector<Pose2>& truth, const OdometryDrift& drift);

/// One frame to import.
struct ImportedFrame {
  int index = 0;  ///< frames.csv index and image name
  double time_s = 0;
  Pose2 truth;  ///< planar ground truth T_w_r
};

struct ImportSettings {
  std::string format;  ///< "kitti", ..., for messages
  ImportOdometry odometry = ImportOdometry::Drift;
  OdometryDrift drift;
  bool right = false;  ///< the writer writes right/ images (needed for ImportOdometry::Vision)
  bool depth = false;  ///< ... depth/ images
};

/// Writes `frames[k]`'s images into OUT/left/NAME (and right/ or depth/ as announced in the
/// settings), NAME = image_name(frames[k].index). Throws InputError on unreadable input.
using ImageWriter = std::function<void(size_t k, const std::string& name)>;

/// The importers' common loop: creates OUT's folders, writes calibration.json, every frame's
/// images, then computes the odometry (visual odometry reads the images just written), writes
/// frames.csv and summary.json (the report, the drift model, and `summary` merged in).
ImportReport write_imported_run(const std::filesystem::path& out, const Calibration& calib,
                                const std::vector<ImportedFrame>& frames,
                                const ImageWriter& write_images, const ImportSettings& settings,
                                const nlohmann::json& summary = nlohmann::json::object());

}  // namespace retrace
