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
#include "retrace/network/junctions.hpp"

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
  std::string into, route_name, start_place, end_place;  ///< a route network
  bool no_cluster = false;
};

/// The new route added to the network it is taught into (or to a network of its own when only
/// places are named), with its junctions to the routes before it; printed as it goes.
RouteNetwork into_network(const TeachArgs& a, Map map, const Vocabulary& voc) {
  RouteNetwork net = a.into.empty() ? RouteNetwork() : RouteNetwork::load(a.into);
  const std::string name =
      a.route_name.empty() ? "route-" + std::to_string(net.routes().size()) : a.route_name;
  std::vector<Junction> junctions;
  const uint32_t r = add_taught_route(net, name, std::move(map), voc, &junctions);
  for (const Junction& j : junctions) {
    std::printf("junction %s <-> %s (%.2f m apart, %d inliers)\n", net.describe(j.a).c_str(),
                net.describe(j.b).c_str(), j.T_a_b.translation().norm(), j.inliers);
  }
  if (r > 0 && junctions.empty())
    log().warn(
        "route {} meets no route of {}: no mission can reach it or leave it (start a teach "
        "where the robot sees a taught route, facing along it)",
        name, a.into);
  if (!a.start_place.empty()) net.add_place(a.start_place, net.route_start(r));
  if (!a.end_place.empty()) net.add_place(a.end_place, net.route_end(r));
  return net;
}

int run_teach(const TeachArgs& a) {
  const auto vocab_path = a.vocab.empty() ? default_vocabulary() : std::filesystem::path(a.vocab);
  // Before the teach, not after it. Taught into a map without --out, the map is replaced (as a
  // whole, once the new route is in it).
  if (a.out.empty() && a.into.empty()) throw InputError("teach needs --out FILE (or --into MAP)");
  const std::string out_path = a.out.empty() ? a.into : a.out;
  std::vector<InputPath> inputs{{a.run_dir, "input run directory"},
                                {vocab_path, "input vocabulary"},
                                {a.config, "input config"}};
  if (!a.out.empty()) inputs.push_back({a.into, "input map"});
  if (!a.into.empty()) {  // a bad map, or names it has already, fail now
    const RouteNetwork net = RouteNetwork::load(a.into);
    if (net.find_route(a.route_name))
      throw InputError(a.into + " has a route named " + a.route_name);
    for (const std::string& p : {a.start_place, a.end_place})
      if (!p.empty() && net.place(p)) throw InputError(a.into + " has a place named " + p);
  }
  PendingOutput out(out_path, OutputKind::MapFile, "output map", inputs);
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
  const auto s = map.stats();
  const bool network = !a.into.empty() || !a.start_place.empty() || !a.end_place.empty();
  if (network)
    into_network(a, map, voc).save(out.temp());
  else
    map.save(out.temp());
  out.commit();
  const auto& ts = rep.stats;
  const auto& cr = rep.clustering;
  if (cr.keyframes_before > 0)
    std::printf("clustering: %zu -> %zu keyframes, %zu -> %zu points\n", cr.keyframes_before,
                cr.keyframes_after, cr.points_before, cr.points_after);
  std::printf(
      "map %s: %zu keyframes (%d raw), %zu points, %zu loop edges, %.1f m route, %.1f s\n"
      "  frames %d, skipped %d (%d NaN odometry, %d unreadable images); clustering kept %.0f %% "
      "of the keyframes\n",
      out_path.c_str(), s.keyframes, ts.keyframes_raw, s.points, s.loops, s.route_length_m,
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
  teach->add_option("--out", a->out, "Output map file (with --into: default the map taught into)");
  teach->add_option("--into", a->into,
                    "Add the route to this map (a route network): junctions link it where it "
                    "starts on, meets or runs along a taught route");
  teach->add_option("--name", a->route_name, "The new route's name (default route-N)");
  teach->add_option("--start-place", a->start_place, "Name the route's first keyframe a place");
  teach->add_option("--end-place", a->end_place, "Name the route's last keyframe a place");
  teach->add_option("--vocab", a->vocab, "Vocabulary file (default: data/vocab/default.rvoc)");
  teach->add_option("--config", a->config, "Teach config YAML (fields of TeachConfig)");
  teach->add_flag("--no-cluster", a->no_cluster, "Skip keyframe clustering (ablation)");
  commands().push_back({teach, [a] { return run_teach(*a); }});
}

}  // namespace retrace::cli
