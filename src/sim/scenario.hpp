#pragma once
// Scenario description: the world, the teach route and the repeat-time changes.
// Built-in scenarios are YAML texts compiled in; user scenarios are YAML files of the same format
// (docs/scenarios.md).
#include "retrace/geometry/se3.hpp"
#include "sim/camera_model.hpp"
#include "sim/daylight.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace retrace::sim {

struct Wall {
  Vec2 a{0, 0}, b{1, 0};
  double thickness = 0.12;
  double height = 2.6;
  std::string style = "office";  ///< texture style: office, plain, concrete; or glass (a pane)
  int texture = -1;              ///< texture variant; -1 = unique per wall (from the seed)
};

struct Box {
  std::string name;
  Vec2 center{0, 0};
  double yaw = 0;             ///< radians
  Vec3 size{0.8, 0.5, 0.75};  ///< full extents in metres
  std::string style = "wood";
};

struct Pillar {
  std::string name;
  Vec2 center{0, 0};
  double radius = 0.2;
  double height = 2.6;
};

struct Poster {
  std::string name;
  Vec2 center{0, 0};  ///< on the wall surface
  double facing = 0;  ///< radians: direction the poster faces
  double width = 0.8, height = 0.6, z = 1.4;
  int seed = 0;  ///< picture; same seed = same picture (visual aliasing)
};

struct Light {
  Vec3 pos{0, 0, 2.4};
  double intensity = 0.5;
};

struct Mover {
  std::string name;
  Vec3 size{0.4, 0.4, 1.7};
  Vec2 from{0, 0}, to{1, 0};
  double speed = 0.4;  ///< m/s, back and forth
  double pause_s = 0;  ///< standing time at each end
  double phase_s = 0;  ///< time offset into the back-and-forth cycle
  /// Watches where it walks, as people do: stands still rather than step into the robot, and
  /// walks on once the robot is out of its way. `false`: a blind mover that walks into whatever
  /// stands in its path (the worst case).
  bool attentive = true;
};

struct MovedObject {
  std::string name;
  Vec2 center{0, 0};
  double yaw = 0;
};

/// What is different when the robot repeats the route.
struct RepeatChanges {
  Pose2 start_offset;           ///< applied to the teach start pose, in its frame
  double odometry_noise = 1.0;  ///< scale of the odometry noise model
  uint64_t seed = 1;
  std::vector<Box> obstacles;
  std::vector<MovedObject> moved;
  std::vector<std::string> removed;  ///< names of boxes, pillars or posters
  std::vector<std::string> swapped;  ///< posters whose picture changes
  std::vector<int> repainted;        ///< walls (indices into `walls`) with a new texture
  bool new_floor = false;            ///< the floor covering replaced (a new texture)
  double light_scale = 1.0;          ///< the scenario's lights (the ceiling's)
  double ambient_scale = 1.0;        ///< the ambient light and the camera's headlight (0: a night)
  /// The repeat's time of day (with `daylight:`; unset: the teach's hour).
  std::optional<double> hour;
  std::vector<int> lights_off;  ///< ceiling lights (indices into `lights`) switched off
  std::vector<Mover> movers;
  /// The camera covered (a lens cap, mud, a bag over it) from this many seconds into the repeat,
  /// for camera_covered_for_s (unset: to the end): every image is black but for the sensor's
  /// noise. Unset: never.
  std::optional<double> camera_covered_from_s, camera_covered_for_s;
  bool expect_blocked = false;  ///< the changes block the route wholly: a stop is the success
  /// A mission over the route network: start at place `from` (its taught pose, then
  /// start_offset; empty: the first route's start) and go to place `to`.
  std::string from, to;
};

/// A further route of a route network, taught after the first (teach.routes): the robot is put
/// at its first waypoint, facing the second, and driven along it.
struct TeachRoute {
  std::string name;
  std::vector<Vec2> waypoints;
  std::string start_place, end_place;  ///< names given to its first and last keyframe
};

struct Scenario {
  std::string name;
  std::string description;
  uint64_t seed = 1;
  std::string floor_style = "floor";
  std::vector<Wall> walls;
  std::vector<Box> boxes;
  std::vector<Pillar> pillars;
  std::vector<Poster> posters;
  std::vector<Light> lights;
  std::vector<Vec2> teach_route;  ///< waypoints, the first is the start
  double teach_speed = 0.3;
  /// The first route's name and places, and the routes taught after it (a route network).
  std::string route_name = "route-0";
  std::string start_place, end_place;
  std::vector<TeachRoute> more_routes;
  RepeatChanges repeat;
  CameraModelConfig camera;  ///< the robot's camera in both phases (`camera:`; ideal by default)
  /// `daylight:`: a sun whose light falls through the glass roof and casts shadows, and light
  /// from outside, both from the time of day (`daylight.hour` for the teach, `repeat.hour`).
  /// Unset hour: no sun, the light of worlds written before.
  std::optional<double> hour;
  Daylight daylight;
  double floor_reflectance = 0;  ///< a polished floor mirrors the world (0-1)
  bool is_network() const { return !more_routes.empty() || !repeat.to.empty(); }

  double route_length() const;
  /// Start pose: first waypoint, facing the second.
  Pose2 start_pose() const;
};

/// Names of the built-in scenarios.
std::vector<std::string> builtin_scenarios();

/// A built-in scenario by name, or a YAML scenario file. Throws InputError with context.
Scenario load_scenario(const std::string& name_or_path);

/// Parse a scenario from YAML text (`context` names it in errors).
Scenario parse_scenario(const std::string& yaml_text, const std::string& context);

}  // namespace retrace::sim
