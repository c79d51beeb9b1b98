// `retrace teach RUN_DIR --out MAP`: build a topo-metric map from a recorded run.
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "cli/progress.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/log.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/teach/teacher.hpp"

#include <chrono>
#include <filesystem>
#include <memory>

namespace retrace::cli {
namespace {

struct TeachArgs {
  std::string run_dir, out, vocab, config;
  bool no_cluster = false;
};

int run_teach(const TeachArgs& a) {
  check_writable(a.out, "output map");  // before the teach, not after it
  const RunDir run(a.run_dir);
  if (!run.has_right() && !run.has_depth())
    throw InputError("teach: run directory " + a.run_dir +
                     " has neither right images nor depth (3D points needed)");
  const auto vocab_path = a.vocab.empty() ? default_vocabulary() : std::filesystem::path(a.vocab);
  const Vocabulary voc = Vocabulary::load(vocab_path);
  TeachConfig cfg = load_config_file<TeachConfig>(a.config);
  if (a.no_cluster) cfg.cluster = false;
  log().info("vocabulary {} ({} words)", vocab_path.string(), voc.size());
  log().info("teach config:\n{}", to_yaml_string(cfg));
  Teacher teacher(voc, run.calibration().stereo, run.calibration().T_robot_camera, cfg);
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("teach");
  const auto& frames = run.frames();
  for (size_t i = 0; i < frames.size(); ++i) {
    TeachFrame f;
    f.odom = frames[i].odom;
    f.time_s = frames[i].time_s;
    f.ground_truth = frames[i].ground_truth;
    const bool last = i + 1 == frames.size();
    if (last || teacher.wants_keyframe(f.odom)) {
      try {
        f.left = run.left(static_cast<int>(i));
        if (run.has_right())
          f.right = run.right(static_cast<int>(i));
        else
          f.depth = run.depth(static_cast<int>(i));
      } catch (const InputError& e) {
        log().warn("{}", e.what());  // the teacher counts and skips the frame
      }
    }
    if (last)
      teacher.add_final_frame(f);
    else
      teacher.add_frame(f);
    if (i % 10 == 0 || i + 1 == frames.size())
      bar.update(static_cast<double>(i + 1) / frames.size(),
                 std::to_string(teacher.stats().keyframes_raw) + " keyframes");
  }
  bar.finish();
  const Map map = teacher.finish();
  map.save(a.out);
  const auto s = map.stats();
  const auto& ts = teacher.stats();
  const auto& cr = teacher.cluster_report();
  if (cr.keyframes_before > 0)
    std::printf("clustering: %zu -> %zu keyframes, %zu -> %zu points\n", cr.keyframes_before,
                cr.keyframes_after, cr.points_before, cr.points_after);
  std::printf(
      "map %s: %zu keyframes (%d raw), %zu points, %zu loop edges, %.1f m route, %.1f s\n"
      "  frames %d, skipped %d; clustering kept %.0f %% of the keyframes\n",
      a.out.c_str(), s.keyframes, ts.keyframes_raw, s.points, s.loops, s.route_length_m,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), ts.frames,
      ts.rejected_frames, 100.0 * s.keyframes / std::max(1, ts.keyframes_raw));
  return 0;
}

}  // namespace

void register_teach(CLI::App& app) {
  auto* teach =
      app.add_subcommand("teach", "Build a topo-metric keyframe map from a recorded run directory");
  auto a = std::make_shared<TeachArgs>();
  teach->add_option("run_dir", a->run_dir, "Run directory (docs/run-directory.md)")->required();
  teach->add_option("--out", a->out, "Output map file")->required();
  teach->add_option("--vocab", a->vocab, "Vocabulary file (default: data/vocab/default.rvoc)");
  teach->add_option("--config", a->config, "Teach config YAML (fields of TeachConfig)");
  teach->add_flag("--no-cluster", a->no_cluster, "Skip keyframe clustering (ablation)");
  commands().push_back({teach, [a] { return run_teach(*a); }});
}

}  // namespace retrace::cli
