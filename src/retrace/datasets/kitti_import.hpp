#pragma once
// Converts a KITTI-odometry-style recording (rectified stereo images, calib.txt, poses.txt,
// optional times.txt) into a run directory (docs/run-directory.md, docs/real-data.md). KITTI's
// poses are T_c0_ci, the left camera i in camera 0; import.hpp turns them into planar robot poses.
#include "retrace/datasets/import.hpp"

#include <filesystem>

namespace retrace {

/// The KITTI left camera on the car, as a robot-frame transform: camera z forward = robot x,
/// camera x right = robot -y, camera y down = robot -z; 1.65 m above the robot origin.
SE3 kitti_T_robot_camera();

struct KittiImportOptions {
  SE3 T_robot_camera = kitti_T_robot_camera();
  using Odometry = ImportOdometry;
  Odometry odometry = Odometry::Drift;
  OdometryDrift drift;
  int stride = 1, offset = 0;  ///< import source frames offset, offset + stride, ...
  double rate_hz = 10;         ///< frame times when times.txt is absent
};

/// Reads SRC, writes the run directory OUT. Throws InputError naming the file on bad input.
ImportReport import_kitti(const std::filesystem::path& src, const std::filesystem::path& out,
                          const KittiImportOptions& opt);

}  // namespace retrace
