#pragma once
// `retrace sim SCENARIO`: teach with the scripted operator, build (and cluster) the map, apply the
// scenario's repeat-time changes, repeat in closed loop until arrival or timeout, and report.
#include "retrace/repeat/repeater.hpp"
#include "retrace/teach/teacher.hpp"
#include "sim/recorder.hpp"

#include <filesystem>
#include <nlohmann/json.hpp>

namespace retrace::sim {

struct ClosedLoopOptions {
  std::string method = "ours";  ///< a name of methods/registry.hpp (closed_loop_methods())
  uint64_t seed = 1;
  SimConfig sim;
  TeachConfig teach;
  RepeatConfig repeat;
  std::filesystem::path out;     ///< report.json, plot.png, map.rmap; empty = write nothing
  std::filesystem::path map_in;  ///< repeat on this map instead of teaching (e.g. an expanded one)
  bool save_expanded = false;    ///< write the expanded map to out/map-expanded.rmap
  /// Keep in the saved map the frames of a repeat that did not arrive. Off: such a repeat's
  /// frames are dropped (they may carry the error that stopped it), what it taught the map
  /// about older frames (their uses) is kept.
  bool learn_unfinished = false;
  /// The experience this repeat's expanded frames belong to: which run, and when (empty: the
  /// scenario and seed; the scenario's hour when it sets one).
  std::string experience_label, experience_when;
  double timeout_factor = 3.0;  ///< repeat timeout = factor * route / teach speed + 60 s
  /// A mission over the scenario's route network (overriding its repeat.from / repeat.to):
  /// start at place `from` (empty: the scenario's), go to place `to`.
  std::string from, to;
  double locate_timeout_s = 15;  ///< a mission's start: not localised on the map by then = lost
  Progress progress;
};

struct ClosedLoopReport {
  std::string scenario, method;
  uint64_t seed = 0;
  bool success = false, arrived = false, timeout = false;
  /// How the run ended: arrived, blocked, lost, timeout, or collided (any contact at all).
  std::string status;
  std::string repeat_status;        ///< the repeater's own last mode
  std::string message;              ///< the repeater's last reason
  std::string expected = "arrive";  ///< the scenario's expectation: arrive or blocked
  std::vector<Contact> contacts;
  double stopped_x = 0, stopped_y = 0;  ///< where the robot ended (world frame)
  double blocked_after_s = -1;  ///< blocked: seconds from first meeting an obstacle to the stop
  double route_driven_fraction = 0;  ///< share of the taught chain passed, in order
  int detours = 0, waits = 0;
  double endpoint_error_m = 0, path_rms_m = 0, duration_s = 0;
  double repeat_distance_m = 0;  ///< driven during the repeat (odometry-free ground truth)
  int collisions = 0, localizations = 0, frames = 0, expanded_frames = 0;
  int hidden_frames = 0;  ///< frames not localised because movers hid the view
  int blank_frames = 0;   ///< frames whose image showed nothing (a covered or blinded camera)
  double longest_unmatched_m = 0;  ///< the longest odometry distance between two matches
  int keyframes_raw = 0, keyframes_clustered = 0;
  double step_ms_median = 0, frontend_ms_median = 0, localize_ms_median = 0, plan_ms_median = 0;
  double step_ms_p99 = 0, frontend_ms_p99 = 0, localize_ms_p99 = 0, plan_ms_p99 = 0;
  double teach_odometry_drift_percent = 0, repeat_odometry_drift_percent = 0;
  /// A mission over a route network: where it went, the path (or why there was none), and how
  /// long the start took to localise on the map (-1: never).
  struct Mission {
    std::string from, to, path, refusal;
    double length_m = 0, located_after_s = -1;
    double located_error_m = -1;  ///< how far the trusted fix was from the truth
    int relocalizations = 0;      ///< lost on its path, localised on the whole network again
    int junctions = 0;
  };
  std::optional<Mission> mission;
  nlohmann::json to_json() const;
};

/// The method names `--method` accepts.
std::vector<std::string> closed_loop_methods();

/// A mission's start that is not a place: `ROUTE@METRES[,LEFT_M,YAW_DEG]` (along a route's
/// taught waypoints, offset to the left and turned) or `pose:X,Y,YAW_DEG` (world frame).
/// Nothing for a place name or an empty one (the network resolves those); throws InputError for
/// a malformed start, an unknown route or a name that no route end has.
std::optional<Pose2> mission_start_pose(const Scenario& s, const std::string& from);

ClosedLoopReport run_closed_loop(const Scenario& scenario, const Vocabulary& voc,
                                 ClosedLoopOptions opt);

}  // namespace retrace::sim
