#pragma once
// The repeat's decisions (paper Sec. III-C.3-4 and beyond): the goal list, the local planner, the
// rolling obstacle map, moving obstacles and detours, as a state machine. Every transition is
// decided in one place (RepeatController::decide) and each mode's command comes from one small
// function:
//
//   Localising  no goal yet (start) or every goal lost: turn slowly to find a match
//   Following   the paper's Algorithm 1: arcs scored against the first goals of the goal list
//   Detouring   the route ahead is blocked by something new, or passes a parked object (a cart
//               may set off from it) within its berth: follow a path around it (detour.hpp)
//   Waiting     stopped: a moving obstacle is about to cross our way (backing away when it comes
//               at us), before the lane of a mover that crosses the route and may be back before
//               we are through (crossing_lanes.hpp), or no path to any goal exists yet (watching
//               whether one opens)
//   GivingWay   a moving obstacle comes at us and we stand in its path (it may not stop: a cart
//               pushed blind): pull aside out of its swept path, within the route's band, stop
//               there facing along the route, and rejoin once it has passed (backing away, as in
//               Waiting, only when there is no room aside)
//   Recovering  no arc is free (too close to something): rotate in place or back off briefly
//   Arrived     at the route's end                                                (final)
//   Blocked     no path to any goal within the detour bounds for blocked_timeout_s (final)
//   Lost        no goal for lost_timeout_s                                         (final)
//
// It never sees an image: it is fed the odometry, the scan and, when there was one, the match of
// the frame against the map (see Repeater), so it can be tested with scripted inputs. (Its
// config holds the frontend's, which the Repeater uses.)
#include "retrace/features/frontend.hpp"
#include "retrace/repeat/crossing_lanes.hpp"
#include "retrace/repeat/detour.hpp"
#include "retrace/repeat/goal_list.hpp"
#include "retrace/repeat/known_ground.hpp"
#include "retrace/repeat/local_world_model.hpp"
#include "retrace/repeat/localizer.hpp"
#include "retrace/repeat/planner.hpp"
#include "retrace/repeat/recovery.hpp"

#include <deque>
#include <map>
#include <optional>
#include <string>

