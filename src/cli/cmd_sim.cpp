// `retrace sim ...`: simulated worlds.
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "retrace/common/log.hpp"
#include "sim/recorder.hpp"

#include <memory>

namespace retrace::cli {
namespace {

struct RecordArgs {
  std::string scenario;
  std::string out;
  std::string config;
  uint64_t seed = 1;
  int width = 0, height = 0;
  bool no_right = false;
};

std::string scenario_help() {
  std::string s = "Built-in scenario (";
  const auto names = sim::builtin_scenarios();
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s + ") or a scenario YAML file (docs/scenarios.md)";
}

int run_record(const RecordArgs& a) {
  const sim::Scenario scenario = sim::load_scenario(a.scenario);
  sim::SimConfig cfg = load_config_file<sim::SimConfig>(a.config);
  if (a.width > 0) cfg.width = a.width;
  if (a.height > 0) cfg.height = a.height;
  log().info("scenario {}: {} ({:.1f} m route)", scenario.name, scenario.description,
             scenario.route_length());
  log().info("simulator config:\n{}", to_yaml_string(cfg));
  ProgressBar bar("record " + scenario.name);
  const auto s = sim::record_teach_run(scenario, cfg, a.seed, a.out, !a.no_right,
                                       [&](double f, const std::string& st) { bar.update(f, st); });
  bar.finish();
  std::printf(
      "recorded %s into %s\n  frames %d, distance %.2f m, duration %.1f s, odometry drift %.2f %%, "
      "collisions %d, %s\n  %.2f simulated s per wall s\n",
      scenario.name.c_str(), a.out.c_str(), s.frames, s.distance_m, s.duration_s,
      s.odometry_drift_percent, s.collisions, s.reached_end ? "reached the end" : "DID NOT reach the end",
      s.sim_seconds_per_wall_second);
  return s.reached_end && s.collisions == 0 ? 0 : 1;
}

}  // namespace

void register_sim(CLI::App& app) {
  auto* sim = app.add_subcommand("sim", "Simulated worlds: record a teach drive, or teach and repeat in closed loop");
  auto* rec = sim->add_subcommand("record", "Drive a scenario's teach route and write a run directory");
  auto args = std::make_shared<RecordArgs>();
  rec->add_option("scenario", args->scenario, scenario_help())->required();
  rec->add_option("--out", args->out, "Output run directory")->required();
  rec->add_option("--seed", args->seed, "Random seed (noise, odometry errors)");
  rec->add_option("--config", args->config, "Simulator config YAML (fields of SimConfig)");
  rec->add_option("--width", args->width, "Image width (default 640)");
  rec->add_option("--height", args->height, "Image height (default 480)");
  rec->add_flag("--no-right", args->no_right, "Do not render or store the right camera");
  commands().push_back({rec, [args] { return run_record(*args); }});
}

}  // namespace retrace::cli
