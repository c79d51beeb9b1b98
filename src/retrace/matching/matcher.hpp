#pragma once
// Frame-to-keyframe matching by radius windows (paper Eq. 7): each keyframe feature looks for its
// best descriptor match among the current frame's features within gamma pixels of a centre pixel
// (its own pixel, or where the predicted relative pose projects its 3D point).
#include "retrace/features/frontend.hpp"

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

 private:
  const FrameFeatures& f_;
  int cell_, cols_, rows_;
  std::vector<std::vector<uint32_t>> cells_;
};

/// For each reference feature i with centre `centres[i]` (NaN = skip), the best frame feature in
/// its window. One-to-one: a frame feature keeps only its best reference.
std::vector<Match> match_in_windows(const std::vector<Vec2>& centres,
                                    const std::vector<Descriptor>& ref_desc,
                                    const FrameFeatures& frame, const MatchConfig& cfg);

/// Keeps an evenly spread subset of matches (paper: grid filter before PnP).
std::vector<Match> grid_filter_matches(const std::vector<Match>& m, const FrameFeatures& frame,
                                       const MatchConfig& cfg);

}  // namespace retrace
