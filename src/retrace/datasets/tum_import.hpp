#pragma once
// Converts a TUM RGB-D recording (rgb.txt, depth.txt, groundtruth.txt with rgb/ and depth/
// folders) into a run directory with depth images (docs/real-data.md). The camera pose ground
// truth becomes planar robot odometry as for KITTI (kitti_import.hpp): T_c0_ci is the pose of
// camera i in the first imported camera, from groundtruth.txt's T_w_ci.
#include "retrace/datasets/import.hpp"
#include "retrace/datasets/kitti_import.hpp"
#include "retrace/geometry/camera.hpp"

#include <filesystem>

namespace retrace {

/// Intrinsics of the TUM "freiburg3" sequences, whose images are already undistorted.
PinholeCamera tum_freiburg3_camera();

struct TumImportOptions {
  PinholeCamera camera = tum_freiburg3_camera();  ///< width/height are read from the images
  SE3 T_robot_camera = kitti_T_robot_camera();    ///< camera z forward = robot x
  /// Ground truth or ground truth with `drift` (no stereo, so no visual odometry).
  ImportOdometry odometry = ImportOdometry::Drift;
  OdometryDrift drift;
  double depth_per_metre = 5000;        ///< TUM depth PNG units
  double max_time_difference_s = 0.02;  ///< rgb, depth and ground truth associated within this
  int stride = 1, offset = 0;
};

/// Reads SRC, writes the run directory OUT (left/ = the colour images, depth/ in millimetres).
/// Throws InputError naming the file on bad input.
ImportReport import_tum(const std::filesystem::path& src, const std::filesystem::path& out,
                        const TumImportOptions& opt);

}  // namespace retrace
