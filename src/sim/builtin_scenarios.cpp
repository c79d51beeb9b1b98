#include "sim/builtin_scenarios.hpp"

namespace retrace::sim {
namespace {

// Office: a loop of 3 m wide corridors around an inner room; the route runs along three sides
// (straight sections and two left turns, 29 m).
const char* kOffice = R"(
name: office
description: Office floor, corridors around an inner room, 29 m route with two turns.
seed: 11
walls:
  - {a: [-2, -1.5], b: [12.5, -1.5]}
  - {a: [12.5, -1.5], b: [12.5, 9.5]}
  - {a: [12.5, 9.5], b: [-2, 9.5]}
  - {a: [-2, 9.5], b: [-2, -1.5]}
  - {a: [1.5, 1.5], b: [5, 1.5]}
  - {a: [6, 1.5], b: [9.5, 1.5]}
  - {a: [9.5, 1.5], b: [9.5, 6.5]}
  - {a: [9.5, 6.5], b: [1.5, 6.5]}
  - {a: [1.5, 6.5], b: [1.5, 1.5]}
boxes:
  - {name: desk1, center: [3, -1.1], size: [1.4, 0.7, 0.75]}
  - {name: cabinet1, center: [7.5, -1.25], size: [0.9, 0.45, 1.8], style: metal}
  - {name: shelf1, center: [12.25, 2.5], size: [0.45, 1.2, 1.9]}
  - {name: desk2, center: [12.1, 5.5], size: [0.7, 1.4, 0.75]}
  - {name: cabinet2, center: [8, 9.25], size: [1.0, 0.45, 1.8], style: metal}
  - {name: desk3, center: [4, 9.1], size: [1.4, 0.7, 0.75]}
  - {name: crate1, center: [-1.5, -1.0], size: [0.5, 0.5, 1.0], style: metal}
  - {name: crate2, center: [9.8, 5.6], size: [0.5, 0.7, 1.0]}
pillars:
  - {name: pillar1, center: [6.5, 1.2], radius: 0.18}
  - {name: pillar2, center: [12.2, -1.2], radius: 0.2}
  - {name: pillar3, center: [3.5, 6.85], radius: 0.18}
posters:
  - {name: poster1, center: [1, -1.5], facing_deg: 90, seed: 1}
  - {name: poster2, center: [5, -1.5], facing_deg: 90, seed: 2}
  - {name: poster3, center: [9.8, -1.5], facing_deg: 90, seed: 3}
  - {name: poster4, center: [3, 1.5], facing_deg: -90, seed: 4}
  - {name: poster5, center: [8, 1.5], facing_deg: -90, seed: 5}
  - {name: poster6, center: [12.5, 1], facing_deg: 180, seed: 6}
  - {name: poster7, center: [12.5, 4], facing_deg: 180, seed: 7}
  - {name: poster8, center: [12.5, 7.5], facing_deg: 180, seed: 8}
  - {name: poster9, center: [9.5, 2.8], facing_deg: 0, seed: 9}
  - {name: poster10, center: [10, 9.5], facing_deg: -90, seed: 10}
  - {name: poster11, center: [6, 9.5], facing_deg: -90, seed: 11}
  - {name: poster12, center: [2, 9.5], facing_deg: -90, seed: 12}
  - {name: poster13, center: [8, 6.5], facing_deg: 90, seed: 13}
  - {name: poster14, center: [5, 6.5], facing_deg: 90, seed: 14}
  - {name: poster15, center: [-2, 8], facing_deg: 0, seed: 15}
  - {name: poster16, center: [-2, 0], facing_deg: 0, seed: 16}
lights:
  - {pos: [0, 0, 2.4]}
  - {pos: [5, 0, 2.4]}
  - {pos: [10, 0, 2.4]}
  - {pos: [11, 4, 2.4]}
  - {pos: [11, 8, 2.4]}
  - {pos: [6, 8, 2.4]}
  - {pos: [1, 8, 2.4]}
teach:
  route: [[0, 0], [11, 0], [11, 8], [1, 8]]
  speed: 0.3
repeat:
  start_offset: [0.0, 0.15, 5]
  seed: 1
)";

const char* kOfficeObstacle = R"(
extends: office
name: office-obstacle
description: Office with a box on the taught route half-way, in the second corridor.
repeat:
  obstacles:
    - {name: obstacle, at_route: 0.5, size: [0.6, 0.6, 0.9], style: crate}
)";

