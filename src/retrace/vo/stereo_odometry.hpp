#pragma once
// Stereo visual odometry: frame-to-frame PnP of the previous frame's stereo points in the new left
// image, predicted by constant velocity. An odometry source for recordings without wheel
// odometry (`retrace import kitti --odometry vo`); it drifts, as any odometry does.
#include "retrace/features/frontend.hpp"
#include "retrace/matching/matcher.hpp"
#include "retrace/pnp/pnp.hpp"

#include <optional>

namespace retrace {

/// Outdoor-friendly frontend: more features, spread over a 16 x 5 grid, points from 2 to 60 m
/// (distant points fix rotation; points nearer than 2 m change too much between frames). On
/// KITTI this halves the rotation drift of the default frontend (docs/real-data.md).
inline FrontendConfig vo_frontend() {
  FrontendConfig f;
  f.max_features = 2000;
  f.grid_cols = 16, f.grid_rows = 5;
  f.max_depth = 60;
  f.min_depth = 2.0;
  return f;
}

/// The constant-velocity prediction is a hint for RANSAC, not a bound on the answer.
inline PnpConfig vo_pnp() {
  PnpConfig p;
  p.max_prior_m = 0, p.max_prior_deg = 0;
  return p;
}

struct StereoVoConfig {
  FrontendConfig frontend = vo_frontend();
  MatchConfig match{
      .radius_px = 30, .max_hamming = 64, .ratio = 0.85, .grid_cell_px = 32, .grid_per_cell = 3};
  WindowConfig windows;
  MotionSigma sigma{.lateral_m = 0.3,
                    .vertical_m = 0.1,
                    .forward_m = 0.5,
                    .yaw_deg = 3.0,
                    .tilt_deg = 1.0};  ///< change of velocity between frames
  MotionSigma unknown_sigma{.lateral_m = 1.0,
                            .vertical_m = 0.3,
                            .forward_m = 2.0,
                            .yaw_deg = 8.0,
                            .tilt_deg = 2.0};  ///< first frame and after a failure
  PnpConfig pnp = vo_pnp();

  template <class V>
  void visit(V& v) {
    v.section("frontend", frontend), v.section("match", match), v.section("windows", windows);
    v.section("sigma", sigma), v.section("unknown_sigma", unknown_sigma), v.section("pnp", pnp);
  }
};

struct VoStep {
  SE3 T_c0_c = SE3::Identity();  ///< camera pose in the first frame's camera
  bool tracked = false;          ///< false: PnP failed, constant velocity assumed
  int inliers = 0;
};

class StereoOdometry {
 public:
  StereoOdometry(const StereoCamera& camera, StereoVoConfig cfg = {});
  /// Feeds the next rectified stereo pair (8-bit grey).
  VoStep add(const cv::Mat& left, const cv::Mat& right);
  int frames() const { return frames_; }
  int failures() const { return failures_; }

 private:
  StereoCamera camera_;
  StereoVoConfig cfg_;
  Frontend frontend_;
  std::optional<FrameFeatures> prev_;
  SE3 T_c0_c_ = SE3::Identity();
  SE3 T_c_prev_velocity_ = SE3::Identity();  ///< last motion, T_{i}_{i-1}
  bool velocity_known_ = false;
  int frames_ = 0, failures_ = 0;
};

}  // namespace retrace
