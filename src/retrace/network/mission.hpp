#pragma once
// Missions over a route network: the shortest path by driven distance from where the robot is to
// where it is sent, and that path as one keyframe chain (a Map) that the repeat drives as it
// drives a single taught route.
//
// Chain edges are driven only in the direction they were taught: the camera faced forward, and
// a keyframe seen from behind matches nothing. Junction edges link two keyframes that saw the
// same place facing the same way, so either may follow the other.
#include "retrace/network/route_network.hpp"

#include <optional>
#include <string>
#include <vector>

namespace retrace {

struct MissionStep {
  NodeRef node;
  bool via_junction = false;  ///< reached from the step before over a junction edge
  /// This keyframe's camera in the step before's (the chain's or the junction's transform);
  /// identity for the first step.
  SE3 T_before_this = SE3::Identity();
};

struct MissionPath {
  std::vector<MissionStep> steps;  ///< from the start to the goal, both included
  double length_m = 0;             ///< driven distance along it (junction hops included)
  int junctions = 0;
  /// "office: kf 3 -> kf 40, junction, dock-branch: kf 0 -> kf 18 (dock-2)"
  std::string describe(const RouteNetwork& net) const;
};

struct MissionPlan {
  std::optional<MissionPath> path;
  std::string refusal;  ///< why there is no path (when `path` is empty)
};

struct MissionConfig {
  /// Added to a junction hop's length: among paths of about the same length, the one that stays
  /// on its route is taken (each hop is one more place where the robot must match another
  /// route's keyframes).
  double junction_cost_m = 0.5;
  /// A junction is crossed only towards a keyframe at most this far behind the one it leaves
  /// (along its view): further back, the robot would have to turn round (the reach radius of a
  /// goal, so that a hop between keyframes side by side is kept).
  double junction_max_back_m = 0.3;
};

/// Dijkstra over chain edges (taught direction) and junction edges (either way, never towards a
/// keyframe behind the robot).
MissionPlan plan_mission(const RouteNetwork& net, const NodeRef& from, const NodeRef& to,
                         const MissionConfig& cfg = {});

/// The path as one chain: copies of its keyframes in order (expanded frames included, loop edges
/// left out: they may point off the path), each `T_prev_this` the chain's or the junction's
/// transform. `origin[i]` is the network keyframe of the chain's i-th keyframe.
struct MissionMap {
  Map map;
  std::vector<NodeRef> origin;
  std::vector<size_t> expanded_before;  ///< expanded frames each keyframe came with
};
MissionMap linearize(const RouteNetwork& net, const MissionPath& path);

/// Frames the repeat attached to the mission map's keyframes go back to the network's keyframes
/// they were copied from (the transform is to the same keyframe camera). Returns how many.
size_t merge_expanded(RouteNetwork& net, const MissionMap& mission);

}  // namespace retrace