const char* kOfficeChanged = R"(
extends: office
name: office-changed
description: Office days later; dimmer light, posters changed or gone, furniture moved, a person walking.
repeat:
  light_scale: 0.65
  swapped: [poster2, poster6, poster10, poster13]
  removed: [poster4, poster11, cabinet1]
  moved:
    - {name: desk3, center: [5.2, 9.1]}
    - {name: crate2, center: [9.8, 4.6]}
  movers:
    - {name: person, size: [0.4, 0.4, 1.7], from: [3, 9.05], to: [9, 9.05], speed: 0.4}
)";

// The office refurbished: new paint and floor covering everywhere, the light halved, and in the
// second corridor and part of the third new posters and furniture gone. A fresh map localises
// clearly less here (about 90 % of frames, with gaps in the second corridor), which is what
// map expansion is for: repeated on the map expanded by a first repeat, every frame localises.
const char* kOfficeRefurbished = R"(
extends: office
name: office-refurbished
description: Office refurbished; walls repainted, new floor, light halved, posters and furniture replaced in two corridors.
repeat:
  light_scale: 0.5
  new_floor: true
  repainted: [0, 1, 2, 3, 4, 5, 6, 7, 8]
  swapped: [poster6, poster7, poster8, poster9, poster10, poster13]
  removed: [shelf1, desk2, cabinet2]
)";

// Corridor: long, strongly curved, texture-poor; identical doors and two alternating poster
// pictures make places look alike.
const char* kCorridor = R"(
name: corridor
description: Texture-poor, strongly curved corridor, 38 m, repeated doors and posters.
seed: 23
corridor:
  start: [0, 0, 0]
  width: 2.6
  style: plain
  segments:
    - {straight: 4}
    - {arc_deg: 90, radius: 4}
    - {straight: 4}
    - {arc_deg: -120, radius: 4.5}
    - {straight: 4}
    - {arc_deg: 75, radius: 4}
    - {straight: 5}
  door_every: 5
  poster_every: 7
  poster_variants: 2
  light_every: 4
teach:
  speed: 0.3
repeat:
  start_offset: [0.0, 0.1, 4]
  seed: 1
)";

const char* kCorridorObstacle = R"(
extends: corridor
name: corridor-obstacle
description: The corridor with a box on the taught route half-way, inside the long right turn.
repeat:
  obstacles:
    - {name: obstacle, at_route: 0.5, size: [0.5, 0.5, 0.9], style: crate}
)";

// A short straight run for tests: quick to teach and repeat.
const char* kHallway = R"(
name: hallway
description: Short straight hallway (8 m) with posters, for tests and quick trials.
seed: 5
walls:
  - {a: [-1.5, -1.5], b: [10, -1.5]}
  - {a: [10, -1.5], b: [10, 1.5]}
  - {a: [10, 1.5], b: [-1.5, 1.5]}
  - {a: [-1.5, 1.5], b: [-1.5, -1.5]}
boxes:
  - {name: desk1, center: [4, -1.1], size: [1.2, 0.6, 0.75]}
posters:
  - {name: poster1, center: [2, 1.5], facing_deg: -90, seed: 21}
  - {name: poster2, center: [6, -1.5], facing_deg: 90, seed: 22}
  - {name: poster3, center: [10, 0], facing_deg: 180, seed: 23}
lights:
  - {pos: [1, 0, 2.4]}
  - {pos: [6, 0, 2.4]}
teach:
  route: [[0, 0], [8, 0]]
