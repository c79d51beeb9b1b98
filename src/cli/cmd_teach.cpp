// `retrace teach RUN_DIR --out MAP`: build a topo-metric map from a recorded run.
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "cli/progress.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/config/yaml.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/io/run_teach.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

namespace retrace::cli {
namespace {

void print_edge_report(const EdgeCheckReport& e) {
  if (e.checked == 0) return;
  std::printf("odometry edges checked by vision: %d; %d agree, %d disagree, %d unverified",
              e.checked, e.agree, e.disagree, e.unverified);
  if (!e.errors_m.empty())
    std::printf("; median odometry-vs-vision difference %.3f m, %.2f deg",
                stats::median(e.errors_m), stats::median(e.errors_deg));
  std::printf("\n");
  for (const auto& d : e.disagreements)
    std::printf(
        "  edge to raw keyframe %zu (%.2f m): odometry and vision differ by %.2f m, %.1f "
        "deg\n",
        d.keyframe, d.length_m, d.error_m, d.error_deg);
}

struct TeachArgs {
  std::string run_dir, out, vocab, config;
  bool no_cluster = false;
};

int run_teach(const TeachArgs& a) {
  const auto vocab_path = a.vocab.empty() ? default_vocabulary() : std::filesystem::path(a.vocab);
  // Before the teach, not after it.
  PendingOutput out(a.out, OutputKind::File, "output map",
                    {{a.run_dir, "input run directory"},
                     {vocab_path, "input vocabulary"},
                     {a.config, "input config"}});
  const RunDir run(a.run_dir);
  const Vocabulary voc = Vocabulary::load(vocab_path);
  TeachConfig cfg = load_config_file<TeachConfig>(a.config);
  if (a.no_cluster) cfg.cluster = false;
  log().info("vocabulary {} ({} words)", vocab_path.string(), voc.size());
  log().info("teach config:\n{}", to_yaml_string(cfg));
  const auto t0 = std::chrono::steady_clock::now();
  ProgressBar bar("teach");
  RunTeachReport rep;
  const Map map =
      teach_run(run, voc, cfg, rep, [&](double f, const std::string& s) { bar.update(f, s); });
  bar.finish();
  map.save(out.temp());
  out.commit();
  const auto s = map.stats();
  const auto& ts = rep.stats;
  const auto& cr = rep.clustering;
  if (cr.keyframes_before > 0)
    std::printf("clustering: %zu -> %zu keyframes, %zu -> %zu points\n", cr.keyframes_before,
                cr.keyframes_after, cr.points_before, cr.points_after);
  std::printf(
      "map %s: %zu keyframes (%d raw), %zu points, %zu loop edges, %.1f m route, %.1f s\n"
      "  frames %d, skipped %d (%d NaN odometry, %d unreadable images); clustering kept %.0f %% "
      "of the keyframes\n",
      a.out.c_str(), s.keyframes, ts.keyframes_raw, s.points, s.loops, s.route_length_m,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), ts.frames,
      ts.rejected_frames, rep.non_finite_odometry, rep.unreadable_images,
      100.0 * s.keyframes / std::max(1, ts.keyframes_raw));
  print_edge_report(rep.edges);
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
