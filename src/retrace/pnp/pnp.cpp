#include "retrace/pnp/pnp.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>

namespace retrace {

const char* to_string(PnpVerdict v) {
  switch (v) {
    case PnpVerdict::Good:
      return "good";
    case PnpVerdict::TooFewPoints:
      return "too few points";
    case PnpVerdict::NoHypothesis:
      return "no hypothesis";
    case PnpVerdict::NotConverged:
      return "not converged";
    case PnpVerdict::FewInliers:
      return "few inliers";
    case PnpVerdict::LowInlierRatio:
      return "low inlier ratio";
    case PnpVerdict::HighResidual:
      return "high residual";
    case PnpVerdict::Clustered:
      return "inliers clustered in the image";
    case PnpVerdict::FarFromPrior:
      return "far from the prior";
  }
  return "?";
}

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

using Mask = std::vector<uint8_t>;
constexpr double kBehind = std::numeric_limits<double>::infinity();

/// Squared reprojection error, infinite behind the camera.
double squared_error(const SE3& T, const Vec3& p, const Vec2& u, const PinholeCamera& K) {
  const Vec3 q = T * p;
  if (q.z() < 1e-3) return kBehind;
  return (Vec2(K.fx * q.x() / q.z() + K.cx, K.fy * q.y() / q.z() + K.cy) - u).squaredNorm();
}

struct Support {
  int inliers = 0;
  double score = kBehind;  ///< MSAC: sum of errors truncated at the threshold (lower is better)
};

Support support(const SE3& T, const std::vector<Vec3>& P, const std::vector<Vec2>& U,
                const PinholeCamera& K, double th, Mask* mask = nullptr) {
  Support s;
  s.score = 0;
  const double th2 = th * th;
  if (mask) mask->assign(P.size(), 0);
  for (size_t i = 0; i < P.size(); ++i) {
    const double e2 = squared_error(T, P[i], U[i], K);
    if (e2 < th2) {
      ++s.inliers, s.score += e2;
      if (mask) (*mask)[i] = 1;
    } else {
      s.score += th2;
    }
  }
  return s;
}

/// Poses from three correspondences (up to four). OpenCV's AP3P is the minimal solver only; the
/// sampling, scoring and stopping are ours.
std::vector<SE3> minimal_poses(const std::vector<Vec3>& P, const std::vector<Vec2>& U,
                               const std::array<size_t, 3>& idx, const cv::Matx33d& Kcv) {
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (size_t i : idx) {
    obj.emplace_back(P[i].x(), P[i].y(), P[i].z());
    img.emplace_back(U[i].x(), U[i].y());
  }
  std::vector<cv::Mat> rvecs, tvecs;
  std::vector<SE3> out;
  try {
    cv::solveP3P(obj, img, Kcv, cv::noArray(), rvecs, tvecs, cv::SOLVEPNP_AP3P);
  } catch (const cv::Exception&) {
    return out;  // degenerate sample
  }
  for (size_t s = 0; s < rvecs.size(); ++s) {
    cv::Mat Rcv;
    cv::Rodrigues(rvecs[s], Rcv);
    SE3 T = SE3::Identity();
    Mat3 R;
    cv::cv2eigen(Rcv, R);
    T.linear() = R;
    T.translation() = Vec3(tvecs[s].at<double>(0), tvecs[s].at<double>(1), tvecs[s].at<double>(2));
    if (is_finite(T)) out.push_back(T);
  }
  return out;
}

/// Three distinct indices whose pixels are not nearly coincident (a degenerate sample).
bool draw_sample(std::mt19937& rng, const std::vector<Vec2>& U, std::array<size_t, 3>& idx) {
  std::uniform_int_distribution<size_t> pick(0, U.size() - 1);
  for (int attempt = 0; attempt < 20; ++attempt) {
    idx = {pick(rng), pick(rng), pick(rng)};
    if (idx[0] == idx[1] || idx[0] == idx[2] || idx[1] == idx[2]) continue;
    const Vec2 a = U[idx[1]] - U[idx[0]], b = U[idx[2]] - U[idx[0]];
    if (a.norm() < 5 || b.norm() < 5 || (U[idx[2]] - U[idx[1]]).norm() < 5) continue;
    if (std::abs(a.x() * b.y() - a.y() * b.x()) < 25) continue;  // collinear in the image
    return true;
  }
  return false;
}

struct Hypothesis {
  SE3 T = SE3::Identity();
  Support s;
  int iterations = 0;
};

/// RANSAC over minimal sets; `start` (the prior, if any) competes as one more hypothesis.
Hypothesis ransac(const std::vector<Vec3>& P, const std::vector<Vec2>& U, const PinholeCamera& K,
                  const PnpConfig& cfg, const std::optional<Hypothesis>& start) {
  Hypothesis best;
  if (start) best = *start;
  const cv::Matx33d Kcv(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  std::mt19937 rng(static_cast<uint32_t>(cfg.seed));
  const double n = static_cast<double>(P.size());
  // A pose with fewer inliers than min_inlier_ratio fails the verdict anyway, so never draw more
  // samples than finding an all-inlier sample at that ratio needs.
  int needed = cfg.ransac_max_iterations;
  const double w_min = std::clamp(cfg.min_inlier_ratio, 0.0, 0.999);
  if (w_min > 0) {
    const double k = std::log(1 - cfg.ransac_confidence) / std::log(1 - w_min * w_min * w_min);
    if (std::isfinite(k) && k < needed)
      needed = std::max(cfg.ransac_min_iterations, static_cast<int>(std::ceil(k)));
  }
  std::array<size_t, 3> idx{};
  int it = 0;
  for (; it < std::min(needed, cfg.ransac_max_iterations); ++it) {
    if (!draw_sample(rng, U, idx)) break;
    for (const SE3& T : minimal_poses(P, U, idx, Kcv)) {
      const Support s = support(T, P, U, K, cfg.outlier_px);
      if (s.inliers < best.s.inliers || (s.inliers == best.s.inliers && s.score >= best.s.score))
        continue;
      best.T = T, best.s = s;
      // Iterations for `confidence` of having drawn one all-inlier sample at this inlier ratio.
      const double w = std::min(0.999, best.s.inliers / n);
      if (w <= 0) continue;
      const double k = std::log(1 - cfg.ransac_confidence) / std::log(1 - w * w * w);
      if (std::isfinite(k) && k < cfg.ransac_max_iterations)
        needed = std::max(cfg.ransac_min_iterations, static_cast<int>(std::ceil(k)));
    }
  }
  best.iterations = it;
  return best;
}

/// Huber cost of one squared residual; points behind the camera cost like a far outlier so that
/// costs of different poses stay comparable.
double huber_cost(double e2, double k) {
  if (!std::isfinite(e2)) return 2 * k * 100 - k * k;
  const double r = std::sqrt(e2);
  return r <= k ? e2 : 2 * k * r - k * k;
}

double robust_cost(const SE3& T, const std::vector<Vec3>& P, const std::vector<Vec2>& U,
                   const Mask& use, const PinholeCamera& K, double k) {
  double c = 0;
  for (size_t i = 0; i < P.size(); ++i)
    if (use[i]) c += huber_cost(squared_error(T, P[i], U[i], K), k);
  return c;
}

struct GnOutcome {
  bool converged = false;
  int iterations = 0;
};

/// The paper's Gauss-Newton (Eq. 12) with Huber weights over the points in `use`:
/// dxi = -(J^T W J)^{-1} J^T W e, applied as T <- exp(dxi) T. Converged when the cost stops
/// decreasing (relative change below cost_tolerance, or no step, even halved, lowers it): a
/// correct pose whose last steps are merely small but not below some absolute eps is converged.
GnOutcome gauss_newton(const std::vector<Vec3>& P, const std::vector<Vec2>& U, const Mask& use,
                       const PinholeCamera& K, const PnpConfig& cfg, SE3& T) {
  GnOutcome out;
  Eigen::Matrix<double, 2, 6> J;
  Vec2 e;
  double cost = robust_cost(T, P, U, use, K, cfg.huber_px);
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
    Vec6 dxi = -H.ldlt().solve(g);
    if (!dxi.allFinite()) return out;
    bool decreased = false;
    for (int halving = 0; halving < 5 && !decreased; ++halving, dxi *= 0.5) {
      const SE3 candidate = se3_left_update(dxi, T);
      const double c = robust_cost(candidate, P, U, use, K, cfg.huber_px);
      if (c <= cost) {
        const double change = cost - c;
        T = candidate;
        decreased = true;
        if (change <= cfg.cost_tolerance * std::max(cost, 1e-12)) out.converged = true;
        cost = c;
      }
    }
    if (!decreased) out.converged = true;  // at the minimum to numerical precision
    if (out.converged) return out;
  }
  return out;
}

/// Gauss-Newton on `use`, then re-selects the inliers among all points and refines again, with a
/// threshold that tightens from `first_scale` x outlier_px to 1 x over the rounds.
GnOutcome refine(const std::vector<Vec3>& P, const std::vector<Vec2>& U, const PinholeCamera& K,
                 const PnpConfig& cfg, double first_scale, SE3& T, Mask& use, int& iterations) {
  GnOutcome g;
  for (int round = 0; round <= cfg.prune_rounds; ++round) {
    g = gauss_newton(P, U, use, K, cfg, T);
    iterations += g.iterations;
    const double steps = std::max(1, cfg.prune_rounds);
    const double scale = std::max(1.0, first_scale - (first_scale - 1.0) * (round + 1) / steps);
    Mask next;
    support(T, P, U, K, cfg.outlier_px * scale, &next);
    if (next == use && scale == 1.0) break;
    use = std::move(next);
  }
  return g;
}

int occupied_cells(const std::vector<Vec2>& U, const Mask& use, const PinholeCamera& K, int grid) {
  grid = std::max(1, grid);
  std::set<int> cells;
  for (size_t i = 0; i < U.size(); ++i) {
    if (!use[i]) continue;
    const int cx =
        std::clamp(static_cast<int>(U[i].x() * grid / std::max(1, K.width)), 0, grid - 1);
    const int cy =
        std::clamp(static_cast<int>(U[i].y() * grid / std::max(1, K.height)), 0, grid - 1);
    cells.insert(cy * grid + cx);
  }
  return static_cast<int>(cells.size());
}

/// sigma^2 (J^T J)^-1 over the inliers, sigma^2 the residual variance per coordinate (at least
/// (0.5 px)^2: a perfect fit does not make a pose certain). Zero when the system is degenerate.
Eigen::Matrix<double, 6, 6> pose_covariance(const std::vector<Vec3>& P, const std::vector<Vec2>& U,
                                            const Mask& use, const PinholeCamera& K, const SE3& T,
                                            double sum_sq, int inliers) {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 2, 6> J;
  Vec2 e;
  for (size_t i = 0; i < P.size(); ++i)
    if (use[i] && reprojection_jacobian(T, P[i], U[i], K, e, J)) H.noalias() += J.transpose() * J;
  const int dof = 2 * inliers - 6;
  if (dof <= 0) return Eigen::Matrix<double, 6, 6>::Zero();
  const double var = std::max(sum_sq / dof, 0.25);
  const Eigen::FullPivLU<Eigen::Matrix<double, 6, 6>> lu(H);
  if (!lu.isInvertible()) return Eigen::Matrix<double, 6, 6>::Zero();
  return var * lu.inverse();
}

/// Fills the statistics and the verdict. Each check guards against a failure seen in practice:
/// few or clustered inliers (a wrong pose fitted to a local cluster), a low ratio (aliasing),
/// a large residual (a wrong minimum), and disagreement with the prior.
void judge(const std::vector<Vec3>& P, const std::vector<Vec2>& U, const PinholeCamera& K,
           const PnpConfig& cfg, const std::optional<SE3>& prior, PnpResult& res) {
  double sum = 0;
  res.inliers = 0;
  for (size_t i = 0; i < P.size(); ++i) {
    if (!res.inlier_mask[i]) continue;
    const double e2 = squared_error(res.T_c_p, P[i], U[i], K);
    if (!std::isfinite(e2)) continue;
    sum += e2, ++res.inliers;
  }
  res.rms_px = res.inliers ? std::sqrt(sum / res.inliers) : 0;
  res.covariance = pose_covariance(P, U, res.inlier_mask, K, res.T_c_p, sum, res.inliers);
  res.spread_cells = occupied_cells(U, res.inlier_mask, K, cfg.spread_grid);
  auto verdict = [&] {
    if (!res.converged || !is_finite(res.T_c_p)) return PnpVerdict::NotConverged;
    if (res.inliers < cfg.min_inliers) return PnpVerdict::FewInliers;
    if (res.inliers < cfg.min_inlier_ratio * static_cast<double>(P.size()))
      return PnpVerdict::LowInlierRatio;
    if (res.rms_px > cfg.max_rms_px) return PnpVerdict::HighResidual;
    if (res.spread_cells < cfg.min_spread_cells) return PnpVerdict::Clustered;
    if (prior) {
      const SE3 d = prior->inverse() * res.T_c_p;
      if ((cfg.max_prior_m > 0 && d.translation().norm() > cfg.max_prior_m) ||
          (cfg.max_prior_deg > 0 && rotation_angle(d) * 180 / M_PI > cfg.max_prior_deg))
        return PnpVerdict::FarFromPrior;
    }
    return PnpVerdict::Good;
  };
  res.verdict = verdict();
  res.ok = res.verdict == PnpVerdict::Good;
}

}  // namespace

