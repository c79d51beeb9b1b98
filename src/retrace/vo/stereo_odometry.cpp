#include "retrace/vo/stereo_odometry.hpp"

namespace retrace {

StereoOdometry::StereoOdometry(const StereoCamera& camera, StereoVoConfig cfg)
    : camera_(camera), cfg_(std::move(cfg)), frontend_(cfg_.frontend) {}

VoStep StereoOdometry::add(const cv::Mat& left, const cv::Mat& right) {
  FrameFeatures f = frontend_.extract(left);
  frontend_.triangulate_stereo(f, left, right, camera_);
  ++frames_;
  VoStep step;
  if (!prev_) {
    prev_ = std::move(f);
    step.tracked = true;
    return step;
  }
  // Windows around where constant velocity puts the previous frame's points.
  const auto windows = predicted_windows(prev_->points, T_c_prev_velocity_,
                                         velocity_known_ ? cfg_.sigma : cfg_.unknown_sigma,
                                         camera_.left, cfg_.windows);
  const auto matches = match_in_windows(windows, prev_->descriptors, f, cfg_.match);
  std::vector<Vec3> P;
  std::vector<Vec2> U;
  for (const auto& m : matches) {
    P.push_back(prev_->points[m.ref].cast<double>());
    U.emplace_back(f.keypoints[m.frame].x, f.keypoints[m.frame].y);
  }
  const PnpResult r = solve_pnp(P, U, camera_.left, cfg_.pnp, T_c_prev_velocity_);
  if (r.ok) {
    T_c_prev_velocity_ = r.T_c_p;
    velocity_known_ = true;
    step.tracked = true;
    step.inliers = r.inliers;
  } else {
    ++failures_;  // keep the last velocity: the best guess without vision
    velocity_known_ = false;
  }
  T_c0_c_ = T_c0_c_ * T_c_prev_velocity_.inverse();
  step.T_c0_c = T_c0_c_;
  prev_ = std::move(f);
  return step;
}

}  // namespace retrace
