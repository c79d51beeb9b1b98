#include "retrace/pnp/pnp.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>

namespace retrace {

bool reprojection_jacobian(const SE3& T, const Vec3& p, const Vec2& u, const PinholeCamera& K,
                           Vec2& e, Eigen::Matrix<double, 2, 6>& J) {
  const Vec3 q = T * p;  // p' = R p + t
  if (q.z() < 1e-3) return false;
  const double iz = 1.0 / q.z(), iz2 = iz * iz;
  e = Vec2(K.fx * q.x() * iz + K.cx, K.fy * q.y() * iz + K.cy) - u;
  // de/dp' (paper Eq. 10)
  Eigen::Matrix<double, 2, 3> de_dq;
  de_dq << K.fx * iz, 0, -K.fx * q.x() * iz2, 0, K.fy * iz, -K.fy * q.y() * iz2;
  // dp'/dxi = [I, -p'^] (paper Eq. 11)
  Eigen::Matrix<double, 3, 6> dq_dxi;
  dq_dxi.leftCols<3>().setIdentity();
  dq_dxi.rightCols<3>() = -hat(q);
  J = de_dq * dq_dxi;
  return true;
}

namespace {

struct GnOutcome {
  bool converged = false;
  int iterations = 0;
};

/// Iteratively reweighted Gauss-Newton over the points flagged in `use` (paper Eq. 12 with Huber
/// weights): dxi = -(J^T W J)^{-1} J^T W e, applied as T <- exp(dxi) T.
GnOutcome gauss_newton(const std::vector<Vec3>& P, const std::vector<Vec2>& U,
                       const std::vector<uint8_t>& use, const PinholeCamera& K,
                       const PnpConfig& cfg, SE3& T) {
  GnOutcome out;
  Eigen::Matrix<double, 2, 6> J;
  Vec2 e;
  for (int it = 0; it < cfg.max_iterations; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Vec6 g = Vec6::Zero();
    int n = 0;
    for (size_t i = 0; i < P.size(); ++i) {
      if (!use[i] || !reprojection_jacobian(T, P[i], U[i], K, e, J)) continue;
      const double r = e.norm();
      const double w = r <= cfg.huber_px ? 1.0 : cfg.huber_px / r;
      H.noalias() += w * J.transpose() * J;
      g.noalias() += w * J.transpose() * e;
      ++n;
    }
    out.iterations = it + 1;
    if (n < 4) return out;
    const Vec6 dxi = -H.ldlt().solve(g);
    if (!dxi.allFinite()) return out;
    T = se3_left_update(dxi, T);
    if (dxi.norm() < cfg.convergence_eps) {
      out.converged = true;
      return out;
    }
  }
  // Not below eps within the budget: accept a step that has become tiny relative to the pose.
  return out;
}

PnpResult robust_solve(const std::vector<Vec3>& P, const std::vector<Vec2>& U,
                       const PinholeCamera& K, const PnpConfig& cfg, const SE3& init) {
  PnpResult res;
  res.T_c_p = init;
  std::vector<uint8_t> use(P.size(), 1);
  GnOutcome g;
  for (int round = 0; round <= cfg.prune_rounds; ++round) {
    g = gauss_newton(P, U, use, K, cfg, res.T_c_p);
    res.iterations += g.iterations;
    // Prune outliers with a threshold that tightens from 4x to 1x over the rounds.
    const double th =
        cfg.outlier_px * (round < cfg.prune_rounds ? (cfg.prune_rounds - round) + 1.0 : 1.0);
    Eigen::Matrix<double, 2, 6> J;
    Vec2 e;
    for (size_t i = 0; i < P.size(); ++i)
      use[i] = reprojection_jacobian(res.T_c_p, P[i], U[i], K, e, J) && e.norm() < th;
  }
  res.converged = g.converged;
  double sum = 0;
  Eigen::Matrix<double, 2, 6> J;
  Vec2 e;
  for (size_t i = 0; i < P.size(); ++i)
    if (use[i] && reprojection_jacobian(res.T_c_p, P[i], U[i], K, e, J))
      sum += e.squaredNorm(), ++res.inliers;
  res.rms_px = res.inliers ? std::sqrt(sum / res.inliers) : 0;
  res.inlier_mask = std::move(use);
  res.ok = res.converged && is_finite(res.T_c_p) && res.inliers >= cfg.min_inliers &&
           res.inliers >= cfg.min_inlier_ratio * static_cast<double>(P.size());
  return res;
}

}  // namespace

PnpResult solve_pnp(const std::vector<Vec3>& P, const std::vector<Vec2>& U, const PinholeCamera& K,
                    const PnpConfig& cfg, const SE3& init) {
  if (P.size() != U.size())
    throw std::invalid_argument("solve_pnp: points and pixels differ in count");
  PnpResult res;
  if (P.size() < 4) return res;
  res = robust_solve(P, U, K, cfg, init);
  if (res.ok || !cfg.ransac_fallback || P.size() < 6) return res;
  // Fallback initialisation: identity (or the prior) was too far off. RANSAC on minimal sets
  // gives a start inside the basin of convergence; Gauss-Newton then refines as before.
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  for (size_t i = 0; i < P.size(); ++i) {
    obj.emplace_back(static_cast<float>(P[i].x()), static_cast<float>(P[i].y()),
                     static_cast<float>(P[i].z()));
    img.emplace_back(static_cast<float>(U[i].x()), static_cast<float>(U[i].y()));
  }
  const cv::Matx33d Kcv(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  cv::Mat rvec, tvec;
  std::vector<int> inl;
  cv::setRNGSeed(12345);  // deterministic
  if (!cv::solvePnPRansac(obj, img, Kcv, cv::noArray(), rvec, tvec, false, 200,
                          static_cast<float>(cfg.outlier_px), 0.999, inl, cv::SOLVEPNP_EPNP))
    return res;
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  Mat3 R;
  cv::cv2eigen(Rcv, R);
  SE3 T = SE3::Identity();
  T.linear() = R;
  T.translation() = Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  if (!is_finite(T)) return res;
  PnpResult second = robust_solve(P, U, K, cfg, T);
  second.used_fallback = true;
  return second.ok || second.inliers > res.inliers ? second : res;
}

void PnpConfig::validate(const ConfigCheck& c) const {
  c.in_range("max_iterations", max_iterations, 1, 1000);
  c.positive("convergence_eps", convergence_eps);
  c.positive("huber_px", huber_px);
  c.positive("outlier_px", outlier_px);
  c.in_range("prune_rounds", prune_rounds, 0, 100);
  c.in_range("min_inliers", min_inliers, 4, 100000);
  c.in_range("min_inlier_ratio", min_inlier_ratio, 0, 1);
}

}  // namespace retrace