namespace retrace {

struct RepeatConfig {
  FrontendConfig frontend;
  LocalizerConfig localizer;
  GoalConfig goals;
  PlannerConfig planner;
  ObstacleMemoryConfig obstacles;
  MovingObstacleConfig movers;
  DetourConfig detour;
  CrossingConfig crossings;
  ParkedConfig parked;
  bool expand_map = true;
  double expansion_spacing_m = 0.25;  ///< at most one expanded frame per this much travel
  int expansion_min_features = 20;    ///< an unmatched frame with fewer 3D features is not kept
  /// Unmatched frames are attached only when the matches before and after them agree to this
  /// much plus expansion_drift_per_m per metre between them (MapExpanderConfig). 0: always.
  double expansion_max_correction_m = 0.1;
  double expansion_drift_per_m = 0.02;
  /// The later match's correction shared among the frames between the two matches by the way
  /// driven to each (MapExpanderConfig::share_correction).
  bool expansion_share_correction = true;
  /// A saved expanded map keeps at most this many expanded frames per keyframe, over all its
  /// experiences: the least used are dropped (Map::prune_expanded). 0: no bound.
  int expansion_cap_per_keyframe = 8;
  /// Tracked movers hiding at least this fraction of the image's width: the frame is neither
  /// localised nor kept for the map, and the pose goes on odometry. Behind a cart all the camera
  /// sees of the map is floor and near walls, whose tiles and panels alias by one period; a
  /// frame kept would bring the cart into the map. 0 = off.
  double hidden_view_fraction = 0.3;
  double recovery_timeout_s = 25;  ///< Recovering at most this long, then Blocked
  double recovery_turn_rate = 0.4;
  double recovery_backoff_s = 2.0;       ///< too close to rotate: back off at most this long...
  double recovery_backoff_speed = 0.05;  ///< ...this slowly
  /// Turning on the spot and backing only over ground known free (KnownGround: driven over or
  /// seen by the laser); else the robot moves off forwards at move_off_speed (m/s) first. A turn
  /// over ground not known may go blind_turn_rad (its rear corners 0.225 m/rad backwards) before.
  bool known_ground_only = true;
  double move_off_speed = 0.05;
  double blind_turn_rad = 0.05;
  double lost_timeout_s = 60;       ///< no goals at all for this long: Lost
  double blocked_timeout_s = 20;    ///< no path to any goal for this long: Blocked
  double route_check_m = 3.0;       ///< how far along the goals the way ahead is checked
  double stop_ttc_s = 2.0;          ///< stop when a moving obstacle would meet us sooner
  double backoff_ttc_s = 1.5;       ///< standing, and one comes at us sooner: back away
  double backoff_speed = 0.15;      ///< m/s, backing away from a moving obstacle
  double wait_clear_s = 1.0;        ///< the way must stay clear this long before going on
  double max_wait_s = 90;           ///< waiting for moving obstacles longer than this: Blocked
  double people_margin_m = 0.25;    ///< clearance kept from moving obstacles
  bool give_way = true;             ///< pull aside out of the way of what comes at us...
  double give_way_ttc_s = 8.0;      ///< ...when standing still would meet it sooner
  double give_way_margin_m = 0.05;  ///< beside its swept path (beyond both radii)...
  /// ...widening by this heading error as it comes (0 = off: on fresh worlds 6 deg did no
  /// better than none, docs/evaluation.md)
  double give_way_heading_deg = 0;
  double give_way_max_path_m = 2.5;  ///< the place aside is at most this far to drive
  /// A standing robot pulls aside even when the place cannot be reached before the mover
  /// arrives, if it can drive there straight (forwards, or backwards into a place behind): out
  /// of part of its swept path beats standing in the middle of it, where a blind cart hits for
  /// sure. Not when backing away alone escapes it.
  bool give_way_when_late = true;
  /// The same for a robot driving on towards a mover that its own way on meets: to a place in
  /// front of its side, on an arc at speed (turning in place first would take the time there
  /// is; `blind-office-310`: a cart setting off 4.4 m ahead at 0.74 m/s).
  bool give_way_late_on_arc = true;
  /// A mover that stopped on the route ahead may set off again towards the robot: wait this far
  /// before it (along the route, to where the robot would first come too close), backing away
  /// when nearer, instead of detouring close beside it; 0 = off (it is an obstacle as any).
  /// Far enough that, when it comes back at a cart's pace, there is time to pull aside.
  double standing_mover_gap_m = 2.0;
  double standing_mover_s = 20;       ///< ... for at most this long; then it is an obstacle as any
  double arrival_overshoot_m = 0.15;  ///< final goal behind the robot and this close: arrived
  double safety_lookahead_s = 0.3;    ///< forward commands must keep this much time free
  double first_step_dt_s = 0.1;       ///< time step assumed before the second input
  /// A scan in which fewer beams than this measured anything (laser.hpp, measured_fraction), or
  /// of another beam count than the laser's, is no scan: the robot stops.
  double min_scan_measured_fraction = 0.1;
  /// A camera image whose structure (camera_checks.hpp, image_structure: grey levels) is below
  /// this shows nothing: a covered lens, darkness, a camera blinded. It is not localised nor kept,
  /// and when the images have shown nothing for blank_image_timeout_s the robot stands until
  /// they show something again (0: never). An unfamiliar view is driven through on odometry; a
  /// camera that sees nothing is a sensor fault. A plain view is not blank when half the laser's
  /// beams within the camera's view return nearer than blank_near_m to it: a surface close in
  /// front (a plain wall, a cart by the lens) fills the image and is plain close up.
  double blank_image_structure = 2.0;
  double blank_image_timeout_s = 0.5;
  double blank_near_m = 1.5;
  /// A repeat is refused when the camera's mount on the robot (TF, a recording's calibration)
  /// is further than this from the map's (map.hpp, camera_mount_difference).
  double mount_tolerance_m = 0.03;
  double mount_tolerance_deg = 2.0;

