#pragma once
// The KITTI odometry benchmark's relative error (the devkit's evaluate_odometry): for every start
// frame and every segment length L, the frame where the ground-truth path has grown by L is the
// segment's end; the error of the estimated relative pose over the segment, E = (T_est_0^-1
// T_est_1)^-1 (T_gt_0^-1 T_gt_1), gives a translation error |t(E)| / L and a rotation error
// angle(E) / L. Both are averaged over all segments of all lengths.
#include "retrace/geometry/se3.hpp"

#include <vector>

namespace retrace {

struct RelativeErrorAtLength {
  double length_m = 0;
  int segments = 0;
  double translation_percent = 0;  ///< mean |t(E)| / L, in percent
  double rotation_deg_per_m = 0;   ///< mean angle(E) / L
};

struct RelativeError {
  int segments = 0;                ///< over all lengths
  double translation_percent = 0;  ///< mean over all segments
  double rotation_deg_per_m = 0;
  std::vector<RelativeErrorAtLength> per_length;  ///< lengths without a segment are left out
};

/// `ground_truth` and `estimate`: poses of the same frames in any fixed frame each (only relative
/// poses are compared). `step`: start frames 0, step, 2 step, ... (the devkit uses 10).
RelativeError kitti_relative_error(const std::vector<SE3>& ground_truth,
                                   const std::vector<SE3>& estimate,
                                   const std::vector<double>& lengths_m, int step = 1);

}  // namespace retrace
