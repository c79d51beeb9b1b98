#pragma once
// Repeat (paper Sec. III-C): frames, odometry and laser scans in, velocity commands out.
//
// The repeat is a state machine; every transition is decided in one place (Repeater::decide) and
// each mode's command comes from one small function:
//
//   Localising  no goal yet (start) or every goal lost: turn slowly to find a match
//   Following   the paper's Algorithm 1: arcs scored against the first goals of the goal list
//   Detouring   the route ahead is blocked by something new: follow a path around it (detour.hpp)
//   Waiting     stopped: a moving obstacle is about to cross our way (backing away when it comes
//               at us), or no path to any goal exists yet (watching whether one opens)
//   Recovering  no arc is free (too close to something): rotate in place or back off briefly
//   Arrived     at the route's end                                   (final)
//   Blocked     no path to any goal within the detour bounds for blocked_timeout_s   (final)
//   Lost        no goal for lost_timeout_s                            (final)
#include "retrace/features/frontend.hpp"
#include "retrace/repeat/detour.hpp"
#include "retrace/repeat/goal_list.hpp"
#include "retrace/repeat/localizer.hpp"
#include "retrace/repeat/moving_obstacles.hpp"
#include "retrace/repeat/obstacle_memory.hpp"
#include "retrace/repeat/planner.hpp"

#include <chrono>
#include <optional>

namespace retrace {

struct RepeatConfig {
  FrontendConfig frontend;
  LocalizerConfig localizer;
  GoalConfig goals;
  PlannerConfig planner;
  ObstacleMemoryConfig obstacles;
  MovingObstacleConfig movers;
  DetourConfig detour;
  bool expand_map = true;
  double expansion_spacing_m = 0.25;  ///< at most one expanded frame per this much travel
  int expansion_min_features = 20;    ///< an unmatched frame with fewer 3D features is not kept
  double recovery_timeout_s = 25;     ///< Recovering at most this long, then Blocked
  double recovery_turn_rate = 0.4;
  double recovery_backoff_s = 2.0;      ///< too close to rotate: back off at most this long...
  double recovery_backoff_speed = 0.05;  ///< ...this slowly
  double lost_timeout_s = 60;            ///< no goals at all for this long: Lost
  double blocked_timeout_s = 20;         ///< no path to any goal for this long: Blocked
  double route_check_m = 3.0;      ///< how far along the goals the way ahead is checked
  double stop_ttc_s = 2.0;         ///< stop when a moving obstacle would meet us sooner
  double backoff_ttc_s = 1.5;      ///< standing, and one comes at us sooner: back away
  double backoff_speed = 0.15;     ///< m/s, backing away from a moving obstacle
  double wait_clear_s = 1.0;       ///< the way must stay clear this long before going on
  double max_wait_s = 90;          ///< waiting for moving obstacles longer than this: Blocked
  double people_margin_m = 0.25;   ///< clearance kept from moving obstacles
  double arrival_overshoot_m = 0.15;  ///< final goal behind the robot and this close: arrived
  double safety_lookahead_s = 0.3;    ///< forward commands must keep this much time free
  double first_step_dt_s = 0.1;       ///< time step assumed before the second input

  template <class V>
  void visit(V& v) {
    v.section("frontend", frontend), v.section("localizer", localizer), v.section("goals", goals);
    v.section("planner", planner), v.section("obstacles", obstacles), v.section("movers", movers);
    v.section("detour", detour);
    v("expand_map", expand_map), v("expansion_spacing_m", expansion_spacing_m),
        v("expansion_min_features", expansion_min_features);
    v("recovery_timeout_s", recovery_timeout_s), v("recovery_turn_rate", recovery_turn_rate);
    v("recovery_backoff_s", recovery_backoff_s),
        v("recovery_backoff_speed", recovery_backoff_speed);
    v("lost_timeout_s", lost_timeout_s), v("blocked_timeout_s", blocked_timeout_s);
    v("route_check_m", route_check_m), v("stop_ttc_s", stop_ttc_s),
        v("backoff_ttc_s", backoff_ttc_s), v("backoff_speed", backoff_speed);
    v("wait_clear_s", wait_clear_s), v("max_wait_s", max_wait_s),
        v("people_margin_m", people_margin_m);
    v("arrival_overshoot_m", arrival_overshoot_m), v("safety_lookahead_s", safety_lookahead_s),
        v("first_step_dt_s", first_step_dt_s);
  }
};

struct RepeatInput {
  cv::Mat left;                     ///< 8-bit grey; empty = camera missing this cycle
  cv::Mat right;                    ///< optional; used to give expanded frames 3D points
  Pose2 odom;                       ///< T_o_r
  const LaserScan* scan = nullptr;  ///< null = laser missing: safe stop
  double time_s = 0;
};

enum class RepeatStatus {
  Localising,
  Following,
  Detouring,
  Waiting,
  Recovering,
  Arrived,
  Blocked,
  Lost
};
const char* to_string(RepeatStatus s);
/// Arrived, Blocked and Lost end the repeat.
bool is_final(RepeatStatus s);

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
  double driven_m = 0;  ///< odometry distance while repeating
};

