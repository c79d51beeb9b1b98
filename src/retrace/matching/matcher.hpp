#pragma once
// Frame-to-keyframe matching by radius windows (paper Eq. 7): each keyframe feature looks for its
// best descriptor match among the current frame's features within gamma pixels of a centre pixel
// (its own pixel, or where the predicted relative pose projects its 3D point). Windows can also be
// ellipses sized from the prediction's uncertainty: a near point far from the image centre moves
// much more under a forward motion than a distant one near the centre, so one fixed radius is
// either too small for the first or needlessly ambiguous for the second.
#include "retrace/features/frontend.hpp"
#include "retrace/geometry/se3.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace retrace {

struct MatchConfig {
  double radius_px = 40;  ///< gamma
  int max_hamming = 64;   ///< accept the best match only below this distance
  double ratio = 0.85;    ///< best must beat the second best by this ratio (ambiguity)
  int grid_cell_px = 40;  ///< grid filter on the matches before PnP
  int grid_per_cell = 3;

  template <class V>
  void visit(V& v) {
    v("radius_px", radius_px), v("max_hamming", max_hamming), v("ratio", ratio);
    v("grid_cell_px", grid_cell_px), v("grid_per_cell", grid_per_cell);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

/// Standard deviations of the camera's motion relative to a predicted pose, in the camera frame of
/// a forward-looking camera on a ground robot (x right, y down, z forward).
struct MotionSigma {
  double lateral_m = 0.05, vertical_m = 0.02, forward_m = 0.05;
  double yaw_deg = 1.0;   ///< about the camera's y axis (the robot's heading)
  double tilt_deg = 0.5;  ///< pitch and roll

  template <class V>
  void visit(V& v) {
    v("lateral_m", lateral_m), v("vertical_m", vertical_m), v("forward_m", forward_m);
    v("yaw_deg", yaw_deg), v("tilt_deg", tilt_deg);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
  /// Covariance of the left perturbation [dt, dtheta] of T_c_ref (see pnp/pnp.hpp).
  Eigen::Matrix<double, 6, 6> covariance() const;
  MotionSigma scaled_translation(double add_m, double add_deg) const;
};

struct WindowConfig {
  double n_sigma = 3.0;       ///< window = this many standard deviations
  double pixel_sigma = 1.5;   ///< keypoint and depth noise, pixels
  double min_radius_px = 30;  ///< never smaller than the paper's gamma
  double max_radius_px = 300;

  template <class V>
  void visit(V& v) {
    v("n_sigma", n_sigma), v("pixel_sigma", pixel_sigma), v("min_radius_px", min_radius_px);
    v("max_radius_px", max_radius_px);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

/// An elliptic search window {x : (x - centre)^T info (x - centre) <= 1} inside a circle of
/// `radius`. A NaN centre means "do not search".
struct Window {
  Vec2 centre = Vec2::Constant(NAN);
  Eigen::Matrix2d info = Eigen::Matrix2d::Zero();
  double radius = 0;
};

/// Windows for reference points `points` (reference camera frame, NaN = none) under the predicted
/// pose T_c_ref with motion uncertainty `sigma`: centred where the prediction projects each point,
/// shaped by the first-order propagation J Sigma J^T + pixel noise. Points projecting outside the
/// image (by more than their window) get no window.
std::vector<Window> predicted_windows(const std::vector<Eigen::Vector3f>& points,
                                      const SE3& T_c_ref, const MotionSigma& sigma,
                                      const PinholeCamera& K, const WindowConfig& cfg);

struct Match {
  uint32_t ref;    ///< index into the reference (keyframe) features
  uint32_t frame;  ///< index into the current frame's features
  int distance;
};

/// Spatial index of a frame's keypoints for window queries.
class KeypointGrid {
 public:
  KeypointGrid(const FrameFeatures& f, int cell_px);
  template <class F>
  void for_each_within(const Vec2& c, double r, F&& f) const;
  /// The keypoints inside window `w` (its circle and its ellipse) into `out` (cleared first), in
  /// no particular order: the matcher's result does not depend on it (two equally good best
  /// candidates fail its ratio test whichever comes first). Only the cells of each cell row that
  /// the window's chord there and the ellipse's bounding box reach are scanned, and without a
  /// branch per keypoint: a mispredicted test cost more than the test itself.
  void collect_in_window(const Window& w, std::vector<uint32_t>& out) const;

 private:
  /// Cells x0..x1, y0..y1 that a circle of radius r around c touches; false when it lies wholly
  /// beside the image.
  bool cell_range(const Vec2& c, double r, int& x0, int& x1, int& y0, int& y1) const;
  int cell_, cols_, rows_;
  // Keypoints sorted by cell (row-major), in index order within a cell: cell c holds entries
  // [start_[c], start_[c + 1]). Positions are stored beside the indices so that a window's scan
  // reads contiguous memory.
  std::vector<uint32_t> start_, index_;
  std::vector<float> x_, y_;
};

inline bool KeypointGrid::cell_range(const Vec2& c, double r, int& x0, int& x1, int& y0,
                                     int& y1) const {
  x0 = std::max(0, static_cast<int>(std::floor((c.x() - r) / cell_)));
  x1 = std::min(cols_ - 1, static_cast<int>(std::floor((c.x() + r) / cell_)));
  y0 = std::max(0, static_cast<int>(std::floor((c.y() - r) / cell_)));
  y1 = std::min(rows_ - 1, static_cast<int>(std::floor((c.y() + r) / cell_)));
  return x0 <= x1 && y0 <= y1;
}

template <class F>
void KeypointGrid::for_each_within(const Vec2& c, double r, F&& fn) const {
  int x0, x1, y0, y1;
  if (!cell_range(c, r, x0, x1, y0, y1)) return;
  const double r2 = r * r;
  for (int y = y0; y <= y1; ++y)
    for (uint32_t k = start_[y * cols_ + x0], end = start_[y * cols_ + x1 + 1]; k < end; ++k) {
      // The cells x0..x1 of a row are contiguous in the sorted order.
      const double dx = x_[k] - c.x(), dy = y_[k] - c.y();
      if (dx * dx + dy * dy < r2) fn(index_[k]);
    }
}

/// For each reference feature i with centre `centres[i]` (NaN = skip), the best frame feature in
/// its window. One-to-one: a frame feature keeps only its best reference.
std::vector<Match> match_in_windows(const std::vector<Vec2>& centres,
                                    const std::vector<Descriptor>& ref_desc,
                                    const FrameFeatures& frame, const MatchConfig& cfg);

/// The same with a window per reference feature.
std::vector<Match> match_in_windows(const std::vector<Window>& windows,
                                    const std::vector<Descriptor>& ref_desc,
                                    const FrameFeatures& frame, const MatchConfig& cfg);

/// Keeps an evenly spread subset of matches (paper: grid filter before PnP).
std::vector<Match> grid_filter_matches(const std::vector<Match>& m, const FrameFeatures& frame,
                                       const MatchConfig& cfg);

}  // namespace retrace
