// `retrace sim ...`: simulated worlds.
#ifdef RETRACE_WITH_SIM
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "cli/loop_config.hpp"
#include "cli/progress.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/config/yaml.hpp"
#include "retrace/network/route_network.hpp"
#include "sim/closed_loop.hpp"
#include "sim/generator.hpp"
#include "sim/recorder.hpp"
#ifdef RETRACE_WITH_ROSBAG
#include "bag.hpp"
#endif

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <memory>
#include <optional>

namespace retrace::cli {
namespace {

/// A scenario argument that names a file (not a built-in scenario): an input of the command.
InputPath scenario_input(const std::string& scenario) {
  std::error_code ec;
  return {std::filesystem::is_regular_file(scenario, ec) ? scenario : std::string(),
          "input scenario file"};
}

struct RecordArgs {
  std::string scenario;
  std::string out;
  std::string config;
  uint64_t seed = 1;
  int width = 0, height = 0;
  bool no_right = false;
  bool depth = false;
  std::string bag;
  std::string world = "teach";  ///< teach | repeat: which world of the scenario is driven
  bool force = false;
};

std::string scenario_help() {
  std::string s = "Built-in scenario (";
  const auto names = sim::builtin_scenarios();
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s +
         "), `random` (the generated world of --seed), random:SEED, or a scenario YAML file "
         "(docs/scenarios.md)";
}

struct ViewArgs {
  std::string scenario, out, world = "repeat";
  std::vector<double> offset{0, 0, 0};
  std::vector<double> hours;
  int width = 640, height = 480;
  uint64_t seed = 1;
};

/// What the robot's left camera sees (colour, the ideal camera) from the start pose moved by
/// `offset`, in the teach or the repeat world; with hours, one image per hour side by side.
int run_view(const ViewArgs& a) {
  sim::Scenario s =
      a.scenario == "random" ? sim::generate_scenario(a.seed) : sim::load_scenario(a.scenario);
  PendingOutput png(a.out, OutputKind::ImageFile, "output image", {scenario_input(a.scenario)});
  s.repeat.start_offset = {a.offset[0], a.offset[1], a.offset[2] * M_PI / 180};
  sim::SimConfig cfg;
  cfg.width = a.width, cfg.height = a.height;
  const sim::Phase phase = a.world == "teach" ? sim::Phase::Teach : sim::Phase::Repeat;
  if (phase == sim::Phase::Teach && (a.offset[0] || a.offset[1] || a.offset[2]))
    throw InputError("sim view: --offset moves the repeat's start (--world repeat)");
  std::vector<std::optional<double>> hours(a.hours.begin(), a.hours.end());
  if (hours.empty()) hours.push_back(std::nullopt);
  std::vector<cv::Mat> images;
  for (const auto& h : hours) {
    if (h) (phase == sim::Phase::Teach ? s.hour : s.repeat.hour) = *h;
    sim::Simulator sim(s, phase, cfg, a.seed);
    sim.step(0.05);  // settle the robot on its wheels
    images.push_back(sim.render(false).left_colour);
  }
  cv::Mat out;
  cv::hconcat(images, out);
  std::vector<uint8_t> bytes;
  if (!cv::imencode(".png", out, bytes)) throw InputError("sim view: cannot encode " + a.out);
  atomic_write(png.temp(), bytes);  // as every other output: flushed, errors named
  png.commit();
  std::printf("wrote %s\n", a.out.c_str());
  return 0;
}

int run_record(const RecordArgs& a) {
  // `random` is the generated world of the run's seed (see sim/generator.hpp).
  const sim::Scenario scenario =
      a.scenario == "random" ? sim::generate_scenario(a.seed) : sim::load_scenario(a.scenario);
  sim::SimConfig cfg = load_config_file<sim::SimConfig>(a.config);
  if (a.width > 0) cfg.width = a.width;
  if (a.height > 0) cfg.height = a.height;
  // Everything that can be checked is checked before the drive.
  validate_config(cfg, "simulator config");
  sim::Simulator::check_drive_bounds(scenario, cfg);
  // Recorded into a temporary run directory, moved into place when complete: a failed or killed
  // recording leaves the run that was there as it was (never a mix of old and new images).
  const std::vector<InputPath> inputs{scenario_input(a.scenario), {a.config, "input config"}};
  PendingOutput run_out(a.out, OutputKind::RunDirectory, "output run directory", inputs, a.force);
  std::optional<PendingOutput> bag_out;
  if (!a.bag.empty()) {
    bag_out.emplace(a.bag, OutputKind::BagFile, "output bag", inputs);
    const auto& run = run_out.path();
    const auto& bag = bag_out->path();
    if (std::mismatch(run.begin(), run.end(), bag.begin(), bag.end()).first == run.end())
      throw InputError("output bag " + a.bag + " lies inside the output run directory " + a.out +
                       "; write it elsewhere");
  }
  log().info("scenario {}: {} ({:.1f} m route)", scenario.name, scenario.description,
             scenario.route_length());
  log().info("simulator config:\n{}", to_yaml_string(cfg));
  ProgressBar bar("record " + scenario.name);
  const auto s = sim::record_teach_run(
      scenario, cfg, a.seed, run_out.temp(), !a.no_right,
      [&](double f, const std::string& st) { bar.update(f, st); }, a.depth,
      a.world == "repeat" ? sim::Phase::Repeat : sim::Phase::Teach);
  bar.finish();
#ifdef RETRACE_WITH_ROSBAG
  const int bag_frames = bag_out ? ros1::export_bag(run_out.temp(), bag_out->temp()) : 0;
#endif
  run_out.commit();
  if (bag_out) bag_out->commit();
#ifdef RETRACE_WITH_ROSBAG
  if (bag_out) std::printf("wrote %d frames as bag %s\n", bag_frames, a.bag.c_str());
#endif
  std::printf(
      "recorded %s into %s\n  frames %d, distance %.2f m, duration %.1f s, odometry drift %.2f %%, "
      "collisions %d, %s\n  %.2f simulated s per wall s\n",
      scenario.name.c_str(), a.out.c_str(), s.frames, s.distance_m, s.duration_s,
      s.odometry_drift_percent, s.collisions,
      s.reached_end ? "reached the end" : "DID NOT reach the end", s.sim_seconds_per_wall_second);
  return s.reached_end && s.collisions == 0 ? 0 : 1;
}

struct LoopArgs {
  std::string scenario, method = "ours", out, vocab, config, map_in, from, to;
  uint64_t seed = 1;
  int width = 0, height = 0;
  bool save_expanded = false, learn_unfinished = false;
  std::string experience_label, experience_when;
  bool force = false;
};

int run_loop(const LoopArgs& a) {
  // `random` is the generated world of the run's seed (see sim/generator.hpp).
  const sim::Scenario scenario =
      a.scenario == "random" ? sim::generate_scenario(a.seed) : sim::load_scenario(a.scenario);
  const auto vocab_path = a.vocab.empty() ? default_vocabulary() : std::filesystem::path(a.vocab);
  const Vocabulary voc = Vocabulary::load(vocab_path);
  LoopConfig cfg = load_config_file<LoopConfig>(a.config);
  if (a.width > 0) cfg.sim.width = a.width;
  if (a.height > 0) cfg.sim.height = a.height;
  // Everything that can be checked is checked before the teach drive.
  validate_config(cfg.sim, "simulator config");
  sim::Simulator::check_drive_bounds(scenario, cfg.sim);
  // A bad --map fails now, not after the teach.
  if (!a.map_in.empty()) {
    if (scenario.is_network() || !a.to.empty())
      RouteNetwork::load(a.map_in);
    else
      Map::load(a.map_in);
  }
  if (!a.from.empty() && a.to.empty()) throw InputError("--from needs --to (where to go)");
  sim::mission_start_pose(scenario, a.from);  // a bad --from fails now, not after the teach
  // The report, plot, path and maps go into a temporary folder, moved into place as a whole.
  std::optional<PendingOutput> out;
  if (!a.out.empty())
    out.emplace(a.out, OutputKind::Folder, "output folder",
                std::vector<InputPath>{scenario_input(a.scenario),
                                       {vocab_path, "input vocabulary"},
                                       {a.config, "input config"},
                                       {a.map_in, "input map"}},
                a.force);
  log().info("scenario {}: {} ({:.1f} m route), method {}, seed {}", scenario.name,
             scenario.description, scenario.route_length(), a.method, a.seed);
  log().info("config:\n{}", to_yaml_string(cfg));
  sim::ClosedLoopOptions opt;
  opt.method = a.method;
  opt.seed = a.seed;
  opt.sim = cfg.sim;
  opt.teach = cfg.teach;
  opt.repeat = cfg.repeat;
  if (out) opt.out = out->temp();
  opt.map_in = a.map_in;
  opt.save_expanded = a.save_expanded;
  opt.learn_unfinished = a.learn_unfinished;
  opt.experience_label = a.experience_label;
  opt.experience_when = a.experience_when;
  opt.from = a.from;
  opt.to = a.to;
  ProgressBar bar("sim " + scenario.name);
  opt.progress = [&](double f, const std::string& st) { bar.update(f, st); };
  const sim::ClosedLoopReport r = sim::run_closed_loop(scenario, voc, opt);
  bar.finish();
  if (out) out->commit();  // a failed repeat is a result: its report is written
  std::printf(
      "%s: %s / %s / seed %llu\n  end-point error %.3f m, path RMS %.3f m, %s, %d collisions, %.1f "
      "s\n"
      "  map %d keyframes (%d raw), %d localisations in %d frames, %d expanded frames, step %.1f "
      "ms median\n",
      r.success ? "SUCCESS" : "FAILURE", r.scenario.c_str(), r.method.c_str(),
      static_cast<unsigned long long>(r.seed), r.endpoint_error_m, r.path_rms_m, r.status.c_str(),
      r.collisions, r.duration_s, r.keyframes_clustered, r.keyframes_raw, r.localizations, r.frames,
      r.expanded_frames, r.step_ms_median);
  if (r.mission) {
    const auto& m = *r.mission;
    if (m.path.empty())
      std::printf("  mission to %s: %s\n", m.to.c_str(), r.message.c_str());
    else
      std::printf("  mission to %s: localised after %.1f s, path %s\n", m.to.c_str(),
                  m.located_after_s, m.path.c_str());
  }
  if (!a.out.empty())
    std::printf("  report %s/report.json, plot %s/plot.png\n", a.out.c_str(), a.out.c_str());
  return r.success ? 0 : 1;
}

}  // namespace

void register_sim(CLI::App& app) {
  auto* sim = app.add_subcommand(
      "sim", "Teach and repeat in a simulated world (closed loop), or record a teach drive");
  auto loop = std::make_shared<LoopArgs>();
  sim->add_option("scenario", loop->scenario, scenario_help());
  sim->add_option("--method", loop->method,
                  "ours, single-goal, no-clustering, bvtr (the BVTR baseline) or bvtr-planner "
                  "(BVTR's goals driven by our local planner)")
      ->check(CLI::IsMember(sim::closed_loop_methods()));
  sim->add_option("--seed", loop->seed, "Random seed (sensor noise, odometry errors)")
      ->check(seed_validator());
  sim->add_option("--out", loop->out, "Output folder: report.json, plot.png, map.rmap");
  sim->add_option("--vocab", loop->vocab, "Vocabulary file (default: data/vocab/default.rvoc)");
  sim->add_option("--config", loop->config, "YAML with optional sections sim, teach, repeat");
  sim->add_option("--map", loop->map_in,
                  "Repeat on this map (e.g. an expanded one) instead of the fresh teach");
  sim->add_option("--width", loop->width, "Image width (default 640)")
      ->check(int_range(16, sim::kMaxImageSide));
  sim->add_option("--height", loop->height, "Image height (default 480)")
      ->check(int_range(16, sim::kMaxImageSide));
  sim->add_option("--to", loop->to,
                  "A mission over the scenario's route network: go to this place (map info lists "
                  "them)");
  sim->add_option("--from", loop->from,
                  "Start the mission at this place (default: the scenario's)");
  sim->add_flag("--save-expanded", loop->save_expanded,
                "Write the expanded map to OUT/map-expanded.rmap (only a repeat that arrived "
                "adds its frames)");
  sim->add_flag("--learn-unfinished", loop->learn_unfinished,
                "With --save-expanded: keep the frames of a repeat that did not arrive too");
  sim->add_option("--experience", loop->experience_label,
                  "Label of this repeat's expanded frames in the map (default: scenario and seed)");
  sim->add_option("--when", loop->experience_when,
                  "When this repeat ran, as the map's experience list says (free text)");
  sim->add_flag("--force", loop->force, "Replace an existing non-empty output folder");
  commands().push_back({sim, [loop, sim] {
                          if (loop->scenario.empty()) {
                            std::fprintf(stderr, "%s", sim->help().c_str());
                            return 2;
                          }
                          return run_loop(*loop);
                        }});
  auto* rec =
      sim->add_subcommand("record", "Drive a scenario's teach route and write a run directory");
  auto args = std::make_shared<RecordArgs>();
  rec->add_option("scenario", args->scenario, scenario_help())->required();
  rec->add_option("--out", args->out, "Output run directory")->required();
  rec->add_option("--seed", args->seed, "Random seed (noise, odometry errors)")
      ->check(seed_validator());
  rec->add_option("--config", args->config, "Simulator config YAML (fields of SimConfig)");
  rec->add_option("--width", args->width, "Image width (default 640)")
      ->check(int_range(16, sim::kMaxImageSide));
  rec->add_option("--height", args->height, "Image height (default 480)")
      ->check(int_range(16, sim::kMaxImageSide));
  rec->add_flag("--no-right", args->no_right, "Do not render or store the right camera");
  rec->add_option("--world", args->world,
                  "teach (default) or repeat: drive the taught route through the world as the "
                  "repeat finds it (changes, start offset), for offline repeats and map studies")
      ->check(CLI::IsMember({"teach", "repeat"}));
  rec->add_flag("--depth", args->depth,
                "Also store the left camera's depth (depth/NNNNNN.png, 16-bit mm)");
  rec->add_flag("--force", args->force,
                "Replace an existing non-empty run directory (once the new one is complete)");
#ifdef RETRACE_WITH_ROSBAG
  rec->add_option("--bag", args->bag, "Also write the drive as a ROS 1 bag (ros/src/bag.hpp)");
#endif
  commands().push_back({rec, [args] { return run_record(*args); }});

  auto* view = sim->add_subcommand(
      "view",
      "Render what the robot's camera sees in a scenario's world (a PNG), at hours of the day");
  auto v = std::make_shared<ViewArgs>();
  view->add_option("scenario", v->scenario, scenario_help())->required();
  view->add_option("--out", v->out, "Output PNG")->required();
  view->add_option("--world", v->world, "repeat (default) or teach")
      ->check(CLI::IsMember({"teach", "repeat"}));
  view->add_option("--offset", v->offset,
                   "DX DY DYAW: from the start pose, in its frame (m, m, deg; the repeat world)")
      ->expected(3);
  view->add_option("--hours", v->hours,
                   "Times of day (0-24), one image each, side by side (the scenario's daylight)")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 24.0));
  view->add_option("--width", v->width, "Image width (default 640)")
      ->check(int_range(16, sim::kMaxImageSide));
  view->add_option("--height", v->height, "Image height (default 480)")
      ->check(int_range(16, sim::kMaxImageSide));
  view->add_option("--seed", v->seed, "The world of `random`")->check(seed_validator());
  commands().push_back({view, [v] { return run_view(*v); }});
}

}  // namespace retrace::cli
#endif  // RETRACE_WITH_SIM