class Repeater {
 public:
  /// The map is expanded in place when `expand_map` is on; the caller may save it afterwards.
  Repeater(Map& map, const Vocabulary& voc, const StereoCamera& camera, const LaserGeometry& laser,
           RepeatConfig cfg = {});
  RepeatOutput step(const RepeatInput& in);
  RepeatStatus status() const { return mode_; }
  const RepeatStats& stats() const { return stats_; }
  const GoalList& goal_list() const { return goals_; }
  const LocalPlanner& planner() const { return planner_; }
  /// The detour being followed (odometry frame), if any.
  const std::optional<DetourPath>& detour() const { return detour_; }
  const std::vector<MovingObstacle>& moving_obstacles() const { return movers_; }
  /// Fraction of the taught chain passed so far (0..1).
  double route_progress() const;

 private:
  /// What one cycle found out, the input of decide().
  struct Facts {
    bool have_goals = false, arrived = false, route_blocked = false, arcs_free = false;
    // Time to collision with moving obstacles (-1 = none within the horizon) if we...
    double ttc_go = -1;     ///< ...drive the motion we would drive
    double ttc_stand = -1;  ///< ...stand still
    double ttc_back = -1;   ///< ...back away
    PlanResult follow;         ///< Algorithm 1 against the goal list
  };
  struct Pending {
    SE3 T_o_c;
    FeatureSet features;
  };

  void localise(const RepeatInput& in, const SE3& T_o_c, const Pose2& T_o_r, RepeatOutput& out);
  void keep_unmatched(const FrameFeatures& f, const RepeatInput& in, const SE3& T_o_c);
  void attach_pending(const Localization& now);
  void perceive(const RepeatInput& in, const Pose2& T_o_r);
  Facts assess(const Pose2& T_o_r);
  bool route_ahead_blocked(const std::vector<Vec2>& goals_r) const;
  double worst_ttc(double v, double w, const Pose2& T_o_r) const;
  bool plan_detour(const Pose2& T_o_r, double now);
  void decide(const Facts& f, const Pose2& T_o_r, double now);
  void enter(RepeatStatus m, double now, std::string why);
  void start_no_path(const Pose2& T_o_r, double now);
  void clear_no_path(const Pose2& T_o_r);

  void command_localising(RepeatOutput& out);
  void command_following(const Facts& f, RepeatOutput& out);
  void command_detouring(const Pose2& T_o_r, RepeatOutput& out);
  void command_waiting(const Facts& f, RepeatOutput& out);
  void command_recovering(double now, RepeatOutput& out);
  bool rear_free() const;

  RepeatOutput limit(RepeatOutput out, double dt);
  RepeatOutput finish(RepeatOutput out, std::chrono::steady_clock::time_point t0);

  Map& map_;
  const Vocabulary& voc_;
  StereoCamera camera_;
  LaserGeometry laser_;
  RepeatConfig cfg_;
  Frontend frontend_;
  Localizer localizer_;
  GoalList goals_;
  LocalPlanner planner_;
  ObstacleMemory memory_;
  MovingObstacleTracker tracker_;
  DetourPlanner detour_planner_;
  RepeatStats stats_;

  // Mode and its timers (seconds of repeat time; a sensor dropout shifts them, see step()).
  RepeatStatus mode_ = RepeatStatus::Localising;
  std::string reason_ = "looking for a first match";
  double mode_since_ = 0;
  double no_goals_since_ = -1, no_path_since_ = -1, clear_since_ = -1;
  double detour_since_ = -1, last_plan_s_ = -1e9, people_since_ = -1;
  bool waiting_for_people_ = false;
  std::pair<Vec2, size_t> no_path_anchor_{Vec2::Zero(), 0};  ///< where, at which progress
  double recovery_dir_ = 1;
  std::optional<DetourPath> detour_;
  std::vector<MovingObstacle> movers_;  ///< this cycle's moving obstacles, odometry frame

  // The last match: keyframe, T_k_c, and T_o_c then (predicts the next match).
  std::optional<Localization> last_match_;
  SE3 T_o_c_last_match_ = SE3::Identity();
  std::vector<Pending> pending_;
  std::optional<Vec2> last_pending_pos_;
  std::optional<Pose2> last_odom_;
  double last_time_ = -1, last_v_ = 0, last_w_ = 0;
  std::string last_logged_;
};

}  // namespace retrace
