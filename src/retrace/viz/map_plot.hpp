#pragma once
// The top-down plot of a map (`retrace map plot`): the keyframe chain as the map itself composes
// it (relative transforms from the first keyframe, so the map's drift shows), loop edges dashed,
// expanded frames, start and end marks, a grid and a scale bar, and, when the teach run had
// ground truth, the keyframes' true path (aligned at the first keyframe) for comparison.
#include "retrace/map/map.hpp"
#include "retrace/network/route_network.hpp"
#include "retrace/viz/canvas.hpp"

#include <string>
#include <vector>

namespace retrace {

/// Robot positions of the keyframes in the first keyframe's robot frame, composing the chain.
std::vector<Vec2> chain_positions(const Map& map);

/// The keyframes' teach-time ground truth in the first keyframe's robot frame (so that it starts
/// where the chain does); empty unless every keyframe has ground truth.
std::vector<Vec2> ground_truth_positions(const Map& map);

TopDownCanvas plot_map(const Map& map, const std::string& title);

/// Robot positions of every route's keyframes in the first route's first keyframe frame: each
/// route placed through the first junction that links it to a route placed before it (relative
/// transforms only). A route linked to none is left out (empty).
std::vector<std::vector<Vec2>> network_positions(const RouteNetwork& net);

/// The routes in colours of their own, junctions dashed, places named; a single route is drawn as
/// plot_map draws a map.
TopDownCanvas plot_network(const RouteNetwork& net, const std::string& title);

}  // namespace retrace
