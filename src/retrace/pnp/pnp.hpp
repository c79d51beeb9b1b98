#pragma once
// Gauss-Newton PnP as derived in the paper (Sec. III-C.1), made robust.
//
// Notation: the paper solves min sum_n || [K (R p_n + t)]_{1:2} - u_n ||^2 for the transform that
// maps keyframe points p_n (keyframe camera frame) into the current camera, and calls it T^i_k. In
// our convention (DESIGN.md) that transform is T_c_k: p_c = T_c_k * p_k. The paper's goal formula
// T^k_{g0} = inv(T^i_k) T^i_{S(i)} uses T^i_k as the pose of the current frame in the keyframe,
// i.e. T_k_c = inv(T_c_k).
#include "retrace/common/config.hpp"
#include "retrace/geometry/camera.hpp"
#include "retrace/geometry/se3.hpp"

#include <vector>

namespace retrace {

struct PnpConfig {
  int max_iterations = 30;
  double convergence_eps = 1e-7;  ///< |delta xi| below this: converged
  double huber_px = 1.5;          ///< robust kernel width
  double outlier_px = 3.0;        ///< residual beyond this: pruned as an outlier
  int prune_rounds = 3;
  int min_inliers = 12;
  double min_inlier_ratio = 0.25;
  bool ransac_fallback = true;  ///< re-initialise with RANSAC when identity/prior init fails

  template <class V>
  void visit(V& v) {
    v("max_iterations", max_iterations), v("convergence_eps", convergence_eps),
        v("huber_px", huber_px);
    v("outlier_px", outlier_px), v("prune_rounds", prune_rounds), v("min_inliers", min_inliers);
    v("min_inlier_ratio", min_inlier_ratio), v("ransac_fallback", ransac_fallback);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

struct PnpResult {
  SE3 T_c_p = SE3::Identity();  ///< maps the points' frame into the camera frame
  bool converged = false;
  bool ok = false;  ///< converged, enough inliers: the verdict
  int inliers = 0;
  double rms_px = 0;  ///< RMS reprojection error of the inliers
  int iterations = 0;
  bool used_fallback = false;
  std::vector<uint8_t> inlier_mask;
};

/// Reprojection residual e = pi(T p) - u and its Jacobian with respect to a left perturbation
/// T <- exp(dxi) T, dxi = [dt, dtheta]:  de/dxi = de/dp' * [I, -p'^]  (paper Eqs. 9-11).
/// Returns false when the point is behind the camera.
bool reprojection_jacobian(const SE3& T, const Vec3& p, const Vec2& u, const PinholeCamera& K,
                           Vec2& e, Eigen::Matrix<double, 2, 6>& J);

/// Solves T_c_p from 3D points (frame p) and their pixels in the camera. `init` defaults to the
/// identity, as in the paper.
PnpResult solve_pnp(const std::vector<Vec3>& points, const std::vector<Vec2>& pixels,
                    const PinholeCamera& K, const PnpConfig& cfg = {},
                    const SE3& init = SE3::Identity());

}  // namespace retrace