double PnpResult::forward_sigma_m() const {
  return std::sqrt(std::max(0.0, covariance(2, 2)));
}

PnpResult solve_pnp(const std::vector<Vec3>& P, const std::vector<Vec2>& U, const PinholeCamera& K,
                    const PnpConfig& cfg, const std::optional<SE3>& prior) {
  if (P.size() != U.size())
    throw std::invalid_argument("solve_pnp: points and pixels differ in count");
  PnpResult res;
  if (P.size() < 4) return res;
  const double n = static_cast<double>(P.size());
  const int enough =
      std::max(cfg.min_inliers, static_cast<int>(std::ceil(cfg.min_inlier_ratio * n)));
  // A prior that already explains enough correspondences is trusted: refine from it directly.
  std::optional<Hypothesis> start;
  if (prior && is_finite(*prior)) {
    start = Hypothesis{*prior, support(*prior, P, U, K, cfg.outlier_px), 0};
    res.prior_trusted = start->s.inliers >= enough;
  }
  SE3 T = prior && is_finite(*prior) ? *prior : SE3::Identity();
  Mask use(P.size(), 1);
  double first_scale = 1.0 + cfg.prune_rounds;  // from all points: start loose
  if (res.prior_trusted) {
    support(T, P, U, K, cfg.outlier_px, &use);
    first_scale = 1.0;
  } else if (cfg.ransac && P.size() >= 6) {
    const Hypothesis h = ransac(P, U, K, cfg, start);
    res.ransac_iterations = h.iterations;
    if (h.s.inliers < 4) {
      res.verdict = PnpVerdict::NoHypothesis;
      res.inlier_mask.assign(P.size(), 0);
      return res;
    }
    T = h.T;
    support(T, P, U, K, cfg.outlier_px, &use);
    first_scale = 1.0;
  }
  const GnOutcome g = refine(P, U, K, cfg, first_scale, T, use, res.iterations);
  res.T_c_p = T;
  res.converged = g.converged;
  res.inlier_mask = std::move(use);
  judge(P, U, K, cfg, prior, res);
  return res;
}

void PnpConfig::validate(const ConfigCheck& c) const {
  c.in_range("max_iterations", max_iterations, 1, 1000);
  c.positive("cost_tolerance", cost_tolerance);
  c.in_range("ransac_max_iterations", ransac_max_iterations, 1, 100000);
  c.in_range("ransac_min_iterations", ransac_min_iterations, 0, ransac_max_iterations);
  c.in_range("ransac_confidence", ransac_confidence, 0.5, 1.0);
  c.positive("max_rms_px", max_rms_px);
  c.in_range("spread_grid", spread_grid, 1, 64);
  c.in_range("min_spread_cells", min_spread_cells, 0, spread_grid * spread_grid);
  c.positive("huber_px", huber_px);
  c.positive("outlier_px", outlier_px);
  c.in_range("prune_rounds", prune_rounds, 0, 100);
  c.in_range("min_inliers", min_inliers, 4, 100000);
  c.in_range("min_inlier_ratio", min_inlier_ratio, 0, 1);
  c.in_range("max_prior_m", max_prior_m, 0, 1000);  // 0: no check
  c.in_range("max_prior_deg", max_prior_deg, 0, 180);
}

}  // namespace retrace
