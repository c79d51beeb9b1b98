#pragma once
// Teach (paper Sec. III-B): frames + odometry in, topo-metric keyframe map out.
#include "retrace/bow/database.hpp"
#include "retrace/common/limited_warnings.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/map/map.hpp"
#include "retrace/matching/matcher.hpp"
#include "retrace/pnp/pnp.hpp"

#include <optional>

namespace retrace {

struct TeachConfig {
  FrontendConfig frontend;
  MatchConfig loop_match{
      .radius_px = 80, .max_hamming = 60, .ratio = 0.85, .grid_cell_px = 40, .grid_per_cell = 3};
  PnpConfig pnp;
  int keyframe_every = 5;          ///< frames between keyframes (paper: 5)
  double keyframe_distance = 0.4;  ///< metres: a keyframe at least this often...
  double keyframe_angle_deg = 12;  ///< ...or on this much rotation
  /// Every keyframe_every frames only when the robot moved this far (m) or turned this much
  /// (deg) since the last keyframe: standing still adds none.
  double min_motion = 0.03, min_turn_deg = 0.9;
  int min_keyframe_features = 10;  ///< a frame with fewer 3D features is not a keyframe
  bool detect_loops = true;
  int loop_exclude_recent = 30;  ///< keyframes just before the current one are not loop candidates
  double loop_min_score = 0.04;
  int loop_candidates = 3;
  int loop_min_inliers = 25;
  bool cluster = true;
  double cluster_similarity = 0.22;  ///< BoW L1 score to keep merging into the representative
  int cluster_max_span = 6;          ///< at most this many keyframes merged into one
  double cluster_max_distance = 1.2;
  double cluster_max_angle_deg = 25;
  int cluster_max_points = 1500;
  int thumbnail_width = 80;  ///< 0: no thumbnails
  // Visual check of every odometry edge: PnP between consecutive keyframes against odometry.
  bool check_edges = true;
  MotionSigma edge_sigma{.lateral_m = 0.05,
                         .vertical_m = 0.05,
                         .forward_m = 0.05,
                         .yaw_deg = 2.0,
                         .tilt_deg = 1.0};  ///< odometry edge uncertainty (+ 10 %/m)
  double edge_max_error_m = 0.10;     ///< disagreement: beyond this plus edge_max_error_frac ...
  double edge_max_error_frac = 0.10;  ///< ... of the edge length
  double edge_max_error_deg = 3.0;

  template <class V>
  void visit(V& v) {
    v.section("frontend", frontend), v.section("loop_match", loop_match), v.section("pnp", pnp);
    v("keyframe_every", keyframe_every), v("keyframe_distance", keyframe_distance);
    v("keyframe_angle_deg", keyframe_angle_deg), v("min_motion", min_motion);
    v("min_turn_deg", min_turn_deg), v("min_keyframe_features", min_keyframe_features);
    v("detect_loops", detect_loops), v("loop_exclude_recent", loop_exclude_recent);
    v("loop_min_score", loop_min_score), v("loop_candidates", loop_candidates);
    v("loop_min_inliers", loop_min_inliers), v("cluster", cluster),
        v("cluster_similarity", cluster_similarity);
    v("cluster_max_span", cluster_max_span), v("cluster_max_distance", cluster_max_distance);
    v("cluster_max_angle_deg", cluster_max_angle_deg), v("cluster_max_points", cluster_max_points);
    v("thumbnail_width", thumbnail_width), v("check_edges", check_edges);
    v.section("edge_sigma", edge_sigma), v("edge_max_error_m", edge_max_error_m);
    v("edge_max_error_frac", edge_max_error_frac), v("edge_max_error_deg", edge_max_error_deg);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

struct TeachFrame {
  cv::Mat left;   ///< 8-bit grey, rectified
  cv::Mat right;  ///< rectified right image, or empty when `depth` is given
  cv::Mat depth;  ///< optional metric depth aligned with `left`
  Pose2 odom;     ///< T_o_r
  double time_s = 0;
  std::optional<Pose2> ground_truth;
};

struct TeachStats {
  int frames = 0, keyframes_raw = 0, keyframes = 0, loops = 0, points = 0;
  int rejected_frames = 0;  ///< frames that could not be used (bad image, NaN pose)
};

/// Odometry edges checked against vision (PnP from the previous keyframe to this one).
struct EdgeCheckReport {
  int checked = 0;     ///< edges with a previous keyframe
  int agree = 0;       ///< PnP good and within the tolerance of odometry
  int disagree = 0;    ///< PnP good but odometry differs: slip, bad calibration, wrong frames
  int unverified = 0;  ///< PnP could not decide (too few matches, verdict failed)
  struct Disagreement {
    size_t keyframe;  ///< chain position of the edge's later keyframe (raw, before clustering)
    double error_m, error_deg, length_m;
  };
  std::vector<Disagreement> disagreements;
  std::vector<double> errors_m, errors_deg;  ///< of the verified edges
};

struct ClusterReport {
  size_t keyframes_before = 0, keyframes_after = 0, points_before = 0, points_after = 0;
};

class Teacher {
 public:
  Teacher(const Vocabulary& vocabulary, const StereoCamera& camera, const SE3& T_robot_camera,
          TeachConfig cfg = {});
  /// Feeds one frame; returns true when it became a keyframe. Bad frames (empty image, NaN pose)
  /// are counted and skipped, never fatal.
  bool add_frame(const TeachFrame& frame);
  /// The drive's last frame: always becomes a keyframe (the route's end is a goal), unless the
  /// robot has not moved since the last keyframe.
  bool add_final_frame(const TeachFrame& frame);
  /// Whether a frame at this odometry pose would become a keyframe (lets a caller skip rendering
  /// or loading images that would not be used).
  bool wants_keyframe(const Pose2& odom) const;
  /// Ends the teach: redundancy reduction (when enabled), returns the map.
  Map finish();
  const TeachStats& stats() const { return stats_; }
  const ClusterReport& cluster_report() const { return cluster_report_; }
  const EdgeCheckReport& edge_report() const { return edges_; }

 private:
  bool add(const TeachFrame& frame, bool force);
  void detect_loop(Keyframe& kf, const BowVector& bow, const FrameFeatures& feats);
  void check_edge(const Keyframe& prev, const FrameFeatures& current, const SE3& T_prev_this);

  const Vocabulary& voc_;
  StereoCamera camera_;
  SE3 T_robot_camera_;
  TeachConfig cfg_;
  Frontend frontend_;
  Map map_;
  BowDatabase db_;
  std::vector<BowVector> bows_;  ///< per raw keyframe, aligned with the map's chain
  std::optional<Pose2> last_kf_odom_;
  int frames_since_kf_ = 0;
  TeachStats stats_;
  ClusterReport cluster_report_;
  EdgeCheckReport edges_;
  // Per-frame warnings, rate-limited (a long run of bad frames must not flood the log).
  LimitedWarnings skipped_{"skipped frames"};
  LimitedWarnings weak_{"frames with too few 3D features"};
};

/// Redundancy reduction (paper Sec. III-B.3) on a raw map with one BoW vector per keyframe.
ClusterReport cluster_keyframes(Map& map, const std::vector<BowVector>& bows,
                                const TeachConfig& cfg);

}  // namespace retrace