  template <class V>
  void visit(V& v) {
    v.section("frontend", frontend), v.section("localizer", localizer), v.section("goals", goals);
    v.section("planner", planner), v.section("obstacles", obstacles), v.section("movers", movers);
    v.section("detour", detour), v.section("crossings", crossings), v.section("parked", parked);
    v("expand_map", expand_map), v("expansion_spacing_m", expansion_spacing_m),
        v("expansion_min_features", expansion_min_features);
    v("expansion_max_correction_m", expansion_max_correction_m),
        v("expansion_drift_per_m", expansion_drift_per_m);
    v("expansion_share_correction", expansion_share_correction);
    v("expansion_cap_per_keyframe", expansion_cap_per_keyframe);
    v("hidden_view_fraction", hidden_view_fraction);
    v("recovery_timeout_s", recovery_timeout_s), v("recovery_turn_rate", recovery_turn_rate);
    v("recovery_backoff_s", recovery_backoff_s),
        v("recovery_backoff_speed", recovery_backoff_speed);
    v("known_ground_only", known_ground_only), v("move_off_speed", move_off_speed);
    v("blind_turn_rad", blind_turn_rad);
    v("lost_timeout_s", lost_timeout_s), v("blocked_timeout_s", blocked_timeout_s);
    v("route_check_m", route_check_m), v("stop_ttc_s", stop_ttc_s),
        v("backoff_ttc_s", backoff_ttc_s), v("backoff_speed", backoff_speed);
    v("wait_clear_s", wait_clear_s), v("max_wait_s", max_wait_s),
        v("people_margin_m", people_margin_m);
    v("give_way", give_way), v("give_way_ttc_s", give_way_ttc_s),
        v("give_way_margin_m", give_way_margin_m), v("give_way_max_path_m", give_way_max_path_m);
    v("give_way_when_late", give_way_when_late), v("give_way_late_on_arc", give_way_late_on_arc);
    v("blank_image_structure", blank_image_structure),
        v("blank_image_timeout_s", blank_image_timeout_s), v("blank_near_m", blank_near_m);
    v("mount_tolerance_m", mount_tolerance_m), v("mount_tolerance_deg", mount_tolerance_deg);
    v("standing_mover_gap_m", standing_mover_gap_m), v("standing_mover_s", standing_mover_s);
    v("give_way_heading_deg", give_way_heading_deg);
    v("arrival_overshoot_m", arrival_overshoot_m), v("safety_lookahead_s", safety_lookahead_s),
        v("first_step_dt_s", first_step_dt_s);
    v("min_scan_measured_fraction", min_scan_measured_fraction);
  }
  RecoveryLimits recovery() const {
    return {.turn_rate = recovery_turn_rate,
            .backoff_s = recovery_backoff_s,
            .backoff_speed = recovery_backoff_speed};
  }
  /// The fields of this struct (YAML loading checks the sections as it reads them; validate_tree
  /// checks a whole config built in code).
  void validate(const ConfigCheck& c) const;
};

/// Time (s) to drive `d` metres one way from speed `v0` (signed: negative is the other way, so
/// the robot brakes first) under the speed and acceleration limits.
double time_to_travel(double v0, double d, double v_max, double accel);

enum class RepeatStatus {
  Localising,
  Following,
  Detouring,
  Waiting,
  GivingWay,
  Recovering,
  Arrived,
  Blocked,
  Lost
};
const char* to_string(RepeatStatus s);
/// Arrived, Blocked and Lost end the repeat.
bool is_final(RepeatStatus s);

struct ControlOutput {
  double v = 0, w = 0;
  RepeatStatus status = RepeatStatus::Localising;
  std::string message;  ///< why the robot does what it does (stable wording per situation)
  size_t goals = 0;
};

struct ControlStats {
  int detours = 0, waits = 0, give_ways = 0;
  double driven_m = 0;  ///< odometry distance while repeating
  /// Odometry distance since the last match (0 before the first), and the longest such stretch.
  double unmatched_m = 0, longest_unmatched_m = 0;
};

class RepeatController {
 public:
  RepeatController(const Map& map, const LaserGeometry& laser, RepeatConfig cfg);
  /// One cycle. `scan` null or a non-finite odometry: safe stop, the timers paused.
  /// `T_o_r_scan`: the pose when the scan was taken, when that is not the frame's instant.
  ControlOutput step(const Pose2& T_o_r, const LaserScan* scan,
                     const std::optional<Localization>& match, double time_s,
                     const std::optional<Pose2>& T_o_r_scan = std::nullopt);
  /// Chain positions a match may come from: around the route progress, never a later pass of
  /// the same place.
  std::pair<size_t, size_t> match_bounds() const;
  /// One cycle in which a sensor says nothing usable: stand, saying `why`; the mode and its timers
  /// stay where they were (the time spent does not count against them).
  ControlOutput stand(double time_s, std::string why);
  RepeatStatus status() const { return mode_; }
  const LaserGeometry& laser() const { return laser_; }
  const ControlStats& stats() const { return stats_; }
  const GoalList& goal_list() const { return goals_; }
  const LocalPlanner& planner() const { return planner_; }
  const std::optional<DetourPath>& detour() const { return detour_; }
  /// While giving way: the path to the place aside (odometry frame).
  const std::optional<DetourPath>& aside() const { return aside_; }
  const std::vector<MovingObstacle>& moving_obstacles() const { return world_.movers(); }
  const CrossingLanes& crossing_lanes() const { return lanes_; }
  /// Fraction of the taught chain passed so far (0..1).
  double route_progress() const;

