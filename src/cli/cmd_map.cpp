// `retrace map info|plot`: inspect a saved map.
#include "cli/commands.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/map/map.hpp"
#include "retrace/network/route_network.hpp"
#include "retrace/viz/map_plot.hpp"

#include <filesystem>
#include <memory>

namespace retrace::cli {
namespace {

/// Routes, junctions and places of a network of several routes.
void print_network(const RouteNetwork& net) {
  std::printf("  routes           %zu\n", net.routes().size());
  for (const Route& r : net.routes()) {
    const auto s = r.map.stats();
    std::printf("    %-14s %zu keyframes, %.2f m, %zu expanded frames\n", r.name.c_str(),
                s.keyframes, s.route_length_m, s.expanded_frames);
  }
  std::printf("  junctions        %zu\n", net.junctions().size());
  for (const Junction& j : net.junctions())
    std::printf("    %s <-> %s (%.2f m apart, %d inliers)\n", net.describe(j.a).c_str(),
                net.describe(j.b).c_str(), j.T_a_b.translation().norm(), j.inliers);
  std::printf("  places           %zu\n", net.places().size());
  for (const Place& p : net.places())
    std::printf("    %-14s %s\n", p.name.c_str(), net.describe(p.at).c_str());
}

/// The repeats whose expanded frames the map keeps: frames kept, matches they gave, keyframes.
void print_experiences(const Map& map) {
  const auto line = [&](uint32_t id, const std::string& name) {
    size_t frames = 0, uses = 0, places = 0;
    for (const auto& k : map.keyframes()) {
      bool here = false;
      for (const auto& e : k.expanded)
        if (e.experience == id) ++frames, uses += e.uses, here = true;
      places += here;
    }
    if (frames)
      std::printf("    %s: %zu frames at %zu keyframes, %zu matches\n", name.c_str(), frames,
                  places, uses);
  };
  if (map.experiences().empty()) return;
  std::printf("  experiences      %zu\n", map.experiences().size());
  for (const Experience& x : map.experiences())
    line(x.id, std::to_string(x.id) + " " + x.label + (x.when.empty() ? "" : " (" + x.when + ")"));
  line(kUnlabelledExperience, "unlabelled");
}

int run_info(const std::string& file) {
  const RouteNetwork net = RouteNetwork::load(file);
  if (net.routes().size() > 1 || !net.places().empty()) {
    std::printf("route network %s\n", file.c_str());
    print_network(net);
    std::printf("  size on disk     %.1f KB\n",
                static_cast<double>(std::filesystem::file_size(file)) / 1024);
    return 0;
  }
  const Map& map = net.route(0).map;
  const auto s = map.stats();
  const double bytes = static_cast<double>(std::filesystem::file_size(file));
  size_t thumb_bytes = 0;
  for (const auto& k : map.keyframes()) thumb_bytes += k.thumbnail.total();
  std::printf("map %s\n", file.c_str());
  std::printf(
      "  keyframes        %zu%s\n", s.keyframes,
      map.clustered ? (" (clustered from " + std::to_string(map.raw_keyframes) + ")").c_str() : "");
  std::printf("  points           %zu (%.0f per keyframe)\n", s.points,
              s.points / std::max<double>(1, s.keyframes));
  std::printf("  loop edges       %zu\n", s.loops);
  std::printf("  expanded frames  %zu\n", s.expanded_frames);
  print_experiences(map);
  std::printf("  route length     %.2f m\n", s.route_length_m);
  std::printf("  size on disk     %.1f KB (%.1f KB/m, %.1f KB/m without thumbnails)\n",
              bytes / 1024, bytes / 1024 / std::max(1e-6, s.route_length_m),
              (bytes - thumb_bytes) / 1024 / std::max(1e-6, s.route_length_m));
  std::printf("  descriptors      %s\n", map.descriptors.text().c_str());
  std::printf("  camera           %dx%d fx=%.1f fy=%.1f cx=%.1f cy=%.1f\n", map.camera().width,
              map.camera().height, map.camera().fx, map.camera().fy, map.camera().cx,
              map.camera().cy);
  return 0;
}

int run_plot(const std::string& file, const std::string& out) {
  PendingOutput png(out, OutputKind::ImageFile, "output plot", {{file, "input map"}});
  const RouteNetwork net = RouteNetwork::load(file);
  plot_network(net, std::filesystem::path(file).filename().string()).save(png.temp());
  png.commit();
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

}  // namespace

void register_map(CLI::App& app) {
  auto* m = app.add_subcommand("map", "Inspect a saved map");
  m->require_subcommand(1);
  auto file = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto* info = m->add_subcommand("info",
                                 "Keyframes, points, loops, route length, size on disk; a "
                                 "network's routes, junctions and places");
  info->add_option("map", *file, "Map file")->required()->check(CLI::ExistingFile);
  commands().push_back({info, [file] { return run_info(*file); }});
  auto* plot = m->add_subcommand(
      "plot",
      "Top-down PNG of the keyframe graph, loop edges, cluster spans and ground truth (a network: "
      "its routes, junctions and places)");
  plot->add_option("map", *file, "Map file")->required()->check(CLI::ExistingFile);
  plot->add_option("--out", *out, "Output PNG")->required();
  commands().push_back({plot, [file, out] { return run_plot(*file, *out); }});
}

}  // namespace retrace::cli
