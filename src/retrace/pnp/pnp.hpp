#pragma once
// PnP: RANSAC on minimal sets, then the paper's Gauss-Newton (Sec. III-C.1) on the inliers, and a
// verdict.
//
// Notation: the paper solves min sum_n || [K (R p_n + t)]_{1:2} - u_n ||^2 for the transform that
// maps keyframe points p_n (keyframe camera frame) into the current camera, and calls it T^i_k. In
// our convention (DESIGN.md) that transform is T_c_k: p_c = T_c_k * p_k. The paper's goal formula
// T^k_{g0} = inv(T^i_k) T^i_{S(i)} uses T^i_k as the pose of the current frame in the keyframe,
// i.e. T_k_c = inv(T_c_k).
//
// Why RANSAC: Gauss-Newton from the identity or from an odometry prior only converges inside a
// small basin; at a few metres of baseline (or with a third of the matches wrong) the reweighted
// iterations drift to a wrong minimum. A prior is used as-is only when it already explains enough
// of the correspondences ("trusted"); otherwise minimal sets (3 points, OpenCV's AP3P as the
// minimal solver) propose poses, scored by their inlier count.
#include "retrace/common/config.hpp"
#include "retrace/geometry/camera.hpp"
#include "retrace/geometry/se3.hpp"

#include <optional>
#include <vector>

namespace retrace {

struct PnpConfig {
  int max_iterations = 30;       ///< Gauss-Newton iterations per refinement round
  double cost_tolerance = 1e-6;  ///< relative decrease of the robust cost below this: converged
  double huber_px = 1.5;         ///< robust kernel width
  double outlier_px = 4.0;       ///< residual beyond this: outlier (RANSAC and refinement)
  int prune_rounds = 3;          ///< re-select inliers and refine again
  // RANSAC
  bool ransac = true;  ///< false: only Gauss-Newton from the prior or identity (the paper)
  int ransac_max_iterations = 500;
  int ransac_min_iterations = 30;
  double ransac_confidence = 0.999;
  int seed = 1;  ///< the solver's own random generator is seeded with this on every call
  // Verdict
  int min_inliers = 12;
  double min_inlier_ratio = 0.25;
  double max_rms_px = 2.0;
  int spread_grid = 4;        ///< the image is split into spread_grid x spread_grid cells ...
  int min_spread_cells = 4;   ///< ... and the inliers must occupy at least this many
  double max_prior_m = 1.0;   ///< with a prior: the solution must lie this close to it
  double max_prior_deg = 30;  ///< (0 disables the check)

  template <class V>
  void visit(V& v) {
    v("max_iterations", max_iterations), v("cost_tolerance", cost_tolerance),
        v("huber_px", huber_px);
    v("outlier_px", outlier_px), v("prune_rounds", prune_rounds), v("ransac", ransac);
    v("ransac_max_iterations", ransac_max_iterations),
        v("ransac_min_iterations", ransac_min_iterations);
    v("ransac_confidence", ransac_confidence), v("seed", seed), v("min_inliers", min_inliers);
    v("min_inlier_ratio", min_inlier_ratio), v("max_rms_px", max_rms_px),
        v("spread_grid", spread_grid);
    v("min_spread_cells", min_spread_cells), v("max_prior_m", max_prior_m),
        v("max_prior_deg", max_prior_deg);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

/// Why a solution was rejected (the first failed check), for logs and tests.
enum class PnpVerdict {
  Good,
  TooFewPoints,
  NoHypothesis,
  NotConverged,
  FewInliers,
  LowInlierRatio,
  HighResidual,
  Clustered,
  FarFromPrior
};
const char* to_string(PnpVerdict v);

struct PnpResult {
  SE3 T_c_p = SE3::Identity();  ///< maps the points' frame into the camera frame
  bool converged = false;
  bool ok = false;  ///< the verdict: Good
  PnpVerdict verdict = PnpVerdict::TooFewPoints;
  int inliers = 0;
  double rms_px = 0;  ///< RMS reprojection error of the inliers
  int iterations = 0;
  int ransac_iterations = 0;  ///< 0 when the prior was trusted (or RANSAC is off)
  bool prior_trusted = false;
  int spread_cells = 0;
  std::vector<uint8_t> inlier_mask;
  /// Covariance of the left perturbation [dt, dtheta] of T_c_p at the solution, from the inliers'
  /// Jacobians and their residual variance: sigma^2 (J^T J)^-1. Its top-left 3x3 block is the
  /// camera centre's covariance in the camera's own axes (z ahead): points all far ahead leave
  /// the forward distance weakly observed even when the pose reprojects well. Zero when unsolved.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  /// Standard deviation of the camera's position along its optical axis, from `covariance`.
  double forward_sigma_m() const;
};

/// Reprojection residual e = pi(T p) - u and its Jacobian with respect to a left perturbation
/// T <- exp(dxi) T, dxi = [dt, dtheta]:  de/dxi = de/dp' * [I, -p'^]  (paper Eqs. 9-11).
/// Returns false when the point is behind the camera.
bool reprojection_jacobian(const SE3& T, const Vec3& p, const Vec2& u, const PinholeCamera& K,
                           Vec2& e, Eigen::Matrix<double, 2, 6>& J);

/// Solves T_c_p from 3D points (frame p) and their pixels in the camera. `prior`: a predicted
/// T_c_p (from odometry), trusted when enough points agree with it, and then also a bound on
/// the answer (max_prior_m/deg). Deterministic: the RANSAC generator is seeded from `cfg.seed`.
PnpResult solve_pnp(const std::vector<Vec3>& points, const std::vector<Vec2>& pixels,
                    const PinholeCamera& K, const PnpConfig& cfg = {},
                    const std::optional<SE3>& prior = std::nullopt);

}  // namespace retrace
