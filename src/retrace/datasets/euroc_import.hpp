#pragma once
// Converts a EuRoC MAV recording (the ASL layout: mav0/cam0 and mav0/cam1 with data.csv, data/
// and sensor.yaml; mav0/state_groundtruth_estimate0/data.csv) into a run directory: the stereo
// pair is rectified (radial-tangential distortion removed, rows aligned) into the run directory's
// pinhole stereo calibration, docs/real-data.md.
//
// Frames (EuRoC's notation): B the body (IMU) frame, S a sensor, R the ground-truth world (z up).
// sensor.yaml's T_BS is the camera in the body frame; the ground truth gives T_RB over time. The
// rectified left camera L is cam0 turned by the rectification: T_B_L = T_BS(cam0) * T_cam0_L.
// With T_robot_body (the body in the robot frame: robot x forward, y left, z up),
//   T_robot_camera = T_robot_body * T_B_L
// and the planar ground truth of frame i is the (x, y, yaw) of T_R_robot_i = T_RB_i *
// T_robot_body^-1 in the gravity-aligned world, re-expressed relative to the first frame of the
// recording that has ground truth (so imports with different --offset share one world frame).
#include "retrace/datasets/import.hpp"

#include <filesystem>

namespace retrace {

/// The VI-sensor body frame on the EuRoC MAV as a robot: body x points up, y right and z forward
/// (the cameras look along body z), so robot x = body z, robot y = -body y, robot z = body x.
SE3 euroc_T_robot_body();

struct EurocImportOptions {
  SE3 T_robot_body = euroc_T_robot_body();
  ImportOdometry odometry = ImportOdometry::Drift;
  OdometryDrift drift;
  int stride = 1, offset = 0;  ///< import frames offset, offset + stride, ... (of the stereo
                               ///< frames that have ground truth)
  double alpha = 0;            ///< cv::stereoRectify's free scaling: 0 = only valid pixels
  double max_gt_gap_s = 0.05;  ///< ground truth interpolated between samples at most this apart
};

/// One camera of sensor.yaml.
struct EurocCamera {
  int width = 0, height = 0;
  double fu = 0, fv = 0, cu = 0, cv = 0;
  std::vector<double> distortion;  ///< k1, k2, p1, p2 (radial-tangential)
  SE3 T_BS = SE3::Identity();
};

/// Reads a EuRoC camera sensor.yaml. Throws InputError naming the file and the field.
EurocCamera read_euroc_camera(const std::filesystem::path& file);

/// Reads SRC (the folder holding mav0/, or mav0/ itself), writes the run directory OUT.
/// Throws InputError naming the file on bad input.
ImportReport import_euroc(const std::filesystem::path& src, const std::filesystem::path& out,
                          const EurocImportOptions& opt);

}  // namespace retrace
