#pragma once
// What retrace_sim_robot measures over ROS, written as report.json and plot.png like `retrace sim`.
#include "sim/metrics.hpp"
#include "sim/scenario.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace retrace::ros1 {

struct SimRobotReport {
  std::string scenario;
  uint64_t seed = 0;
  bool success = false, arrived = false, timeout = false;
  std::string status, teach_message;
  double endpoint_error_m = 0, path_rms_m = 0, duration_s = 0;
  double repeat_distance_m = 0;  ///< driven during the repeat (ground truth)
  int collisions = 0, frames = 0, localizations = 0;
  std::vector<double> step_ms;  ///< the node's step time per frame (from its diagnostics)
  int commands = 0;             ///< cmd_vel messages received during the repeat
  double wall_s = 0;            ///< wall time of the repeat
  // Scan dropout check (when asked): when the scans stopped, when zero velocity followed.
  double scan_dropped_at_s = -1, zero_after_drop_s = -1;
  std::string why_after_drop;
  // Pause check (when asked): commands while paused, motion after the first second of it.
  double paused_at_s = -1, pause_max_command = 0, pause_moved_m = -1, resume_moved_m = 0;
  /// One injected fault (retrace_sim_robot --fault) and how the node answered it.
  struct Fault {
    std::string kind;
    double at_s = 0, duration_s = 0;  ///< repeat-phase seconds
    double zero_after_s = -1;  ///< from the fault to the zero that held until it ended; -1: none
    double moved_after_zero_m = -1;  ///< from 0.8 s after that zero (braked) to the fault's end
    double moved_during_m = 0;       ///< from the fault's start to its end
    std::string why;                 ///< the node's newest reason to stop during the fault
  };
  std::vector<Fault> faults;
  int stale_stops = 0;    ///< staleness stops outside the faults' windows (a healthy robot: 0)
  int zero_switches = 0;  ///< non-zero -> zero command changes outside the faults' windows
  nlohmann::json to_json() const;
};

using sim::distance_to_polyline;  // sim/metrics.hpp

void plot_run(const SimRobotReport& r, const sim::Scenario& s, const std::vector<Vec2>& taught,
              const std::vector<Vec2>& repeat, const std::vector<Vec2>& matched,
              const std::filesystem::path& file);

}  // namespace retrace::ros1