 private:
  /// What one cycle found out, the input of decide().
  struct Facts {
    bool have_goals = false, arrived = false, route_blocked = false, arcs_free = false;
    bool parked_near = false;  ///< the route ahead passes within the berth of a parked object
    // Time to collision with moving obstacles (-1 = none within the horizon) if we...
    double ttc_go = -1;     ///< ...drive the motion we would drive
    double ttc_stand = -1;  ///< ...stand still
    double ttc_back = -1;   ///< ...back away
    PlanResult follow;      ///< Algorithm 1 against the goal list
  };
  /// `T_o_r_scan`: where the robot was when the scan was taken (T_o_r: where it is now).
  void perceive(const LaserScan& scan, const Pose2& T_o_r, const Pose2& T_o_r_scan, double now);
  Facts assess(const Pose2& T_o_r);
  bool route_ahead_blocked(const std::vector<Vec2>& goals_r) const;
  /// Soonest time to collision with any of `movers_r` driving (v, w); -1 when none.
  double worst_ttc(double v, double w, const std::vector<MovingObstacle>& movers_r) const;
  /// `first`: the first goal the detour may end at.
  bool plan_detour(const Pose2& T_o_r, double now, size_t first = 0);
  /// No detour yet, not detouring, or the replan period has run out.
  bool detour_replan_due(double now) const;
  /// The parked objects' berth for the detour planner (their edges, odometry frame).
  Berth parked_berth() const;
  /// The first goal beyond the berth of every parked object the route passes.
  size_t first_goal_past_parked() const;
  /// Not blocked, but the route passes a parked object within its berth: a detour that keeps
  /// further from it, when there is one; true when it decided this cycle's mode.
  bool decide_pass_wide(const Pose2& T_o_r, double now);
  void decide(const Facts& f, const Pose2& T_o_r, double now);
  /// Where each moving obstacle will sweep over `horizon_s` (constant velocity); while giving
  /// way, also those passing unseen, each on the line frozen when we decided.
  std::vector<SweptPath> swept_paths(double horizon_s, double now, const Vec2& robot) const;
  /// While giving way, the movers seen now on their frozen heading but where they are now: a
  /// line frozen from far away can be tenths of a metre beside where the mover comes.
  std::vector<SweptPath> live_swept_paths(double horizon_s, const Vec2& robot) const;
  /// Both of the above: what the place aside must stay out of.
  std::vector<SweptPath> give_way_paths(double now, const Vec2& robot) const;
  /// Keeps f's line, radius and speed as they are now (GivingWay's frozen_).
  void freeze(const MovingObstacle& f);
  /// Updates passing_ with this cycle's movers and drops those past the robot.
  void track_passing(const Vec2& robot, double now);
  /// GivingWay's transitions; true when it decided this cycle's mode.
  bool decide_give_way(const Facts& f, const Pose2& T_o_r, double now);
  /// A place aside out of `away_from`, within the route's bound (DetourPlanner::pull_aside).
  std::optional<DetourPath> plan_aside(const Vec2& robot, const std::vector<SweptPath>& away_from,
                                       double now);
  /// While giving way: true when a mover, placed where it is now, comes over the robot or its
  /// place (`swept`: on the lines frozen when we decided); the place then moves further aside,
  /// the same side, where there is room (at most every 0.5 s).
  bool move_further_aside(const Vec2& robot, const std::vector<SweptPath>& swept, double now);
  /// The route from the robot along the goals (odometry frame).
  std::vector<Vec2> route_ahead(const Pose2& T_o_r) const;
  /// Waiting before a crossing lane that is not clear; true when it decided this cycle's mode.
  bool decide_crossing_hold(const Pose2& T_o_r, double now);
  /// Keeping back from a mover standing on the route ahead; true when it decided the mode.
  /// `*standing_ahead`: one stands on the route ahead within the checked distance.
  bool decide_keep_back(const Pose2& T_o_r, double now, bool* standing_ahead);
  void enter(RepeatStatus m, double now, std::string why);
  void start_no_path(const Pose2& T_o_r, double now);
  void clear_no_path(const Pose2& T_o_r);

