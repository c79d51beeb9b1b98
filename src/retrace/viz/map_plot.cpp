#include "retrace/viz/map_plot.hpp"

namespace retrace {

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

std::vector<Vec2> ground_truth_positions(const Map& map) {
  std::vector<Vec2> out;
  if (map.empty()) return out;
  for (const auto& k : map.keyframes())
    if (!k.teach_ground_truth) return {};
  const SE3 T_0_w = map.keyframes().front().teach_ground_truth->to_se3().inverse();
  for (const auto& k : map.keyframes())
    out.push_back((T_0_w * k.teach_ground_truth->to_se3()).translation().head<2>());
  return out;
}

TopDownCanvas plot_map(const Map& map, const std::string& title) {
  namespace pc = plot_colour;
  const auto pos = chain_positions(map);
  const auto truth = ground_truth_positions(map);
  std::vector<Vec2> all = pos;
  all.insert(all.end(), truth.begin(), truth.end());
  const auto [lo, hi] = TopDownCanvas::bounds(all, 1.0);
  const double span = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  TopDownCanvas c(lo, hi, std::clamp(900.0 / std::max(span, 1.0), 5.0, 80.0));
  c.grid_and_scale_bar();
  if (!truth.empty()) c.polyline(truth, pc::kGroundTruth, 1);
  c.polyline(pos, pc::kChain, 2);
  const SE3 T_r_c = map.T_robot_camera();
  for (size_t i = 0; i < map.size(); ++i) {
    const auto& k = map.keyframes()[i];
    // Circle area grows with the number of keyframes merged into this representative.
    c.dot(pos[i], pc::kChain, 2 + static_cast<int>(k.merged.size()), false);
    c.dot(pos[i], pc::kChain, 2);
    for (const auto& e : k.expanded) {
      const Vec2 pe =
          pos[i] + (T_r_c * e.T_keyframe_frame * T_r_c.inverse()).translation().head<2>();
      c.dot(pe, cv::Scalar(0, 140, 255), 3, false);
    }
  }
  // Loop edges above the chain, dashed, with a ring at the keyframe they close onto.
  for (size_t i = 0; i < map.size(); ++i) {
    const auto& k = map.keyframes()[i];
    if (!k.loop || !map.contains(k.loop->target)) continue;
    const Vec2 target = pos[map.position(k.loop->target)];
    c.dashed_line(pos[i], target, pc::kLoop, 2);
    c.dot(target, pc::kLoop, 5, false);
  }
  if (!pos.empty()) c.start_end(pos.front(), pos.back());
  c.title(title + ": " + std::to_string(map.size()) + " keyframes, " +
          std::to_string(map.stats().loops) + " loop edges");
  c.legend("keyframe chain (circle size: merged)", pc::kChain);
  c.legend("loop edges (dashed)", pc::kLoop);
  c.legend("expanded frames", cv::Scalar(0, 140, 255));
  if (!truth.empty()) c.legend("ground truth of the keyframes", pc::kGroundTruth);
  return c;
}

std::vector<std::vector<Vec2>> network_positions(const RouteNetwork& net) {
  const size_t n = net.routes().size();
  // T_0_c of each keyframe camera (in route 0's first camera), route by route as they are placed.
  std::vector<std::vector<SE3>> cams(n);
  auto place = [&](uint32_t r, size_t at, const SE3& T_0_at) {
    const Map& m = net.route(r).map;
    cams[r].assign(m.size(), SE3::Identity());
    cams[r][at] = T_0_at;
    for (size_t i = at + 1; i < m.size(); ++i)
      cams[r][i] = cams[r][i - 1] * m.keyframes()[i].T_prev_this;
    for (size_t i = at; i-- > 0;)
      cams[r][i] = cams[r][i + 1] * m.keyframes()[i + 1].T_prev_this.inverse();
  };
  if (n > 0) place(0, 0, SE3::Identity());
  for (bool grew = true; grew;) {
    grew = false;
    for (const Junction& j : net.junctions()) {
      const bool a = !cams[j.a.route].empty(), b = !cams[j.b.route].empty();
      if (a == b) continue;
      const Map& ma = net.route(j.a.route).map;
      const Map& mb = net.route(j.b.route).map;
      if (a)
        place(j.b.route, mb.position(j.b.keyframe),
              cams[j.a.route][ma.position(j.a.keyframe)] * j.T_a_b);
      else
        place(j.a.route, ma.position(j.a.keyframe),
              cams[j.b.route][mb.position(j.b.keyframe)] * j.T_a_b.inverse());
      grew = true;
    }
  }
  std::vector<std::vector<Vec2>> out(n);
  for (size_t r = 0; r < n; ++r) {
    const SE3 T_r_c = net.route(static_cast<uint32_t>(r)).map.T_robot_camera();
    for (const SE3& T : cams[r])
      out[r].push_back((T_r_c * T * T_r_c.inverse()).translation().head<2>());
  }
  return out;
}

TopDownCanvas plot_network(const RouteNetwork& net, const std::string& title) {
  if (net.routes().size() == 1 && net.junctions().empty() && net.places().empty())
    return plot_map(net.route(0).map, title);
  const auto pos = network_positions(net);
  std::vector<Vec2> all;
  for (const auto& p : pos) all.insert(all.end(), p.begin(), p.end());
  const auto [lo, hi] = TopDownCanvas::bounds(all, 1.0);
  const double span = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  TopDownCanvas c(lo, hi, std::clamp(900.0 / std::max(span, 1.0), 5.0, 80.0));
  c.grid_and_scale_bar();
  const cv::Scalar colours[] = {{200, 120, 0}, {0, 150, 0},   {0, 100, 230},
                                {160, 0, 160}, {0, 170, 170}, {120, 60, 0}};
  for (size_t r = 0; r < pos.size(); ++r) {
    if (pos[r].empty()) continue;
    const cv::Scalar col = colours[r % std::size(colours)];
    c.polyline(pos[r], col, 2);
    for (const Vec2& p : pos[r]) c.dot(p, col, 2);
    c.dot(pos[r].front(), col, 5, false);
    c.legend("route " + net.routes()[r].name + " (ring: its start)", col);
  }
  auto at = [&](const NodeRef& n) -> std::optional<Vec2> {
    if (pos[n.route].empty()) return std::nullopt;
    return pos[n.route][net.route(n.route).map.position(n.keyframe)];
  };
  for (const Junction& j : net.junctions()) {
    const auto a = at(j.a), b = at(j.b);
    if (a && b)
      c.dashed_line(*a, *b, plot_colour::kLoop, 2), c.dot(*a, plot_colour::kLoop, 5, false);
  }
  for (const Place& p : net.places())
    if (const auto q = at(p.at)) {
      c.dot(*q, cv::Scalar(0, 0, 0), 4);
      c.text(*q + Vec2(0.15, 0.15), p.name, cv::Scalar(0, 0, 0));
    }
  c.legend("junctions (dashed, ring)", plot_colour::kLoop);
  c.legend("places", cv::Scalar(0, 0, 0));
  c.title(title + ": " + std::to_string(net.routes().size()) + " routes, " +
          std::to_string(net.junctions().size()) + " junctions, " +
          std::to_string(net.places().size()) + " places");
  return c;
}

}  // namespace retrace
