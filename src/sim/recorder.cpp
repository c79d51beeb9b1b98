#include "sim/recorder.hpp"

#include "retrace/common/binary_io.hpp"
#include "retrace/viz/canvas.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>

namespace retrace::sim {

std::vector<Vec2> world_outline_points(const Scenario& s) {
  std::vector<Vec2> pts;
  for (const auto& w : s.walls) pts.push_back(w.a), pts.push_back(w.b);
  for (const auto& p : s.teach_route) pts.push_back(p);
  return pts;
}

void draw_world(TopDownCanvas& c, const Scenario& s, bool repeat_phase) {
  for (const auto& w : s.walls) c.line(w.a, w.b, cv::Scalar(60, 60, 60), 3);
  for (const auto& b : s.boxes)
    c.rect(b.center, b.yaw, b.size.head<2>(), cv::Scalar(150, 170, 190), true);
  for (const auto& p : s.pillars) c.dot(p.center, cv::Scalar(120, 120, 120), 5);
  if (repeat_phase)
    for (const auto& b : s.repeat.obstacles)
      c.rect(b.center, b.yaw, b.size.head<2>(), cv::Scalar(0, 200, 255), true);
}

namespace {

RecordSummary record_into(const Scenario& scenario, const SimConfig& cfg, uint64_t seed,
                          const std::filesystem::path& out, bool with_right,
                          const Progress& progress, bool with_depth, Phase phase) {
  const auto t0 = std::chrono::steady_clock::now();
  Simulator sim(scenario, phase, cfg, seed);
  RunDirWriter writer(out, sim.calibration(), with_right);
  PurePursuit op(scenario.teach_route, scenario.teach_speed);
  const double period = 1.0 / cfg.camera_rate_hz;
  const double length = scenario.route_length();
  const double timeout = std::min(3.0 * length / scenario.teach_speed + 30, cfg.max_duration_s);
  std::vector<Vec2> gt_path, odom_path;
  const SE3 T_w_o = sim.start_pose().to_se3();  // odometry starts at the start pose
  int index = 0;
  while (!op.done() && sim.time() < timeout) {
    const Pose2 gt = sim.ground_truth();
    auto [v, w] = op.command(gt);
    if (op.done()) break;
    const StereoImages img = sim.render(with_right, with_depth);
    FrameRecord rec;
    rec.index = index++;
    rec.time_s = sim.time();
    rec.odom = sim.odometry();
    rec.ground_truth = gt;
    writer.add(rec, img.left, img.right, sim.laser(), img.depth);
    gt_path.emplace_back(gt.x, gt.y);
    odom_path.push_back((T_w_o * rec.odom.to_se3()).translation().head<2>());
    sim.set_command(v, w);
    sim.step(period);
    if (progress && index % 10 == 0)
      progress(std::min(1.0, sim.distance() / std::max(1e-6, length)), "teach drive");
  }
  writer.close();

  RecordSummary s;
  s.frames = index;
  s.distance_m = sim.distance();
  s.duration_s = sim.time();
  s.collisions = sim.collisions();
  s.reached_end = op.done();
  const Vec2 gt_end(sim.ground_truth().x, sim.ground_truth().y);
  const Vec2 odom_end = (T_w_o * sim.odometry().to_se3()).translation().head<2>();
  s.odometry_drift_percent = 100.0 * (gt_end - odom_end).norm() / std::max(1e-6, s.distance_m);
  s.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  s.sim_seconds_per_wall_second = s.duration_s / std::max(1e-6, s.wall_seconds);

  nlohmann::json j{{"scenario", scenario.name},
                   {"world", phase == Phase::Repeat ? "repeat" : "teach"},
                   {"seed", seed},
                   {"frames", s.frames},
                   {"distance_m", s.distance_m},
                   {"duration_s", s.duration_s},
                   {"odometry_drift_percent", s.odometry_drift_percent},
                   {"collisions", s.collisions},
                   {"reached_end", s.reached_end},
                   {"resolution", {cfg.width, cfg.height}},
                   {"wall_seconds", s.wall_seconds},
                   {"sim_seconds_per_wall_second", s.sim_seconds_per_wall_second}};
  write_text_file(out / "summary.json", j.dump(2) + "\n");

  auto [lo, hi] = TopDownCanvas::bounds(world_outline_points(scenario), 0.5);
  TopDownCanvas canvas(lo, hi, 40);
  canvas.grid_and_scale_bar();
  draw_world(canvas, scenario, phase == Phase::Repeat);
  canvas.polyline(gt_path, cv::Scalar(0, 160, 0), 2);
  canvas.polyline(odom_path, cv::Scalar(0, 0, 220), 1);
  if (!gt_path.empty()) canvas.start_end(gt_path.front(), gt_path.back());
  canvas.title(scenario.name +
               (phase == Phase::Repeat ? ": drive in the repeat world" : ": teach drive"));
  canvas.legend("ground truth", cv::Scalar(0, 160, 0));
  canvas.legend("wheel odometry", cv::Scalar(0, 0, 220));
  canvas.save(out / "plot.png");
  return s;
}

}  // namespace

RecordSummary record_teach_run(const Scenario& scenario, const SimConfig& cfg, uint64_t seed,
                               const std::filesystem::path& out, bool with_right,
                               const Progress& progress, bool with_depth, Phase phase) {
  std::error_code ec;
  const bool existed = std::filesystem::exists(out, ec);
  try {
    return record_into(scenario, cfg, seed, out, with_right, progress, with_depth, phase);
  } catch (...) {
    // A failed recording leaves no half-made run directory behind for teach to trip over.
    if (!existed) std::filesystem::remove_all(out, ec);
    throw;
  }
}

}  // namespace retrace::sim