  void command_localising(ControlOutput& out);
  void command_following(const Facts& f, ControlOutput& out);
  void command_detouring(const Pose2& T_o_r, ControlOutput& out);
  void command_waiting(const Facts& f, ControlOutput& out);
  void command_giving_way(const Pose2& T_o_r, double now, ControlOutput& out);
  void command_recovering(double now, ControlOutput& out);
  bool rear_free() const;
  Footprint footprint() const { return cfg_.planner.footprint(); }
  /// The robot's radius when it keeps out of a mover's swept path.
  double give_way_radius() const {
    return footprint().circumscribed_radius() + cfg_.give_way_margin_m;
  }
  ControlOutput limit(ControlOutput out, double dt);
  /// A cycle's start: its time step (`dt`, from the last cycle's time) and the output saying the
  /// mode as it is.
  ControlOutput open_cycle(double time_s, double& dt);

  const Map& map_;
  LaserGeometry laser_;
  RepeatConfig cfg_;
  GoalList goals_;
  LocalPlanner planner_;
  LocalWorldModel world_;  ///< movers, where they stopped, the remembered static obstacles
  DetourPlanner detour_planner_;
  CrossingLanes lanes_;
  KnownGround known_;          ///< driven over or seen free: where turning on the spot may sweep
  bool sweep_known_ = true;    ///< this cycle, a turn on the spot would sweep known ground only
  double blind_turn_rad_ = 0;  ///< turned since it did
  ControlStats stats_;

  /// The modes' timers: when something began (seconds of repeat time; negative: not running).
  struct Timers {
    double mode_since = 0;       ///< the current mode was entered
    double no_goals_since = -1;  ///< every goal lost
    double no_path_since = -1;   ///< no path to any goal
    double clear_since = -1;     ///< the way clear of movers again, after waiting for them
    double detour_since = -1;    ///< the detour began
    double last_plan = -1e9;     ///< the detour was last planned
    double people_since = -1;    ///< waiting for movers
    double hold_since = -1;      ///< holding before a crossing lane
    double aside_changed = -1;   ///< the place aside was last chosen
    /// A sensor dropout of `dt` does not count against them: they resume where they were.
    void shift(double dt);
  };

  RepeatStatus mode_ = RepeatStatus::Localising;
  std::string reason_ = "looking for a first match";
  Timers timers_;
  /// Waiting inside a crossing lane while its mover comes: leave it at this speed (+ ahead,
  /// - back), 0 otherwise.
  double escape_v_ = 0;
  bool waiting_for_people_ = false;
  std::pair<Vec2, size_t> no_path_anchor_{Vec2::Zero(), 0};  ///< where, at which progress
  double recovery_dir_ = 1;
  std::optional<DetourPath> detour_;
  std::optional<DetourPath> aside_;  ///< GivingWay: the path to the place out of the way
  bool aside_late_ = false;          ///< the place was chosen with no time to turn towards it
  bool aside_on_arc_ = false;        ///< ...and is driven to on an arc, without stopping
  /// GivingWay: the movers we give way to, as last seen (time), predicted on when the laser no
  /// longer sees them (beside and behind the robot) until they are past.
  std::vector<std::pair<MovingObstacle, double>> passing_;
  /// While giving way, each mover's line of motion as it was when the robot decided: seen from
  /// aside, a mover's visible points shift towards the robot and its fitted line with them, which
  /// would chase the robot across the corridor.
  struct FrozenTrack {
    Vec2 p0, dir;   ///< a point of its line and the unit direction
    double radius;  ///< its radius then
    /// its speed then: seen from afar, before the robot turned or the mover went beside it,
    /// where its visible part lags and its speed looks lower
    double speed;
  };
  std::map<int, FrozenTrack> frozen_;  ///< id -> as when the robot decided
  int matches_ = 0;
  std::optional<Pose2> last_odom_;
  double last_time_ = -1, last_v_ = 0, last_w_ = 0;
};

}  // namespace retrace
