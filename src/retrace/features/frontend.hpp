#pragma once
// The visual frontend: FAST corners spread evenly over the image, our own BRIEF descriptors (or
// OpenCV's ORB), and 3D points from rectified stereo or a depth image.
#include "retrace/common/config.hpp"
#include "retrace/features/descriptor.hpp"
#include "retrace/geometry/camera.hpp"

#include <opencv2/core.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace retrace {

struct Keypoint {
  float x = 0, y = 0;
  float score = 0;  ///< FAST response, higher is better
  int level = 0;    ///< pyramid level it was detected on
};

/// Features of one image. `points` holds camera-frame 3D points per keypoint (NaN when unknown).
struct FrameFeatures {
  std::vector<Keypoint> keypoints;
  std::vector<Descriptor> descriptors;
  std::vector<Eigen::Vector3f> points;
  int width = 0, height = 0;
  size_t size() const { return keypoints.size(); }
  bool has_point(size_t i) const { return i < points.size() && std::isfinite(points[i].z()); }
};

struct FrontendConfig {
  int max_features = 1000;
  int fast_threshold = 20;
  int min_fast_threshold = 6;  ///< lowered adaptively in texture-poor images
  int grid_cols = 8, grid_rows = 6;
  DescriptorType descriptor = DescriptorType::Brief;  ///< YAML: brief | orb
  int pyramid_levels = 4;  ///< > 1: detect and describe on a scale pyramid too
  double pyramid_scale = 1.2;
  /// < 1: BRIEF is computed on the (pyramid level's) image resized by this factor, so that its
  /// 31 px patch spans 1 / describe_scale times as much of the scene; the corners stay where
  /// they were detected. Coarser descriptors survive appearance change better (grief-seasons,
  /// autumn against snow at 1024 px: 0.5 cuts the pairs registered wrong from 43 % to 27 %) and
  /// are less precise on a scene that did not change (docs/evaluation.md).
  double describe_scale = 1.0;
  /// > 1: the pyramid levels are detected and described on up to this many threads (OpenCV's
  /// pool, itself capped by cv::setNumThreads), shared out by area. The features are the same as
  /// with 1, the default.
  int threads = 1;
  // Stereo
  int stereo_window = 11;  ///< ZNCC window (odd)
  double max_depth = 20.0, min_depth = 0.3;
  double min_zncc = 0.85;
  double uniqueness = 0.04;  ///< best ZNCC must beat any non-adjacent one by this margin

  template <class V>
  void visit(V& v) {
    v("max_features", max_features), v("fast_threshold", fast_threshold);
    v("min_fast_threshold", min_fast_threshold), v("grid_cols", grid_cols),
        v("grid_rows", grid_rows);
    v("descriptor", descriptor), v("pyramid_levels", pyramid_levels),
        v("pyramid_scale", pyramid_scale), v("describe_scale", describe_scale),
        v("threads", threads);
    v("stereo_window", stereo_window), v("max_depth", max_depth);
    v("min_depth", min_depth), v("min_zncc", min_zncc), v("uniqueness", uniqueness);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
  DescriptorSettings descriptor_settings() const { return {descriptor, describe_scale}; }
};

/// Evenly distributed subset: at most `per_cell` best-scored items per cell of `cell_px` pixels.
/// The paper's grid filter; used on detections and on matches before PnP. Returns kept indices.
std::vector<size_t> grid_filter(const std::vector<Keypoint>& pts, int width, int height,
                                int cell_px, int per_cell);

class Frontend {
 public:
  explicit Frontend(FrontendConfig cfg = {});
  /// Detect + describe on an 8-bit grey image. Throws InputError on an empty or non-grey image.
  FrameFeatures extract(const cv::Mat& grey) const;
  /// Adds 3D points from a rectified right image (stereo matching along rows, sub-pixel).
  void triangulate_stereo(FrameFeatures& f, const cv::Mat& left, const cv::Mat& right,
                          const StereoCamera& cam) const;
  /// Adds 3D points from a metric depth image (CV_32F metres or CV_16U millimetres).
  void points_from_depth(FrameFeatures& f, const cv::Mat& depth, const PinholeCamera& cam) const;
  const FrontendConfig& config() const { return cfg_; }
  DescriptorType descriptor_type() const { return cfg_.descriptor; }

 private:
  /// `try_high_first`: detect at fast_threshold before falling back (a cost choice only; the
  /// corners are the same). `high_sufficed`: whether fast_threshold alone gave `budget` corners.
  std::vector<Keypoint> fast_corners(const cv::Mat& grey, int budget, bool try_high_first,
                                     bool& high_sufficed) const;
  std::vector<Keypoint> detect(const cv::Mat& grey, int budget, bool try_high_first,
                               bool& high_sufficed) const;
  void describe(const cv::Mat& grey, std::vector<Keypoint>& kps,
                std::vector<Descriptor>& out) const;
  /// BRIEF on `grey` resized by describe_scale, at the corners' places there.
  void describe_coarse(const cv::Mat& grey, const std::vector<Keypoint>& kps,
                       std::vector<Descriptor>& out) const;

  FrontendConfig cfg_;
};

namespace detail {
/// BRIEF's pre-smoothing: what cv::GaussianBlur(grey, out, 9x9, sigma 2, BORDER_REFLECT) gives,
/// computed faster for some widths. A view into this thread's scratch, valid until its next call.
cv::Mat brief_smoothing(const cv::Mat& grey);
}  // namespace detail

/// Refines disparity `d0` of pixel (u, v) to sub-pixel accuracy (window radius r).
std::optional<double> refine_disparity(const cv::Mat& left, const cv::Mat& right, int u, int v,
                                       double d0, int r);

/// Sub-pixel disparity of pixel (u, v) of `left` in `right` (rectified), or nothing.
std::optional<double> match_disparity(const cv::Mat& left, const cv::Mat& right, int u, int v,
                                      int max_disparity, const FrontendConfig& cfg);

}  // namespace retrace
