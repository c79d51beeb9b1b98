#pragma once
// Map expansion (paper Sec. III-C.2): frames the repeat could not match are kept, with 3D points
// from stereo or a depth image, until the next match places them; each then joins the nearest
// keyframe between the two matches as an expanded frame, and later queries match it too.
#include "retrace/features/frontend.hpp"
#include "retrace/map/map.hpp"
#include "retrace/repeat/route_localizer.hpp"

#include <optional>
#include <vector>

namespace retrace {

struct MapExpanderConfig {
  double spacing_m = 0.25;  ///< at most one kept frame per this much travel
  int min_features = 20;    ///< a frame with fewer 3D features is not kept
  /// The kept frames are placed from the match before them through odometry, so that match
  /// and the one after must agree: the later may move the pose from where odometry carried the
  /// earlier by at most this much, plus `drift_per_m` per metre driven between them. Otherwise
  /// one of the two was wrong and the frames would carry its error into the map (and into every
  /// repeat that matches them): they are dropped. 0 = no check (the paper's expansion).
  double max_correction_m = 0.1;
  double drift_per_m = 0.02;
  /// With the check on: the later match's correction of the position (what odometry gathered
  /// between the two) is shared among the kept frames in proportion to the way driven to each,
  /// so that a frame near the later match is placed by it, not by odometry from the earlier
  /// one; headings stay odometry's. Off (or the check off): each frame is placed from the
  /// earlier match through odometry alone.
  bool share_correction = true;
};

class MapExpander {
 public:
  MapExpander(Map& map, const StereoCamera& camera, MapExpanderConfig cfg = {});
  /// Keeps an unmatched frame (camera at `T_o_c`) when it is far enough from the last one kept
  /// and has 3D points: from `right` (rectified stereo) or, when that is empty, from `depth`
  /// (metres, CV_32F, or millimetres, CV_16U, aligned with `left`). Neither: nothing is kept.
  void keep(const FrameFeatures& f, const Frontend& frontend, const cv::Mat& left,
            const cv::Mat& right, const cv::Mat& depth, const SE3& T_o_c);
  /// A match `now` (the camera at `T_o_c_now`) after the match `prev` (the camera then at
  /// `T_o_c_prev`): attaches the kept frames to the nearest keyframes between the two, each
  /// placed by both matches (share_correction), and registers them with `route`. Returns how many
  /// were attached; none when the two matches disagree (max_correction_m).
  int attach(const Localization& prev, const SE3& T_o_c_prev, const Localization& now,
             const SE3& T_o_c_now, RouteLocalizer& route);
  /// Drops the kept frames (a match that nothing before it places them against).
  void drop() { pending_.clear(); }
  size_t pending() const { return pending_.size(); }
  /// Kept frames dropped so far because the matches around them disagreed.
  int dropped_disagreeing() const { return dropped_disagreeing_; }

 private:
  struct Pending {
    SE3 T_o_c;
    FeatureSet features;
  };
  Map& map_;
  StereoCamera camera_;
  MapExpanderConfig cfg_;
  /// Each kept frame's share of the way from the earlier match (0) to the later one (1).
  std::vector<double> way_shares(const SE3& T_o_c_prev, const SE3& T_o_c_now) const;
  std::vector<Pending> pending_;
  std::optional<Vec2> last_pos_;
  int dropped_disagreeing_ = 0;
};

}  // namespace retrace
