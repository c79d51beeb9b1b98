#pragma once
// Repeat (paper Sec. III-C): frames, odometry and laser scans in, velocity commands out.
#include "retrace/features/frontend.hpp"
#include "retrace/repeat/goal_list.hpp"
#include "retrace/repeat/localizer.hpp"
#include "retrace/repeat/planner.hpp"

#include <chrono>
#include <deque>
#include <optional>

namespace retrace {

struct RepeatConfig {
  FrontendConfig frontend;
  LocalizerConfig localizer;
  GoalConfig goals;
  PlannerConfig planner;
  bool expand_map = true;
  double expansion_spacing_m = 0.25;  ///< at most one expanded frame per this much travel
  double recovery_timeout_s = 25;     ///< rotate in place at most this long before giving up
  double recovery_turn_rate = 0.4;
  double lost_timeout_s = 60;    ///< no goals at all for this long: give up
  double obstacle_memory_s = 4;  ///< recent scans kept (by odometry) to see beside the robot

  template <class V>
  void visit(V& v) {
    v.section("frontend", frontend), v.section("localizer", localizer), v.section("goals", goals);
    v.section("planner", planner), v("expand_map", expand_map),
        v("expansion_spacing_m", expansion_spacing_m);
    v("recovery_timeout_s", recovery_timeout_s), v("recovery_turn_rate", recovery_turn_rate);
    v("lost_timeout_s", lost_timeout_s), v("obstacle_memory_s", obstacle_memory_s);
  }
};

struct RepeatInput {
  cv::Mat left;                     ///< 8-bit grey; empty = camera missing this cycle
  cv::Mat right;                    ///< optional; used to give expanded frames 3D points
  Pose2 odom;                       ///< T_o_r
  const LaserScan* scan = nullptr;  ///< null = laser missing: safe stop
  double time_s = 0;
};

enum class RepeatStatus { Following, Recovering, Arrived, Failed };
const char* to_string(RepeatStatus s);

struct StepTimings {
  double frontend_ms = 0, localize_ms = 0, plan_ms = 0, total_ms = 0;
};

struct RepeatOutput {
  double v = 0, w = 0;
  RepeatStatus status = RepeatStatus::Following;
  std::optional<Localization> localization;
  size_t goals = 0;
  std::string message;
  StepTimings timings;
};

struct RepeatStats {
  int frames = 0, localizations = 0, expanded_frames = 0;
};

class Repeater {
 public:
  /// The map is expanded in place when `expand_map` is on; the caller may save it afterwards.
  Repeater(Map& map, const Vocabulary& voc, const StereoCamera& camera, const LaserGeometry& laser,
           RepeatConfig cfg = {});
  RepeatOutput step(const RepeatInput& in);
  const RepeatStats& stats() const { return stats_; }
  const GoalList& goal_list() const { return goals_; }
  const LocalPlanner& planner() const { return planner_; }

 private:
  struct Pending {
    SE3 T_o_c;
    FeatureSet features;
  };
  void attach_pending(const Localization& now);
  RepeatOutput limit(RepeatOutput out, double dt);

  Map& map_;
  const Vocabulary& voc_;
  StereoCamera camera_;
  LaserGeometry laser_;
  RepeatConfig cfg_;
  Frontend frontend_;
  Localizer localizer_;
  GoalList goals_;
  LocalPlanner planner_;
  RepeatStats stats_;
  // Last match, for predictions: keyframe, T_k_c then, and T_o_c then.
  std::optional<std::pair<KeyframeId, SE3>> last_match_;
  SE3 T_o_c_last_match_ = SE3::Identity();
  std::optional<Localization> prev_match_;
  SE3 T_o_c_prev_match_ = SE3::Identity();
  std::vector<Pending> pending_;
  std::optional<Vec2> last_pending_pos_;
  double blocked_since_ = -1, no_goals_since_ = -1, recovery_dir_ = 1;
  double last_time_ = -1, last_v_ = 0, last_w_ = 0;
  bool arrived_ = false, failed_ = false;
  std::string last_message_;
  struct Remembered {
    double time;
    SE3 T_o_r;
    std::vector<Vec2> points;  ///< robot frame at that time
  };
  std::deque<Remembered> memory_;
  std::vector<Vec2> remembered_points(const SE3& T_o_r_now, double now);
  RepeatOutput finish(RepeatOutput out, std::chrono::steady_clock::time_point t0);
};

}  // namespace retrace