repeat:
  start_offset: [0.0, 0.1, 3]
)";

// Detours: the first corridor (y in [-1.5, 1.5], route along y = 0) with new boxes on the route.
const char* kOfficeDetour = R"(
extends: office
name: office-detour
description: Office with a wide box across the first corridor, leaving about 1 m on one side.
repeat:
  obstacles:
    - {name: wide_box, center: [4.9, -0.47], size: [1.0, 1.94, 0.9], style: crate}
)";

const char* kOfficeSlalom = R"(
extends: office
name: office-slalom
description: Office with two wide boxes on alternate sides of the first corridor.
repeat:
  obstacles:
    - {name: box_left, center: [5.0, -0.57], size: [0.8, 1.74, 0.9], style: crate}
    - {name: box_right, center: [8.5, 0.57], size: [0.8, 1.74, 0.9], style: crate}
)";

const char* kOfficeBlocked = R"(
extends: office
name: office-blocked
description: Office with the first corridor blocked wall to wall; the repeat must stop, blocked.
repeat:
  obstacles:
    - {name: barrier, center: [4.2, 0], size: [0.4, 2.94, 1.0], style: crate}
  expect: blocked
)";

// People: a narrow corridor (1.9 m) where one person keeps crossing from wall to wall, standing
// a moment at each side, and another walks along it towards the robot and back.
const char* kCorridorPeople = R"(
name: corridor-people
description: Narrow corridor (1.9 m) with a person pacing across it and one walking along it.
seed: 29
corridor:
  start: [0, 0, 0]
  width: 1.9
  style: office
  segments:
    - {straight: 8}
    - {arc_deg: 60, radius: 3}
    - {straight: 5}
  door_every: 4
  poster_every: 3
  poster_variants: 6
  light_every: 3
teach:
  speed: 0.3
repeat:
  start_offset: [0.0, 0.1, 3]
  movers:
    - {name: crossing, size: [0.4, 0.4, 1.7], from: [4, -0.7], to: [4, 0.7], speed: 0.6, pause_s: 6}
    - {name: walker, size: [0.4, 0.4, 1.7], from: [7.5, 0.45], to: [3.0, 0.45], speed: 0.35, pause_s: 4, phase_s: 6}
)";

// The office as a route network: the main route round the inner room; a branch that leaves it in
// the first corridor and goes through the door into the room; and a route that leaves the room,
// joins the first corridor and runs along the main route up the second. Five places.
const char* kOfficeNetwork = R"(
extends: office
name: office-network
description: Office taught as three routes (main loop, a branch into the inner room, a route out of it onto the main one) with five named places.
posters:
  - {name: room-poster1, center: [5.5, 6.5], facing_deg: -90, seed: 21}
  - {name: room-poster2, center: [1.5, 4.5], facing_deg: 0, seed: 22}
  - {name: room-poster3, center: [9.5, 4.5], facing_deg: 180, seed: 23}
  - {name: room-poster4, center: [3.5, 1.5], facing_deg: 90, seed: 24}
  - {name: room-poster5, center: [7.5, 1.5], facing_deg: 90, seed: 25}
lights:
  - {pos: [5.5, 4, 2.4]}
teach:
  name: main
  places: {start: lobby, end: north}
  routes:
    - {name: into-room, route: [[3, 0], [5.5, 0], [5.5, 4.2]], places: {end: room}}
    - {name: out-of-room, route: [[5.5, 4.2], [5.5, 0], [11, 0], [11, 5]], places: {start: room-door, end: east}}
repeat:
  to: room
)";

// A mover that does not yield: a cart pushed without looking down the middle of the office's
// second corridor (x = 11, 3 m wide), towards the robot as it comes round the first corner. The
// robot must pull aside, let it pass and go on (backing away round the corner ends in a wall).
const char* kOfficeCart = R"(
extends: office
name: office-cart
description: Office with a cart pushed blind down the middle of the second corridor at the robot.
repeat:
  movers:
    # It stands at the far end until about 36 s into the repeat (phase_s), then comes.
    - {name: cart, size: [0.8, 0.6, 1.0], from: [11, 8.3], to: [11, 0.8], speed: 0.5, pause_s: 60, phase_s: 113.6, attentive: false}
)";

