#pragma once
// Converts a KITTI-odometry-style recording (rectified stereo images, calib.txt, poses.txt,
// optional times.txt) into a run directory (docs/run-directory.md, docs/real-data.md).
//
// KITTI gives 6-DoF poses of the left camera, T_c0_ci (camera i in camera 0). A ground robot's
// odometry is planar, T_o_r = (x, y, yaw). With T_robot_camera (the camera in the robot frame):
//   T_w_ri = T_robot_camera * T_c0_ci * T_robot_camera^-1     (the world = robot frame at frame 0)
// and the planar pose keeps x, y and the heading atan2(R10, R00) and drops height, roll and
// pitch. Odometry is either that ground truth exactly or ground truth with injected drift.
#include "retrace/geometry/se3.hpp"

#include <cstdint>
#include <filesystem>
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

/// The KITTI left camera on the car, as a robot-frame transform: camera z forward = robot x,
/// camera x right = robot -y, camera y down = robot -z; 1.65 m above the robot origin.
SE3 kitti_T_robot_camera();

struct KittiImportOptions {
  SE3 T_robot_camera = kitti_T_robot_camera();
  enum class Odometry {
    GroundTruth,  ///< odometry = ground truth exactly
    Drift,        ///< ground truth with `drift` injected
    Vision        ///< stereo visual odometry (src/retrace/vo) over the imported frames
  };
  Odometry odometry = Odometry::Drift;
  OdometryDrift drift;
  int stride = 1, offset = 0;  ///< import source frames offset, offset + stride, ...
  double rate_hz = 10;         ///< frame times when times.txt is absent
};

struct KittiImportReport {
  int frames = 0;
  double distance_m = 0;
  double odometry_drift_percent = 0;  ///< end-point odometry error over the distance
  int vo_failures = 0;                ///< frames visual odometry could not track
};

/// Planar robot pose from a camera pose in the first camera's frame (see the header comment).
Pose2 planar_robot_pose(const SE3& T_c0_ci, const SE3& T_robot_camera);

/// Odometry from true planar poses with the drift model (first pose kept exactly).
std::vector<Pose2> drifted_odometry(const std::vector<Pose2>& truth, const OdometryDrift& drift);

/// Reads SRC, writes the run directory OUT. Throws InputError naming the file on bad input.
KittiImportReport import_kitti(const std::filesystem::path& src, const std::filesystem::path& out,
                               const KittiImportOptions& opt);

}  // namespace retrace
