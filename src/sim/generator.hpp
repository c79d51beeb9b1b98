#pragma once
// Random worlds for the repeat benchmark: `retrace sim random --seed N` and `retrace bench
// --random N`. A seed picks a layout (office loop, warehouse aisles or a curved corridor) with
// random sizes, textures and furniture, a 20-80 m teach route (sometimes driving part of it a
// second time), and random repeat-time changes: boxes on the route leaving a narrow gap or
// blocking it wall to wall, people crossing or walking along, furniture moved, dimmed light, a
// start offset up to 0.5 m / 15 deg. The same seed always gives the same world.
#include "sim/scenario.hpp"

#include <cstdint>
#include <string>

namespace retrace::sim {

/// The generated world for `seed`.
Scenario generate_scenario(uint64_t seed);

/// A generated route network for `seed` (`random-network:SEED`): an office loop with a cross
/// corridor taught as three routes linked by junctions, five places, half of them aliased (two
/// poster pictures only). No repeat-time changes: missions and starts are what it is for.
Scenario generate_network_scenario(uint64_t seed);

/// Free distance from `p` along direction `dir` (unit) to the nearest wall, box or pillar of the
/// world (repeat-time obstacles included when `with_obstacles`), capped at `max_range`.
double free_distance(const Scenario& s, const Vec2& p, const Vec2& dir, double max_range = 20,
                     bool with_obstacles = false);

}  // namespace retrace::sim
