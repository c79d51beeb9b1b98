#pragma once
// `retrace sim record`: drives the teach route with the scripted operator and writes a run
// directory.
#include "retrace/viz/canvas.hpp"
#include "sim/operator.hpp"
#include "sim/simulator.hpp"

#include <filesystem>
#include <functional>

namespace retrace::sim {

struct RecordSummary {
  int frames = 0;
  double distance_m = 0;
  double duration_s = 0;
  double odometry_drift_percent = 0;
  int collisions = 0;
  double wall_seconds = 0;
  double sim_seconds_per_wall_second = 0;
  bool reached_end = false;
};

using Progress = std::function<void(double fraction, const std::string& status)>;

/// Records the teach drive of `scenario` into `out` (run directory + summary.json + plot.png).
/// `phase` Repeat drives the same route through the world as the repeat finds it (its changes,
/// start offset and odometry noise applied): frames for offline repeats and map studies. The
/// operator follows the taught route blindly, so obstacles on it are driven into.
RecordSummary record_teach_run(const Scenario& scenario, const SimConfig& cfg, uint64_t seed,
                               const std::filesystem::path& out, bool with_right = true,
                               const Progress& progress = {}, bool with_depth = false,
                               Phase phase = Phase::Teach);

/// Draws the scenario's walls, furniture and (repeat-phase) obstacles onto a canvas.
void draw_world(retrace::TopDownCanvas& canvas, const Scenario& s, bool repeat_phase);
std::vector<Vec2> world_outline_points(const Scenario& s);

}  // namespace retrace::sim
