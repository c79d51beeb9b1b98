#pragma once
// Repeat (paper Sec. III-C): frames, odometry and laser scans in, velocity commands out. Each
// frame is localised against the map (RouteLocalizer), unmatched frames expand it (MapExpander),
// and the decisions are the RepeatController's (controller.hpp: the repeat's modes).
#include "retrace/features/frontend.hpp"
#include "retrace/repeat/controller.hpp"
#include "retrace/repeat/map_expander.hpp"
#include "retrace/repeat/route_localizer.hpp"

#include <chrono>
#include <optional>

namespace retrace {

struct RepeatInput {
  cv::Mat left;   ///< 8-bit grey; empty = camera missing this cycle
  cv::Mat right;  ///< optional rectified right image...
  cv::Mat depth;  ///< ...or depth aligned with `left` (CV_32F m, CV_16U mm): expanded frames' 3D
  Pose2 odom;     ///< T_o_r
  const LaserScan* scan = nullptr;  ///< null = laser missing: safe stop
  double time_s = 0;
  /// T_o_r when the scan was taken, when that is not the frame's instant (a laser whose scans
  /// come late); unset: the frame's (the simulator, recordings).
  std::optional<Pose2> scan_odom;
};

struct StepTimings {
  double frontend_ms = 0, localize_ms = 0, plan_ms = 0, total_ms = 0;
};

struct RepeatOutput {
  double v = 0, w = 0;
  RepeatStatus status = RepeatStatus::Localising;
  std::optional<Localization> localization;
  size_t goals = 0;
  std::string message;  ///< why the robot does what it does (stable wording per situation)
  StepTimings timings;
};

struct RepeatStats {
  int frames = 0, localizations = 0, expanded_frames = 0, detours = 0, waits = 0;
  int hidden_frames = 0;           ///< not localised: movers hid the view (hidden_view_fraction)
  int blank_frames = 0;            ///< images that showed nothing (blank_image_structure)
  double driven_m = 0;             ///< odometry distance while repeating
  double longest_unmatched_m = 0;  ///< the longest odometry distance driven between two matches
};

/// Fraction of the image's width that the movers (circles in the odometry frame's ground plane,
/// as the laser sees them) hide from a camera at T_o_c: 0 none, 1 the whole width.
double view_hidden_by(const std::vector<MovingObstacle>& movers_o, const SE3& T_o_c,
                      const PinholeCamera& K);

/// Throws InputError, naming both, when the map's descriptors (as taught) or the vocabulary's type
/// are not what `frontend` computes: such a repeat would match nothing.
void check_descriptors(const DescriptorSettings& map, const Vocabulary& voc,
                       const FrontendConfig& frontend);

class Repeater {
 public:
  /// The map is expanded in place when `expand_map` is on; the caller may save it afterwards.
  Repeater(Map& map, const Vocabulary& voc, const StereoCamera& camera, const LaserGeometry& laser,
           RepeatConfig cfg = {});
  RepeatOutput step(const RepeatInput& in);
  RepeatStatus status() const { return control_.status(); }
  RepeatStats stats() const;
  const RepeatController& controller() const { return control_; }
  const GoalList& goal_list() const { return control_.goal_list(); }
  const LocalPlanner& planner() const { return control_.planner(); }
  double route_progress() const { return control_.route_progress(); }

 private:
  /// Why the frame's image shows nothing (empty: it shows something, or there is none); counts
  /// the blank frames and keeps blank_since_.
  std::string blank_camera(const RepeatInput& in);
  std::optional<Localization> localize(const RepeatInput& in, const SE3& T_o_c,
                                       StepTimings& timings);

  Map& map_;
  const Vocabulary& voc_;
  RepeatConfig cfg_;
  Frontend frontend_;
  RouteLocalizer route_;
  MapExpander expander_;
  RepeatController control_;
  RepeatStats stats_;
  std::string last_logged_;
  double blank_since_ = -1;      ///< since when every image has shown nothing (-1: the last showed)
  bool standing_blind_ = false;  ///< standing for a camera that shows nothing
};

}  // namespace retrace
