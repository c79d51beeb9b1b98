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

}  // namespace retrace
