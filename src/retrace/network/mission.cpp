#include "retrace/network/mission.hpp"

#include <fmt/format.h>

#include <limits>
#include <map>
#include <queue>

namespace retrace {
namespace {

struct Edge {
  NodeRef to;
  double cost = 0;
  bool junction = false;
  SE3 T_from_to = SE3::Identity();
};

/// Outgoing edges of every keyframe: the next one along its route, and the junctions at it.
std::map<NodeRef, std::vector<Edge>> edges_of(const RouteNetwork& net, const MissionConfig& cfg) {
  std::map<NodeRef, std::vector<Edge>> out;
  for (uint32_t r = 0; r < net.routes().size(); ++r) {
    const auto& kfs = net.route(r).map.keyframes();
    for (size_t i = 0; i + 1 < kfs.size(); ++i)
      out[{r, kfs[i].id}].push_back({{r, kfs[i + 1].id},
                                     kfs[i + 1].T_prev_this.translation().norm(),
                                     false,
                                     kfs[i + 1].T_prev_this});
  }
  // A hop whose keyframe lies behind the one it leaves (along the camera's view) would have the
  // robot turn back: taught routes are driven facing forwards, so such a hop is no edge.
  const auto forwards = [&](const SE3& T_from_to) {
    return T_from_to.translation().z() >= -cfg.junction_max_back_m;
  };
  for (const Junction& j : net.junctions()) {
    const double cost = j.T_a_b.translation().norm() + cfg.junction_cost_m;
    if (forwards(j.T_a_b)) out[j.a].push_back({j.b, cost, true, j.T_a_b});
    if (forwards(j.T_a_b.inverse())) out[j.b].push_back({j.a, cost, true, j.T_a_b.inverse()});
  }
  return out;
}

}  // namespace

MissionPlan plan_mission(const RouteNetwork& net, const NodeRef& from, const NodeRef& to,
                         const MissionConfig& cfg) {
  MissionPlan plan;
  if (!net.contains(from)) {
    plan.refusal = "the start is not a keyframe of the map";
    return plan;
  }
  if (!net.contains(to)) {
    plan.refusal = "the goal is not a keyframe of the map";
    return plan;
  }
  const auto edges = edges_of(net, cfg);
  struct Reached {
    double cost = std::numeric_limits<double>::infinity();
    std::optional<NodeRef> before;
    bool via_junction = false;
    SE3 T_before_this = SE3::Identity();
  };
  std::map<NodeRef, Reached> best;
  using Item = std::pair<double, NodeRef>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  best[from].cost = 0;
  open.push({0.0, from});
  while (!open.empty()) {
    const auto [cost, node] = open.top();
    open.pop();
    if (cost > best[node].cost) continue;
    if (node == to) break;
    const auto it = edges.find(node);
    if (it == edges.end()) continue;
    for (const Edge& e : it->second) {
      Reached& r = best[e.to];
      if (cost + e.cost < r.cost) {
        r = Reached{cost + e.cost, node, e.junction, e.T_from_to};
        open.push({r.cost, e.to});
      }
    }
  }
  if (!std::isfinite(best[to].cost)) {
    plan.refusal = fmt::format(
        "{} cannot be reached from {}: routes are driven only in the direction they were "
        "taught, and no junction leads there (teach a route to it from here)",
        net.describe(to), net.describe(from));
    return plan;
  }
  MissionPath path;
  for (std::optional<NodeRef> n = to; n; n = best[*n].before)
    path.steps.push_back({*n, best[*n].via_junction, best[*n].T_before_this});
  std::reverse(path.steps.begin(), path.steps.end());
  for (size_t i = 1; i < path.steps.size(); ++i) {
    if (path.steps[i].via_junction) ++path.junctions;
  }
  path.length_m = best[to].cost - path.junctions * cfg.junction_cost_m;
  plan.path = std::move(path);
  return plan;
}

std::string MissionPath::describe(const RouteNetwork& net) const {
  if (steps.empty()) return "empty";
  std::string s;
  size_t leg_start = 0;
  auto leg = [&](size_t first, size_t last) {
    const NodeRef& a = steps[first].node;
    const NodeRef& b = steps[last].node;
    s += fmt::format("{}{}: kf {}", s.empty() ? "" : ", junction, ", net.route(a.route).name,
                     a.keyframe.value);
    if (last != first) s += fmt::format(" -> kf {}", b.keyframe.value);
    for (const Place& p : net.places())
      if (p.at == b) s += " (" + p.name + ")";
  };
  for (size_t i = 1; i < steps.size(); ++i)
    if (steps[i].via_junction) leg(leg_start, i - 1), leg_start = i;
  leg(leg_start, steps.size() - 1);
  return s + fmt::format(" ({:.1f} m)", length_m);
}

MissionMap linearize(const RouteNetwork& net, const MissionPath& path) {
  if (path.steps.empty()) throw std::invalid_argument("linearize: an empty path");
  const Map& first = net.route(path.steps.front().node.route).map;
  MissionMap out{Map(first.camera(), first.T_robot_camera()), {}, {}};
  out.map.vocabulary_checksum = first.vocabulary_checksum;
  out.map.descriptors = first.descriptors;
  out.map.clustered = first.clustered;
  for (const MissionStep& step : path.steps) {
    Keyframe k = net.keyframe(step.node);
    k.loop.reset();
    k.T_prev_this = step.T_before_this;  // identity for the first: the chain starts there
    out.expanded_before.push_back(k.expanded.size());
    out.map.add(std::move(k));
    out.origin.push_back(step.node);
  }
  out.map.raw_keyframes = out.map.size();
  return out;
}

size_t merge_expanded(RouteNetwork& net, const MissionMap& mission) {
  size_t n = 0;
  const auto& kfs = mission.map.keyframes();
  for (size_t i = 0; i < kfs.size() && i < mission.origin.size(); ++i) {
    Map& m = net.route(mission.origin[i].route).map;
    for (size_t e = mission.expanded_before[i]; e < kfs[i].expanded.size(); ++e, ++n)
      m.attach_expanded(mission.origin[i].keyframe, kfs[i].expanded[e].T_keyframe_frame,
                        kfs[i].expanded[e].features);
  }
  return n;
}

}  // namespace retrace
