#pragma once
// The missions `retrace bench --missions` runs on a taught route network: ordered pairs of its
// places, starts at random points along its taught routes, and starts where nothing was taught
// (or only the other way), each a `retrace sim SCENARIO --map MAP --from FROM --to TO`. Drawn
// from the scenario's geometry alone (no rendering), the same for the same seed.
#include "sim/scenario.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace retrace::sim {

struct MissionCase {
  /// pair: place to place; along: a start on a taught route to that route's end; off-map: a
  /// start never taught (it must end `lost` without driving).
  std::string kind;
  std::string from, to;  ///< `retrace sim --from` / `--to`
};

struct MissionCaseOptions {
  int pairs = 0;  ///< ordered place pairs: 0 = every one, else that many drawn at random
  int along_starts = 10;
  int off_map_starts = 4;
  double wall_clearance_m = 0.5;  ///< every start's centre at least this far from walls
  double along_offset_m = 0.25;   ///< along starts: up to this far to either side of the route
  double along_yaw_deg = 30;      ///< along starts: heading within this of the route's
  /// off-map starts: no taught route within this distance that runs within 120 deg of the
  /// start's heading (a route taught the other way past it is fine: it sees the other view).
  double off_map_distance_m = 2.0;
  uint64_t seed = 1;
};

/// The cases for `places` (the taught network's place names, as `map info` lists them) on the
/// world of `s`. Throws InputError when the world has no room for the starts asked for.
std::vector<MissionCase> mission_cases(const Scenario& s, const std::vector<std::string>& places,
                                       const MissionCaseOptions& opt);

/// The smallest distance from `p` to a wall, box or pillar of the world, over 16 directions
/// (capped at `cap`).
double clearance(const Scenario& s, const Vec2& p, double cap = 5);

/// Whether `p` facing `yaw` is off the taught routes of `s` in the sense of
/// MissionCaseOptions::off_map_distance_m.
bool off_the_routes(const Scenario& s, const Vec2& p, double yaw, double distance_m);

}  // namespace retrace::sim
