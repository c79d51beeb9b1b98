#pragma once
// The top-down plot of a map (`retrace map plot`): the keyframe chain as the map itself composes
// it (relative transforms from the first keyframe, so the map's drift shows), loop edges dashed,
// expanded frames, start and end marks, a grid and a scale bar, and, when the teach run had
// ground truth, the keyframes' true path (aligned at the first keyframe) for comparison.
#include "retrace/map/map.hpp"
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

}  // namespace retrace
