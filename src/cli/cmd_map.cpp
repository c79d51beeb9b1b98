// `retrace map info|plot`: inspect a saved map.
#include "cli/commands.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/io/canvas.hpp"
#include "retrace/map/map.hpp"

#include <filesystem>
#include <memory>

namespace retrace::cli {
namespace {

/// Robot positions of the keyframes in the first keyframe's robot frame, by composing the chain.
std::vector<Vec2> chain_positions(const Map& map) {
  std::vector<Vec2> out;
  const SE3 T_r_c = map.T_robot_camera();
  SE3 T_c0_ci = SE3::Identity();
  for (size_t i = 0; i < map.size(); ++i) {
    if (i > 0) T_c0_ci = T_c0_ci * map.keyframes()[i].T_prev_this;
    out.push_back((T_r_c * T_c0_ci * T_r_c.inverse()).translation().head<2>());
  }
  return out;
}

int run_info(const std::string& file) {
  const Map map = Map::load(file);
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
  std::printf("  route length     %.2f m\n", s.route_length_m);
  std::printf("  size on disk     %.1f KB (%.1f KB/m, %.1f KB/m without thumbnails)\n",
              bytes / 1024, bytes / 1024 / std::max(1e-6, s.route_length_m),
              (bytes - thumb_bytes) / 1024 / std::max(1e-6, s.route_length_m));
  std::printf("  camera           %dx%d fx=%.1f fy=%.1f cx=%.1f cy=%.1f\n", map.camera().width,
              map.camera().height, map.camera().fx, map.camera().fy, map.camera().cx,
              map.camera().cy);
  return 0;
}

int run_plot(const std::string& file, const std::string& out) {
  check_writable(out, "output plot");
  const Map map = Map::load(file);
  const auto pos = chain_positions(map);
  auto [lo, hi] = TopDownCanvas::bounds(pos, 1.0);
  TopDownCanvas c(lo, hi, 40);
  c.polyline(pos, cv::Scalar(200, 120, 0), 2);
  for (size_t i = 0; i < map.size(); ++i) {
    const auto& k = map.keyframes()[i];
    if (k.loop) c.line(pos[i], pos[map.position(k.loop->target)], cv::Scalar(0, 160, 0), 1);
    // Circle area grows with the number of keyframes merged into this representative.
    c.dot(pos[i], cv::Scalar(200, 120, 0), 2 + static_cast<int>(k.merged.size()), false);
    c.dot(pos[i], cv::Scalar(200, 120, 0), 2);
    for (size_t e = 0; e < k.expanded.size(); ++e) {
      const SE3 T_r_c = map.T_robot_camera();
      const Vec2 pe =
          pos[i] +
          (T_r_c * k.expanded[e].T_keyframe_frame * T_r_c.inverse()).translation().head<2>();
      c.dot(pe, cv::Scalar(0, 140, 255), 3, false);
    }
  }
  c.title(std::filesystem::path(file).filename().string() + ": " + std::to_string(map.size()) +
          " keyframes");
  c.legend("keyframe chain (circle: merged keyframes)", cv::Scalar(200, 120, 0));
  c.legend("loop edges", cv::Scalar(0, 160, 0));
  c.legend("expanded frames", cv::Scalar(0, 140, 255));
  c.save(out);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

}  // namespace

void register_map(CLI::App& app) {
  auto* m = app.add_subcommand("map", "Inspect a saved map");
  m->require_subcommand(1);
  auto file = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto* info = m->add_subcommand("info", "Keyframes, points, loops, route length, size on disk");
  info->add_option("map", *file, "Map file")->required()->check(CLI::ExistingFile);
  commands().push_back({info, [file] { return run_info(*file); }});
  auto* plot =
      m->add_subcommand("plot", "Top-down PNG of the keyframe graph, loop edges and cluster spans");
  plot->add_option("map", *file, "Map file")->required()->check(CLI::ExistingFile);
  plot->add_option("--out", *out, "Output PNG")->required();
  commands().push_back({plot, [file, out] { return run_plot(*file, *out); }});
}

}  // namespace retrace::cli
