#pragma once
// BVTR, the baseline of the paper's comparison: "Fast and Robust Bio-inspired Teach and Repeat
// Navigation" (Dall'Osto, Fischer, Milford, IROS 2021), as summarised in DESIGN.md section 5.
//
//   Teach    a keyframe every 0.2 m or 15 deg of odometry: a small patch-normalised image and
//            the odometry pose.
//   Compare  normalised cross-correlation of the current image against a teach image, for every
//            horizontal shift within +-half the width (the teach image zero-padded): the best
//            shift, its correlation, and the heading offset shift x FOV / width.
//   Repeat   goals are the teach poses chained by odometry; each frame, the goal is rotated by a
//            small heading correction (blended offsets of the two teach images around the robot)
//            and its distance rescaled by an along-path correction (correlations of the nearby
//            teach images); a drive-to-pose law drives to it.
//
// One camera, no laser: it stops for nothing, as published. It depends on the core library's
// geometry only; the core does not know it.
#include "retrace/geometry/se3.hpp"

#include <opencv2/core.hpp>

#include <vector>

namespace retrace::bvtr {

struct BvtrConfig {
  int image_width = 115, image_height = 44;  ///< the compared image (area resize)
  int patch_size = 9;                        ///< patch normalisation neighbourhood (pixels)
  double keyframe_spacing_m = 0.2;           ///< teach: a keyframe every this far...
  double keyframe_angle_deg = 15;            ///< ...or this much turn
  double lookahead_ratio = 0.65;        ///< goal reached within this x spacing (and target ahead)
  double turning_goal_ratio = 0.5;      ///< goals closer than this x spacing are turns on the spot
  double goal_theta_tolerance_deg = 5;  ///< a goal counts as reached only this well aligned
  double rotation_gain = 0.01;          ///< heading correction per frame, x image offset
  double path_gain = 0.01;              ///< along-path correction per frame
  double recognition_threshold = 0.1;   ///< correlations below this carry no information
  int search_range = 1;                 ///< teach images either side compared along the path
  // Drive-to-pose law: v = k_rho rho, w = k_alpha alpha + k_beta beta.
  double k_rho = 0.5, k_alpha = 5, k_beta = -3;
  double k_turn = 7;                 ///< turning on the spot when within turn_radius of the target
  double turn_radius_m = 0.1;        ///< closer than this: turn on the spot to the goal's heading
  double min_v = 0.2, max_v = 0.35;  ///< forward speed limits while driving through goals
  double max_w = 0.93;               ///< rad/s
  // Goal passing when an external planner drives (set_pass_by_projection): the route's end is
  // reached this close, an intermediate goal also when passed along its segment this close.
  double planner_final_reach_m = 0.05, planner_pass_radius_m = 1.5;
};

/// The compared image: grey, area-resized to image_width x image_height, each pixel minus the
/// mean over the std of its patch_size neighbourhood, clipped to [-1, 1] (CV_32F).
cv::Mat prepare_image(const cv::Mat& grey, const BvtrConfig& cfg = {});

struct ShiftMatch {
  /// Displacement of the query's content relative to the teach image, in pixels of the compared
  /// image (positive: the query's content lies further right, i.e. the camera is turned left).
  int shift_px = 0;
  double correlation = -1;  ///< normalised cross-correlation at that shift
};

/// Best horizontal shift of `query` against `teach` (both from prepare_image, the same size),
/// over every shift within +-half the width, the teach image zero-padded.
ShiftMatch compare_images(const cv::Mat& query, const cv::Mat& teach);
/// Correlation for every shift -width/2 .. width/2 (index 0 is -width/2).
std::vector<double> correlation_profile(const cv::Mat& query, const cv::Mat& teach);

/// Heading of the camera relative to the teach view (rad, positive = turned left) from a shift.
inline double shift_to_heading(double shift_px, double fov_rad, int width) {
  return shift_px * fov_rad / width;
}

struct Keyframe {
  cv::Mat image;  ///< prepare_image output
  Pose2 pose;     ///< odometry pose T_o_r at teach time
};

class Teacher {
 public:
  explicit Teacher(BvtrConfig cfg = {}) : cfg_(cfg) {}
  /// True when the odometry has moved far enough since the last keyframe (always for the first).
  bool wants_keyframe(const Pose2& odom) const;
  void add(const cv::Mat& grey, const Pose2& odom);
  /// Adds the route's end (when not already a keyframe there).
  void add_final(const cv::Mat& grey, const Pose2& odom);
  const std::vector<Keyframe>& keyframes() const { return route_; }
  std::vector<Keyframe> finish() { return std::move(route_); }

 private:
  BvtrConfig cfg_;
  std::vector<Keyframe> route_;
};

struct Command {
  double v = 0, w = 0;
};

/// Drive-to-pose law (robot and goal in one frame). `stop_at_goal`: slow down and stop there
/// (the route's end); otherwise drive through it at full speed, keeping the law's turn rate.
Command drive_to_pose(const Pose2& robot, const Pose2& goal, bool stop_at_goal,
                      const BvtrConfig& cfg = {});

struct StepInfo {
  bool finished = false;      ///< the last goal is reached
  size_t goal_index = 0;      ///< teach keyframe the current goal stands for
  Pose2 target;               ///< where the controller drives: the goal plus look-ahead (odometry)
  bool stop_at_goal = false;  ///< the target is a turn on the spot or the route's end
  double correlation = -1;    ///< best correlation of the current image (-1 without an image)
  double heading_correction = 0, path_correction = 1;
  int comparisons = 0;
};

/// The repeat: goals chained by odometry and corrected by the image comparisons.
class Repeater {
 public:
  /// `route` from Teacher; `fov_rad`: horizontal field of view of the camera.
  Repeater(std::vector<Keyframe> route, double fov_rad, BvtrConfig cfg = {});
  /// One frame: image (grey, full size; empty = none this cycle) and odometry T_o_r. Updates the
  /// goal and returns where to drive.
  StepInfo update(const cv::Mat& grey, const Pose2& odom);
  /// update() and the drive-to-pose command towards its target.
  Command step(const cv::Mat& grey, const Pose2& odom, StepInfo* info = nullptr);
  /// How a goal counts as reached. Published BVTR (off): within the look-ahead of the target and
  /// aligned to 5 deg. With an external planner (on) the heading is not controlled, so passing
  /// the goal along its segment also counts, and the route's end must be met closely.
  void set_pass_by_projection(bool on) { pass_by_projection_ = on; }
  /// Passes the current goal without reaching it (an external planner found it unreachable);
  /// false at the route's end, which is never skipped.
  bool skip_goal();
  /// The current goal and the next n-1 goals chained from it (odometry frame).
  std::vector<Pose2> goals_ahead(size_t n) const;
  bool finished() const { return finished_; }
  size_t goal_index() const { return index_; }
  size_t size() const { return route_.size(); }
  const BvtrConfig& config() const { return cfg_; }

 private:
  Pose2 target() const;
  bool stop_at_current() const;
  bool turning(size_t i) const;
  void advance();
  void correct(const Pose2& odom, StepInfo& info);

  std::vector<Keyframe> route_;
  double fov_;
  BvtrConfig cfg_;
  bool started_ = false, finished_ = false, pass_by_projection_ = false;
  size_t index_ = 1;  ///< the current goal stands for route_[index_]
  SE3 goal_ = SE3::Identity(), last_goal_ = SE3::Identity();  ///< odometry frame
  cv::Mat image_;
};

}  // namespace retrace::bvtr
