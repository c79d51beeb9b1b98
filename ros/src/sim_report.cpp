#include "sim_report.hpp"

#include "retrace/common/stats.hpp"
#include "retrace/viz/canvas.hpp"
#include "sim/recorder.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace retrace::ros1 {

nlohmann::json SimRobotReport::to_json() const {
  nlohmann::json j = {{"scenario", scenario},
                      {"method", "ours"},
                      {"transport", "ros1"},
                      {"seed", seed},
                      {"success", success},
                      {"arrived", arrived},
                      {"timeout", timeout},
                      {"status", status},
                      {"endpoint_error_m", endpoint_error_m},
                      {"collisions", collisions},
                      {"duration_s", duration_s},
                      {"path_rms_m", path_rms_m},
                      {"repeat_distance_m", repeat_distance_m},
                      {"localizations", localizations},
                      {"frames", frames},
                      {"teach", teach_message},
                      {"step_ms_median", stats::median(step_ms, 0)},
                      {"step_ms_p99", stats::quantile(step_ms, 0.99, 0)},
                      {"cmd_vel_messages", commands},
                      {"cmd_vel_rate_hz_sim", duration_s > 0 ? commands / duration_s : 0},
                      {"cmd_vel_rate_hz_wall", wall_s > 0 ? commands / wall_s : 0},
                      {"repeat_wall_s", wall_s}};
  j["stale_stops"] = stale_stops;
  j["zero_switches"] = zero_switches;
  for (const Fault& f : faults)
    j["faults"].push_back({{"kind", f.kind},
                           {"at_s", f.at_s},
                           {"duration_s", f.duration_s},
                           {"zero_after_s", f.zero_after_s},
                           {"moved_after_zero_m", f.moved_after_zero_m},
                           {"moved_during_m", f.moved_during_m},
                           {"why", f.why}});
  if (paused_at_s >= 0)
    j["pause"] = {{"paused_at_s", paused_at_s},
                  {"max_command", pause_max_command},
                  {"moved_after_first_second_m", pause_moved_m},
                  {"moved_after_resume_m", resume_moved_m}};
  if (scan_dropped_at_s >= 0)
    j["scan_dropout"] = {{"dropped_at_s", scan_dropped_at_s},
                         {"zero_velocity_after_s", zero_after_drop_s},
                         {"why", why_after_drop}};
  return j;
}

void plot_run(const SimRobotReport& r, const sim::Scenario& s, const std::vector<Vec2>& taught,
              const std::vector<Vec2>& repeat, const std::vector<Vec2>& matched,
              const std::filesystem::path& file) {
  auto pts = sim::world_outline_points(s);
  pts.insert(pts.end(), repeat.begin(), repeat.end());
  auto [lo, hi] = TopDownCanvas::bounds(pts, 0.5);
  TopDownCanvas c(lo, hi, 40);
  sim::draw_world(c, s, true);
  c.polyline(taught, cv::Scalar(0, 170, 0), 3);
  c.polyline(repeat, cv::Scalar(200, 80, 0), 2);
  for (const auto& p : matched) c.dot(p, cv::Scalar(150, 0, 150), 2);
  if (!taught.empty()) c.dot(taught.back(), cv::Scalar(0, 120, 0), 6, false);
  c.title(fmt::format("{} over ROS / seed {}: {} (end error {:.3f} m)", r.scenario, r.seed,
                      r.success ? "SUCCESS" : "FAILURE", r.endpoint_error_m));
  c.legend("taught path", cv::Scalar(0, 170, 0));
  c.legend("repeat path", cv::Scalar(200, 80, 0));
  c.legend("localised against the map", cv::Scalar(150, 0, 150));
  c.legend("obstacles", cv::Scalar(0, 200, 255));
  c.save(file);
}

}  // namespace retrace::ros1