// Laps: a small office loop driven twice, the second lap 0.3 m beside the first; the repeat must
// drive both laps in order (route progress never jumps to the later pass).
const char* kOfficeLaps = R"(
name: office-laps
description: Small office loop (10 x 7 m) driven twice; the second lap 0.3 m beside the first.
seed: 31
walls:
  - {a: [-1.5, -1.4], b: [8.5, -1.4]}
  - {a: [8.5, -1.4], b: [8.5, 5.6]}
  - {a: [8.5, 5.6], b: [-1.5, 5.6]}
  - {a: [-1.5, 5.6], b: [-1.5, -1.4]}
  - {a: [1.1, 1.2], b: [5.9, 1.2]}
  - {a: [5.9, 1.2], b: [5.9, 3.0]}
  - {a: [5.9, 3.0], b: [1.1, 3.0]}
  - {a: [1.1, 3.0], b: [1.1, 1.2]}
boxes:
  - {name: desk1, center: [3.5, -1.05], size: [1.2, 0.6, 0.75]}
  - {name: cabinet1, center: [8.15, 2.0], size: [0.6, 1.0, 1.8], style: metal}
  - {name: shelf1, center: [3.0, 5.3], size: [1.4, 0.5, 1.9]}
posters:
  - {name: poster1, center: [1.5, -1.4], facing_deg: 90, seed: 41}
  - {name: poster2, center: [6.0, -1.4], facing_deg: 90, seed: 42}
  - {name: poster3, center: [8.5, 0.5], facing_deg: 180, seed: 43}
  - {name: poster4, center: [8.5, 4.0], facing_deg: 180, seed: 44}
  - {name: poster5, center: [6.0, 5.6], facing_deg: -90, seed: 45}
  - {name: poster6, center: [0.5, 5.6], facing_deg: -90, seed: 46}
  - {name: poster7, center: [-1.5, 3.5], facing_deg: 0, seed: 47}
  - {name: poster8, center: [-1.5, 0.5], facing_deg: 0, seed: 48}
  - {name: poster9, center: [3.5, 1.2], facing_deg: -90, seed: 49}
  - {name: poster10, center: [3.5, 3.0], facing_deg: 90, seed: 50}
lights:
  - {pos: [0, 0, 2.4]}
  - {pos: [4, 0, 2.4]}
  - {pos: [7.2, 2, 2.4]}
  - {pos: [4, 4.3, 2.4]}
  - {pos: [-0.2, 2, 2.4]}
teach:
  route: [[0, -0.1], [7.2, -0.1], [7.2, 4.3], [-0.2, 4.3], [-0.2, 0.2], [7.0, 0.2], [7.0, 4.0],
          [0.1, 4.0], [0.1, 1.5]]
  speed: 0.3
repeat:
  start_offset: [0.0, 0.1, 3]
)";

}  // namespace

const std::vector<std::pair<std::string, std::string>>& builtin_scenario_texts() {
  static const std::vector<std::pair<std::string, std::string>> texts{
      {"office", kOffice},
      {"office-obstacle", kOfficeObstacle},
      {"office-changed", kOfficeChanged},
      {"office-refurbished", kOfficeRefurbished},
      {"corridor", kCorridor},
      {"corridor-obstacle", kCorridorObstacle},
      {"hallway", kHallway},
      {"office-detour", kOfficeDetour},
      {"office-slalom", kOfficeSlalom},
      {"office-blocked", kOfficeBlocked},
      {"corridor-people", kCorridorPeople},
      {"office-cart", kOfficeCart},
      {"office-laps", kOfficeLaps},
      {"office-network", kOfficeNetwork}};
  return texts;
}

}  // namespace retrace::sim
