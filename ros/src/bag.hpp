#pragma once
// ROS 1 bags <-> run directories (docs/run-directory.md), so that recorded robot drives can be
// taught offline and simulated drives replayed on a robot stack. Valid C++17 and C++20: the CLI
// (C++20) calls it, the implementation includes ROS headers (C++17 only).
#include <filesystem>
#include <string>

namespace retrace::ros1 {

struct BagTopics {
  std::string left = "/camera/left/image_rect";
  std::string right = "/camera/right/image_rect";
  std::string depth = "/camera/depth_registered/image_rect";  ///< registered to the left camera
  std::string left_info = "/camera/left/camera_info";
  std::string right_info = "/camera/right/camera_info";
  std::string odom = "/odom";
  std::string scan = "/scan";
  std::string ground_truth = "/ground_truth";  ///< nav_msgs/Odometry, optional
  std::string base_frame = "base_link";        ///< camera and laser poses: /tf_static from here
};

struct BagImportSummary {
  int frames = 0;
  int skipped = 0;  ///< left images without odometry, or without their right/depth image
  bool right = false, depth = false, laser = false, ground_truth = false;
};

/// Reads a bag into a run directory: one frame per left image that has a right (or depth) image
/// with the same stamp; odometry and ground truth interpolated at its stamp, the nearest scan.
/// Throws InputError naming the missing topic or transform.
BagImportSummary import_bag(const std::filesystem::path& bag, const std::filesystem::path& run_dir,
                            const BagTopics& topics = {});

/// Writes a run directory as a bag (the topics above, /tf_static and /tf); returns the frames.
int export_bag(const std::filesystem::path& run_dir, const std::filesystem::path& bag,
               const BagTopics& topics = {});

}  // namespace retrace::ros1
