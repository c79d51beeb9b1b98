#include "retrace/matching/matcher.hpp"

#include <Eigen/Eigenvalues>
#include "retrace/common/buckets.hpp"
#include "retrace/common/config.hpp"

#include <algorithm>
#include <cmath>

namespace retrace {

KeypointGrid::KeypointGrid(const FrameFeatures& f, int cell_px) : cell_(std::max(8, cell_px)) {
  cols_ = std::max(1, (f.width + cell_ - 1) / cell_);
  rows_ = std::max(1, (f.height + cell_ - 1) / cell_);
  const size_t n = f.size();
  std::vector<uint32_t> cell(n);
  for (uint32_t i = 0; i < n; ++i) {
    const int cx = std::clamp(static_cast<int>(f.keypoints[i].x) / cell_, 0, cols_ - 1);
    const int cy = std::clamp(static_cast<int>(f.keypoints[i].y) / cell_, 0, rows_ - 1);
    cell[i] = static_cast<uint32_t>(cy * cols_ + cx);
  }
  Buckets b = bucket_by(cell, static_cast<size_t>(cols_) * rows_);
  start_ = std::move(b.start);
  index_ = std::move(b.order);
  x_.resize(n), y_.resize(n);
  for (size_t k = 0; k < n; ++k) x_[k] = f.keypoints[index_[k]].x, y_[k] = f.keypoints[index_[k]].y;
}

void KeypointGrid::collect_in_window(const Window& w, std::vector<uint32_t>& out) const {
  out.clear();
  if (!w.centre.allFinite() || !(w.radius > 0)) return;
  const double cx = w.centre.x(), cy = w.centre.y(), r2 = w.radius * w.radius;
  // The ellipse's quadratic form evaluated in the order Eigen's d.dot(info * d) takes, so that
  // exactly the keypoints of the circle-then-ellipse test pass.
  const double i00 = w.info(0, 0), i01 = w.info(0, 1), i10 = w.info(1, 0), i11 = w.info(1, 1);
  // The ellipse's half-widths are the square roots of the diagonal of the form's inverse; a pixel
  // more covers rounding. Only a positive definite form has them; otherwise the circle bounds.
  double hx = w.radius, hy = w.radius;
  const double sym = 0.5 * (i01 + i10), det = i00 * i11 - sym * sym;
  if (i00 > 0 && i11 > 0 && det > 0) {
    hx = std::min(hx, std::sqrt(i11 / det) + 1.0);
    hy = std::min(hy, std::sqrt(i00 / det) + 1.0);
  }
  int x0, x1, y0, y1;
  if (!cell_range(w.centre, w.radius, x0, x1, y0, y1)) return;
  y0 = std::max(y0, static_cast<int>(std::floor((cy - hy) / cell_)));
  y1 = std::min(y1, static_cast<int>(std::floor((cy + hy) / cell_)));
  size_t n = 0;
  for (int y = y0; y <= y1; ++y) {
    // The circle's widest chord within this cell row (the edge rows also hold keypoints clamped
    // into them, so they reach to infinity), a pixel wider against rounding.
    const double top = y == 0 ? -INFINITY : y * cell_;
    const double bottom = y == rows_ - 1 ? INFINITY : (y + 1) * cell_;
    const double gap = cy < top ? top - cy : (cy > bottom ? cy - bottom : 0.0);
    if (gap * gap >= r2) continue;
    const double half = std::min(hx, std::sqrt(r2 - gap * gap) + 1.0);
    const int a = std::max(x0, static_cast<int>(std::floor((cx - half) / cell_)));
    const int b = std::min(x1, static_cast<int>(std::floor((cx + half) / cell_)));
    if (a > b) continue;
    const uint32_t first = start_[y * cols_ + a], last = start_[y * cols_ + b + 1];
    out.resize(n + (last - first));
    for (uint32_t k = first; k < last; ++k) {
      const double dx = x_[k] - cx, dy = y_[k] - cy;
      const double q = dx * (i00 * dx + i01 * dy) + dy * (i10 * dx + i11 * dy);
      out[n] = index_[k];
      n += static_cast<size_t>((dx * dx + dy * dy < r2) & (q <= 1.0));
    }
    out.resize(n);
  }
}

namespace {

/// Best frame feature per reference feature among those `window(i, j)` admits; one-to-one.
template <class Window>
std::vector<Match> match_best(size_t n_ref, const std::vector<Descriptor>& ref_desc,
                              const FrameFeatures& frame, const MatchConfig& cfg,
                              Window&& for_each_candidate) {
  std::vector<Match> best_for_frame(frame.size(), Match{0, 0, 1 << 20});
  if (frame.size() == 0) return {};
  for (uint32_t i = 0; i < n_ref; ++i) {
    int b1 = 1 << 20, b2 = 1 << 20;
    uint32_t bi = 0;
    for_each_candidate(i, [&](uint32_t j) {
      const int h = hamming(ref_desc[i], frame.descriptors[j]);
      if (h < b1)
        b2 = b1, b1 = h, bi = j;
      else if (h < b2)
        b2 = h;
    });
    if (b1 > cfg.max_hamming || b1 >= cfg.ratio * b2) continue;
    if (b1 < best_for_frame[bi].distance) best_for_frame[bi] = {i, bi, b1};
  }
  std::vector<Match> out;
  for (const auto& m : best_for_frame)
    if (m.distance < (1 << 20)) out.push_back(m);
  return out;
}

}  // namespace

std::vector<Match> match_in_windows(const std::vector<Vec2>& centres,
                                    const std::vector<Descriptor>& ref_desc,
                                    const FrameFeatures& frame, const MatchConfig& cfg) {
  KeypointGrid grid(frame, static_cast<int>(std::max(16.0, cfg.radius_px)));
  return match_best(centres.size(), ref_desc, frame, cfg, [&](uint32_t i, auto&& visit) {
    if (centres[i].allFinite()) grid.for_each_within(centres[i], cfg.radius_px, visit);
  });
}

std::vector<Match> match_in_windows(const std::vector<Window>& windows,
                                    const std::vector<Descriptor>& ref_desc,
                                    const FrameFeatures& frame, const MatchConfig& cfg) {
  // Cells well below the windows (a radius of 30 px at least): a window scans little beyond
  // itself.
  KeypointGrid grid(frame, 16);
  std::vector<uint32_t> inside;
  return match_best(windows.size(), ref_desc, frame, cfg, [&](uint32_t i, auto&& visit) {
    grid.collect_in_window(windows[i], inside);
    for (const uint32_t j : inside) visit(j);
  });
}

Eigen::Matrix<double, 6, 6> MotionSigma::covariance() const {
  const double r = M_PI / 180;
  Vec6 s;
  s << lateral_m, vertical_m, forward_m, tilt_deg * r, yaw_deg * r, tilt_deg * r;
  return s.cwiseAbs2().asDiagonal();
}

MotionSigma MotionSigma::scaled_translation(double add_m, double add_deg) const {
  MotionSigma s = *this;
  s.lateral_m += add_m, s.vertical_m += add_m, s.forward_m += add_m;
  s.yaw_deg += add_deg, s.tilt_deg += add_deg;
  return s;
}

std::vector<Window> predicted_windows(const std::vector<Eigen::Vector3f>& points,
                                      const SE3& T_c_ref, const MotionSigma& sigma,
                                      const PinholeCamera& K, const WindowConfig& cfg) {
  const Eigen::Matrix<double, 6, 6> C = sigma.covariance();
  const double n2 = cfg.n_sigma * cfg.n_sigma;
  const double rmin2 = cfg.min_radius_px * cfg.min_radius_px;
  std::vector<Window> out(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    const Vec3 q = T_c_ref * points[i].cast<double>();
    if (q.z() < 1e-3) continue;
    const double iz = 1.0 / q.z();
    const Vec2 px(K.fx * q.x() * iz + K.cx, K.fy * q.y() * iz + K.cy);
    // Pixel Jacobian of the left perturbation (as in the PnP, paper Eqs. 10-11).
    Eigen::Matrix<double, 2, 3> de_dq;
    de_dq << K.fx * iz, 0, -K.fx * q.x() * iz * iz, 0, K.fy * iz, -K.fy * q.y() * iz * iz;
    Eigen::Matrix<double, 3, 6> dq_dxi;
    dq_dxi.leftCols<3>().setIdentity();
    dq_dxi.rightCols<3>() = -hat(q);
    const Eigen::Matrix<double, 2, 6> J = de_dq * dq_dxi;
    Eigen::Matrix2d S = n2 * (J * C * J.transpose());
    S += n2 * cfg.pixel_sigma * cfg.pixel_sigma * Eigen::Matrix2d::Identity();
    // Never narrower than the minimum radius in any direction.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S);
    Eigen::Vector2d ev = es.eigenvalues().cwiseMax(rmin2);
    const double rmax2 = cfg.max_radius_px * cfg.max_radius_px;
    ev = ev.cwiseMin(rmax2);
    const double radius = std::sqrt(ev.maxCoeff());
    if (!K.inside(px, -radius)) continue;
    Window& w = out[i];
    w.centre = px;
    w.radius = radius;
    w.info = es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  }
  return out;
}

std::vector<Match> grid_filter_matches(const std::vector<Match>& m, const FrameFeatures& frame,
                                       const MatchConfig& cfg) {
  std::vector<Keypoint> pts;
  pts.reserve(m.size());
  for (const auto& x : m)
    pts.push_back(
        {frame.keypoints[x.frame].x, frame.keypoints[x.frame].y, static_cast<float>(-x.distance)});
  std::vector<Match> out;
  for (size_t i : grid_filter(pts, frame.width, frame.height, cfg.grid_cell_px, cfg.grid_per_cell))
    out.push_back(m[i]);
  return out;
}

void MatchConfig::validate(const ConfigCheck& c) const {
  c.in_range("radius_px", radius_px, 1, 10000);
  c.in_range("max_hamming", max_hamming, 0, 256);
  c.in_range("ratio", ratio, 0.01, 1);
  c.in_range("grid_cell_px", grid_cell_px, 1, 10000);
  c.in_range("grid_per_cell", grid_per_cell, 1, 10000);
}

void MotionSigma::validate(const ConfigCheck& c) const {
  c.in_range("lateral_m", lateral_m, 0, 100);
  c.in_range("vertical_m", vertical_m, 0, 100);
  c.in_range("forward_m", forward_m, 0, 100);
  c.in_range("yaw_deg", yaw_deg, 0, 180);
  c.in_range("tilt_deg", tilt_deg, 0, 180);
}

void WindowConfig::validate(const ConfigCheck& c) const {
  c.in_range("n_sigma", n_sigma, 0.1, 100);
  c.in_range("pixel_sigma", pixel_sigma, 0.01, 1000);
  c.in_range("min_radius_px", min_radius_px, 1, 10000);
  c.in_range("max_radius_px", max_radius_px, min_radius_px, 10000);
}

}  // namespace retrace
