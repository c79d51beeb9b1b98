#include "sim/scenario.hpp"
#include "retrace/config/yaml.hpp"

#include "sim/generator.hpp"

#include "retrace/common/config.hpp"
#include "retrace/common/input_file.hpp"
#include "sim/builtin_scenarios.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace retrace::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct Ctx {
  std::string where;
  [[noreturn]] void fail(const std::string& what) const { throw InputError(where + ": " + what); }
};

/// A value of the wrong type: the key, what it must be and the line, completed with the file by
/// parse_scenario_in (the readers below do not carry it).
struct BadField : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string shown(const YAML::Node& n) {
  if (n.IsScalar()) {
    const std::string& v = n.Scalar();
    return "'" + (v.size() > 40 ? v.substr(0, 37) + "..." : v) + "'";
  }
  return n.IsSequence() ? "a list" : n.IsMap() ? "a map" : "nothing";
}

template <class T>
T as(const YAML::Node& n, const std::string& key) {
  try {
    return n.as<T>();
  } catch (const YAML::Exception& e) {
    throw BadField((e.mark.is_null() ? "" : "line " + std::to_string(e.mark.line + 1) + ": ") +
                   "'" + key + "' must be " + expected_type<T>() + ", not " + shown(n));
  }
}

Vec2 vec2(const YAML::Node& n, const Ctx& c, const char* key) {
  if (!n || !n.IsSequence() || n.size() != 2) c.fail(std::string("'") + key + "' must be [x, y]");
  return {as<double>(n[0], key), as<double>(n[1], key)};
}
Vec3 vec3(const YAML::Node& n, const Ctx& c, const char* key) {
  if (!n || !n.IsSequence() || n.size() != 3)
    c.fail(std::string("'") + key + "' must be [a, b, c]");
  return {as<double>(n[0], key), as<double>(n[1], key), as<double>(n[2], key)};
}
template <class T>
T get(const YAML::Node& n, const char* key, T def) {
  return n[key] ? as<T>(n[key], key) : def;
}

Vec2 point_along(const std::vector<Vec2>& route, double fraction) {
  double total = 0;
  for (size_t i = 1; i < route.size(); ++i) total += (route[i] - route[i - 1]).norm();
  double want = std::clamp(fraction, 0.0, 1.0) * total;
  for (size_t i = 1; i < route.size(); ++i) {
    const double seg = (route[i] - route[i - 1]).norm();
    if (want <= seg && seg > 0) return route[i - 1] + (route[i] - route[i - 1]) * (want / seg);
    want -= seg;
  }
  return route.empty() ? Vec2::Zero() : route.back();
}

Box parse_box(const YAML::Node& n, const Ctx& c, const std::string& default_name,
              const std::vector<Vec2>* route = nullptr) {
  Box b;
  b.name = get<std::string>(n, "name", default_name);
  if (n["at_route"] && route && route->size() >= 2)
    b.center = point_along(*route, as<double>(n["at_route"], "at_route"));
  else
    b.center = vec2(n["center"], c, "center");
  b.yaw = get<double>(n, "yaw_deg", 0) * kDeg;
  if (n["size"]) b.size = vec3(n["size"], c, "size");
  b.style = get<std::string>(n, "style", b.style);
  if ((b.size.array() <= 0).any()) c.fail("box '" + b.name + "' needs a positive size");
  return b;
}

Mover parse_mover(const YAML::Node& n, const Ctx& c, int i) {
  Mover m;
  m.name = get<std::string>(n, "name", "mover" + std::to_string(i));
  if (n["size"]) m.size = vec3(n["size"], c, "size");
  m.from = vec2(n["from"], c, "from");
  m.to = vec2(n["to"], c, "to");
  m.speed = get<double>(n, "speed", m.speed);
  m.pause_s = get<double>(n, "pause_s", m.pause_s);
  m.phase_s = get<double>(n, "phase_s", m.phase_s);
  m.attentive = get<bool>(n, "attentive", m.attentive);
  if (!(m.speed > 0 && m.speed < 5)) c.fail("mover '" + m.name + "' needs a speed in (0, 5) m/s");
  if (!(m.pause_s >= 0)) c.fail("mover '" + m.name + "' needs pause_s >= 0");
  return m;
}

/// Walls, route, doors, posters and lights along a centreline of straight and arc segments.
/// A corridor whose centreline comes back closer to itself than its width plus both walls
/// crosses itself: its walls would stand across its own route, and the teach drive would push
/// against them until its time runs out. Points closer along the line than three widths are
/// the same stretch of corridor (a tight turn), not a crossing.
void check_corridor_apart(const std::vector<Pose2>& line, double width, const Ctx& c) {
  const double need = width + 0.24, cell = need;
  std::vector<double> along(line.size(), 0.0);
  for (size_t i = 1; i < line.size(); ++i)
    along[i] = along[i - 1] + std::hypot(line[i].x - line[i - 1].x, line[i].y - line[i - 1].y);
  std::map<std::pair<long, long>, std::vector<size_t>> grid;
  for (size_t i = 0; i < line.size(); ++i) {
    const long cx = std::lround(std::floor(line[i].x / cell)),
               cy = std::lround(std::floor(line[i].y / cell));
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy) {
        const auto it = grid.find({cx + dx, cy + dy});
        if (it == grid.end()) continue;
        for (size_t j : it->second)
          if (along[i] - along[j] > 3 * width &&
              std::hypot(line[i].x - line[j].x, line[i].y - line[j].y) < need)
            c.fail(fmt::format(
                "the corridor runs into itself near ({:.1f}, {:.1f}): at {:.0f} m and {:.0f} m "
                "along it, its centreline is less than its width plus walls ({:.2f} m) apart",
                line[i].x, line[i].y, along[j], along[i], need));
      }
    grid[{cx, cy}].push_back(i);
  }
}

void generate_corridor(const YAML::Node& n, Scenario& s, const Ctx& c) {
  Vec3 start = n["start"] ? vec3(n["start"], c, "start") : Vec3(0, 0, 0);
  const double width = get<double>(n, "width", 2.4);
  const std::string style = get<std::string>(n, "style", "plain");
  const double door_every = get<double>(n, "door_every", 0);
  const double poster_every = get<double>(n, "poster_every", 0);
  const double light_every = get<double>(n, "light_every", 4);
  const int poster_seeds = get<int>(n, "poster_variants", 2);
  if (!n["segments"] || !n["segments"].IsSequence()) c.fail("corridor needs 'segments'");
  // Sample the centreline every `step` metres.
  const double step = 0.5;
  std::vector<Pose2> line{{start.x(), start.y(), start.z() * kDeg}};
  for (const auto& seg : n["segments"]) {
    double len = 0, curvature = 0;
    if (seg["straight"]) {
      len = as<double>(seg["straight"], "straight");
    } else if (seg["arc_deg"]) {
      const double r = get<double>(seg, "radius", 4.0);
      const double ang = as<double>(seg["arc_deg"], "arc_deg") * kDeg;
      if (r < width) c.fail("corridor arc radius must exceed the width");
      len = std::abs(ang) * r;
      curvature = (ang > 0 ? 1.0 : -1.0) / r;
    } else {
      c.fail("corridor segment needs 'straight' or 'arc_deg'");
    }
    const int k = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int i = 0; i < k; ++i) {
      Pose2 p = line.back();
      const double ds = len / k;
      const double mid = p.yaw + 0.5 * curvature * ds;
      line.push_back({p.x + ds * std::cos(mid), p.y + ds * std::sin(mid), p.yaw + curvature * ds});
    }
  }
  check_corridor_apart(line, width, c);
  // Walls: one box per centreline step and side, slightly overlapping to stay closed.
  const double h = width / 2;
  auto side_point = [&](const Pose2& p, double off) {
    return Vec2(p.x - off * std::sin(p.yaw), p.y + off * std::cos(p.yaw));
  };
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    for (double side : {1.0, -1.0}) {
      Wall w;
      Vec2 a = side_point(line[i], side * (h + 0.06)),
           b = side_point(line[i + 1], side * (h + 0.06));
      Vec2 d = (b - a).normalized() * 0.04;
      w.a = a - d;
      w.b = b + d;
      w.style = style;
      w.texture = 0;  // one shared texture: texture-poor and repetitive on purpose
      s.walls.push_back(w);
    }
  }
  // End caps.
  for (size_t idx : {size_t{0}, line.size() - 1}) {
    const Pose2& p = line[idx];
    const double back = idx == 0 ? -1.0 : 1.0;
    Pose2 q{p.x + back * 0.8 * std::cos(p.yaw), p.y + back * 0.8 * std::sin(p.yaw), p.yaw};
    Wall w;
    w.a = side_point(q, h + 0.12);
    w.b = side_point(q, -h - 0.12);
    w.style = style;
    w.texture = 0;
    s.walls.push_back(w);
    for (double side : {1.0, -1.0}) {
      Wall e;
      e.a = side_point(p, side * (h + 0.06));
      e.b = side_point(q, side * (h + 0.06));
      e.style = style;
      e.texture = 0;
      s.walls.push_back(e);
    }
  }
  // Route and furniture along it.
  double dist = 0;
  int door = 0, poster = 0, light = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    if (i > 0) dist += std::hypot(line[i].x - line[i - 1].x, line[i].y - line[i - 1].y);
    if (i % 2 == 0 || i + 1 == line.size()) s.teach_route.emplace_back(line[i].x, line[i].y);
    const Pose2& p = line[i];
    if (door_every > 0 && dist >= (door + 1) * door_every && i + 2 < line.size()) {
      ++door;
      const double side = door % 2 ? 1.0 : -1.0;
      Box frame;  // identical door panels: the corridor's visual aliasing
      frame.name = "door" + std::to_string(door);
      frame.center = side_point(p, side * (h + 0.02));
      frame.yaw = p.yaw;
      frame.size = Vec3(0.9, 0.05, 2.1);
      frame.style = "door";
      s.boxes.push_back(frame);
    }
    if (poster_every > 0 && dist >= (poster + 0.5) * poster_every && i + 2 < line.size()) {
      ++poster;
      const double side = poster % 2 ? -1.0 : 1.0;
      Poster ps;
      ps.name = "poster" + std::to_string(poster);
      ps.center = side_point(p, side * h);
      ps.facing = p.yaw - side * M_PI / 2;
      ps.seed = 100 + poster % std::max(1, poster_seeds);
      s.posters.push_back(ps);
    }
    if (light_every > 0 && dist >= light * light_every) {
      ++light;
      s.lights.push_back({Vec3(p.x, p.y, 2.4), 0.35});
    }
  }
}

void parse_into(const YAML::Node& root, Scenario& s, const Ctx& c) {
  if (!root.IsMap()) c.fail("a scenario must be a YAML map");
  static const std::vector<std::string> known{
      "name",     "description",      "extends", "seed",     "floor", "walls",  "boxes",
      "pillars",  "posters",          "lights",  "corridor", "teach", "repeat", "camera",
      "daylight", "floor_reflectance"};
  for (const auto& kv : root) {
    const auto key = as<std::string>(kv.first, "key");
    if (std::find(known.begin(), known.end(), key) == known.end())
      c.fail("unknown key '" + key + "'");
  }
  s.name = get<std::string>(root, "name", s.name);
  s.description = get<std::string>(root, "description", s.description);
  s.seed = get<uint64_t>(root, "seed", s.seed);
  s.floor_style = get<std::string>(root, "floor", s.floor_style);
  for (const auto& w : root["walls"]) {
    Wall wall;
    wall.a = vec2(w["a"], c, "a");
    wall.b = vec2(w["b"], c, "b");
    wall.thickness = get<double>(w, "thickness", wall.thickness);
    wall.height = get<double>(w, "height", wall.height);
    wall.style = get<std::string>(w, "style", wall.style);
    wall.texture = get<int>(w, "texture", wall.texture);
    if ((wall.a - wall.b).norm() < 1e-3) c.fail("a wall needs two distinct end points");
    s.walls.push_back(wall);
  }
  for (const auto& b : root["boxes"])
    s.boxes.push_back(parse_box(b, c, "box" + std::to_string(s.boxes.size())));
  for (const auto& p : root["pillars"]) {
    Pillar pl;
    pl.name = get<std::string>(p, "name", "pillar" + std::to_string(s.pillars.size()));
    pl.center = vec2(p["center"], c, "center");
    pl.radius = get<double>(p, "radius", pl.radius);
    pl.height = get<double>(p, "height", pl.height);
    s.pillars.push_back(pl);
  }
  for (const auto& p : root["posters"]) {
    Poster ps;
    ps.name = get<std::string>(p, "name", "poster" + std::to_string(s.posters.size()));
    ps.center = vec2(p["center"], c, "center");
    ps.facing = get<double>(p, "facing_deg", 0) * kDeg;
    ps.width = get<double>(p, "width", ps.width);
    ps.height = get<double>(p, "height", ps.height);
    ps.z = get<double>(p, "z", ps.z);
    ps.seed = get<int>(p, "seed", static_cast<int>(s.posters.size()) + 1);
    s.posters.push_back(ps);
  }
  for (const auto& l : root["lights"]) {
    Light light;
    light.pos = vec3(l["pos"], c, "pos");
    light.intensity = get<double>(l, "intensity", light.intensity);
    s.lights.push_back(light);
  }
  if (root["corridor"]) generate_corridor(root["corridor"], s, c);
  s.floor_reflectance = get<double>(root, "floor_reflectance", s.floor_reflectance);
  if (const YAML::Node d = root["daylight"]) {
    if (!d.IsMap()) c.fail("daylight must be a map (hour: 12, ...)");
    if (d["hour"]) s.hour = as<double>(d["hour"], "daylight.hour");
    s.daylight.sun = get<double>(d, "sun", s.daylight.sun);
    s.daylight.sky = get<double>(d, "sky", s.daylight.sky);
    s.daylight.max_elevation_deg =
        get<double>(d, "max_elevation_deg", s.daylight.max_elevation_deg);
  }
  if (const YAML::Node cam = root["camera"]) {
    if (!cam.IsMap()) c.fail("camera must be a map (model: realistic, ...)");
    CameraModelConfig& m = s.camera;
    m.model = get<std::string>(cam, "model", m.model);
    m.exposure_target = get<double>(cam, "exposure_target", m.exposure_target);
    m.exposure_lag_s = get<double>(cam, "exposure_lag_s", m.exposure_lag_s);
    m.reference_exposure_ms = get<double>(cam, "reference_exposure_ms", m.reference_exposure_ms);
    m.max_exposure_ms = get<double>(cam, "max_exposure_ms", m.max_exposure_ms);
    m.min_exposure_ms = get<double>(cam, "min_exposure_ms", m.min_exposure_ms);
    m.max_gain = get<double>(cam, "max_gain", m.max_gain);
    m.full_well_e = get<double>(cam, "full_well_e", m.full_well_e);
    m.read_noise_e = get<double>(cam, "read_noise_e", m.read_noise_e);
    m.vignetting = get<double>(cam, "vignetting", m.vignetting);
    m.motion_blur = get<bool>(cam, "motion_blur", m.motion_blur);
  }
  if (const auto t = root["teach"]) {
    if (t["route"]) {
      s.teach_route.clear();
      for (const auto& p : t["route"]) s.teach_route.push_back(vec2(p, c, "route"));
    }
    s.teach_speed = get<double>(t, "speed", s.teach_speed);
    s.route_name = get<std::string>(t, "name", s.route_name);
    if (const auto pl = t["places"]) {
      s.start_place = get<std::string>(pl, "start", s.start_place);
      s.end_place = get<std::string>(pl, "end", s.end_place);
    }
    for (const auto& rt : t["routes"]) {
      TeachRoute tr;
      tr.name = get<std::string>(rt, "name", "route-" + std::to_string(s.more_routes.size() + 1));
      for (const auto& p : rt["route"]) tr.waypoints.push_back(vec2(p, c, "route"));
      if (const auto pl = rt["places"]) {
        tr.start_place = get<std::string>(pl, "start", "");
        tr.end_place = get<std::string>(pl, "end", "");
      }
      s.more_routes.push_back(std::move(tr));
    }
  }
  if (const auto r = root["repeat"]) {
    auto& rc = s.repeat;
    if (r["start_offset"]) {
      Vec3 o = vec3(r["start_offset"], c, "start_offset");
      rc.start_offset = {o.x(), o.y(), o.z() * kDeg};
    }
    rc.odometry_noise = get<double>(r, "odometry_noise", rc.odometry_noise);
    rc.seed = get<uint64_t>(r, "seed", rc.seed);
    rc.from = get<std::string>(r, "from", rc.from);
    rc.to = get<std::string>(r, "to", rc.to);
    for (const auto& b : r["obstacles"])
      rc.obstacles.push_back(
          parse_box(b, c, "obstacle" + std::to_string(rc.obstacles.size()), &s.teach_route));
    for (const auto& m : r["moved"]) {
      MovedObject mo;
      mo.name = get<std::string>(m, "name", "");
      mo.center = vec2(m["center"], c, "center");
      mo.yaw = get<double>(m, "yaw_deg", 0) * kDeg;
      rc.moved.push_back(mo);
    }
    for (const auto& n : r["removed"]) rc.removed.push_back(as<std::string>(n, "repeat.removed"));
    for (const auto& n : r["swapped"]) rc.swapped.push_back(as<std::string>(n, "repeat.swapped"));
    for (const auto& n : r["repainted"]) rc.repainted.push_back(as<int>(n, "repeat.repainted"));
    rc.new_floor = get<bool>(r, "new_floor", rc.new_floor);
    rc.light_scale = get<double>(r, "light_scale", rc.light_scale);
    rc.ambient_scale = get<double>(r, "ambient_scale", rc.ambient_scale);
    if (r["hour"]) rc.hour = as<double>(r["hour"], "repeat.hour");
    for (const auto& n : r["lights_off"]) rc.lights_off.push_back(as<int>(n, "repeat.lights_off"));
    if (r["camera_covered_for_s"])
      rc.camera_covered_for_s =
          as<double>(r["camera_covered_for_s"], "repeat.camera_covered_for_s");
    if (r["camera_covered_from_s"])
      rc.camera_covered_from_s =
          as<double>(r["camera_covered_from_s"], "repeat.camera_covered_from_s");
    for (const auto& m : r["movers"])
      rc.movers.push_back(parse_mover(m, c, static_cast<int>(rc.movers.size())));
    if (r["expect"]) {
      const auto e = as<std::string>(r["expect"], "repeat.expect");
      if (e != "arrive" && e != "blocked") c.fail("repeat.expect must be 'arrive' or 'blocked'");
      rc.expect_blocked = e == "blocked";
    }
  }
}

// ---- Validation: the YAML's keys at every level, then every element of the parsed scenario. ----

/// Keys a map may hold, and the schema of the maps nested under some of them.
struct KeySchema {
  std::vector<std::string> keys;
  std::map<std::string, const KeySchema*> maps;   ///< key -> schema of the map it holds
  std::map<std::string, const KeySchema*> lists;  ///< key -> schema of each map in its list
};

void check_keys(const YAML::Node& n, const KeySchema& schema, const std::string& where,
                const Ctx& c) {
  if (!n || n.IsNull()) return;
  if (!n.IsMap()) c.fail("'" + where + "' must be a map");
  for (const auto& kv : n) {
    if (!kv.first.IsScalar())
      c.fail("keys must be plain names" + (where.empty() ? "" : " in '" + where + "'"));
    const auto key = as<std::string>(kv.first, "key");
    const std::string at = where.empty() ? key : where + "." + key;
    if (std::find(schema.keys.begin(), schema.keys.end(), key) == schema.keys.end()) {
      const std::string hint = closest_key(key, schema.keys);
      c.fail("unknown key '" + at + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
    }
    if (const auto m = schema.maps.find(key); m != schema.maps.end())
      check_keys(kv.second, *m->second, at, c);
    if (const auto l = schema.lists.find(key); l != schema.lists.end()) {
      if (!kv.second.IsNull() && !kv.second.IsSequence()) c.fail("'" + at + "' must be a list");
      for (size_t i = 0; i < kv.second.size(); ++i)
        check_keys(kv.second[i], *l->second, at + "[" + std::to_string(i) + "]", c);
    }
  }
}

void check_scenario_keys(const YAML::Node& root, const Ctx& c) {
  static const KeySchema wall{{"a", "b", "thickness", "height", "style", "texture"}, {}, {}};
  static const KeySchema box{{"name", "center", "yaw_deg", "size", "style"}, {}, {}};
  static const KeySchema obstacle{
      {"name", "center", "at_route", "yaw_deg", "size", "style"}, {}, {}};
  static const KeySchema pillar{{"name", "center", "radius", "height"}, {}, {}};
  static const KeySchema poster{
      {"name", "center", "facing_deg", "width", "height", "z", "seed"}, {}, {}};
  static const KeySchema light{{"pos", "intensity"}, {}, {}};
  static const KeySchema segment{{"straight", "arc_deg", "radius"}, {}, {}};
  static const KeySchema corridor{{"start", "width", "style", "segments", "door_every",
                                   "poster_every", "poster_variants", "light_every"},
                                  {},
                                  {{"segments", &segment}}};
  static const KeySchema places{{"start", "end"}, {}, {}};
  static const KeySchema teach_route{{"name", "route", "places"}, {{"places", &places}}, {}};
  static const KeySchema teach{{"route", "speed", "name", "places", "routes"},
                               {{"places", &places}},
                               {{"routes", &teach_route}}};
  static const KeySchema moved{{"name", "center", "yaw_deg"}, {}, {}};
  static const KeySchema mover{
      {"name", "size", "from", "to", "speed", "pause_s", "phase_s", "attentive"}, {}, {}};
  static const KeySchema repeat{
      {"start_offset", "odometry_noise", "seed", "obstacles", "moved", "removed", "swapped",
       "repainted", "new_floor", "light_scale", "ambient_scale", "hour", "lights_off", "movers",
       "camera_covered_from_s", "camera_covered_for_s", "expect", "from", "to"},
      {},
      {{"obstacles", &obstacle}, {"moved", &moved}, {"movers", &mover}}};
  static const KeySchema camera{
      {"model", "exposure_target", "exposure_lag_s", "reference_exposure_ms", "max_exposure_ms",
       "min_exposure_ms", "max_gain", "full_well_e", "read_noise_e", "vignetting", "motion_blur"},
      {},
      {}};
  static const KeySchema daylight{{"hour", "sun", "sky", "max_elevation_deg"}, {}, {}};
  static const KeySchema scenario{
      {"name", "description", "extends", "seed", "floor", "walls", "boxes", "pillars", "posters",
       "lights", "corridor", "teach", "repeat", "camera", "daylight", "floor_reflectance"},
      {{"corridor", &corridor},
       {"teach", &teach},
       {"repeat", &repeat},
       {"camera", &camera},
       {"daylight", &daylight}},
      {{"walls", &wall},
       {"boxes", &box},
       {"pillars", &pillar},
       {"posters", &poster},
       {"lights", &light}}};
  if (!root.IsMap()) c.fail("a scenario must be a YAML map");
  check_keys(root, scenario, "", c);
}

/// Longest corridor the generator builds (it samples the centreline every 0.5 m); the 1 km scale
/// route (data/scenarios/route-1km.yaml, 1,012 m) fits.
constexpr double kMaxCorridorLength = 2000;

/// The corridor generator's numbers, before it runs (it would build walls from any of them).
void check_corridor(const YAML::Node& n, const Ctx& c) {
  if (!n || !n.IsMap()) return;
  const auto number = [&](const YAML::Node& v, const std::string& key) {
    const double x = as<double>(v, "corridor." + key);
    if (!std::isfinite(x)) c.fail("'corridor." + key + "' must be finite");
    return x;
  };
  if (n["width"]) {
    const double w = number(n["width"], "width");
    if (!(w >= 0.5 && w <= 100)) c.fail("'corridor.width' must be in [0.5, 100] m");
  }
  for (const char* key : {"door_every", "poster_every", "light_every"})
    if (n[key] && number(n[key], key) < 0)
      c.fail(std::string("'corridor.") + key + "' must be >= 0");
  if (n["poster_variants"]) {
    const int v = as<int>(n["poster_variants"], "corridor.poster_variants");
    if (v < 1 || v > 1000) c.fail("'corridor.poster_variants' must be in [1, 1000]");
  }
  if (n["start"] && n["start"].IsSequence())
    for (const auto& v : n["start"]) number(v, "start");
  double total = 0;
  for (size_t i = 0; n["segments"] && i < n["segments"].size(); ++i) {
    const YAML::Node seg = n["segments"][i];
    const std::string at = "segments[" + std::to_string(i) + "]";
    if (seg["straight"]) {
      const double len = number(seg["straight"], at + ".straight");
      if (!(len > 0)) c.fail("'corridor." + at + ".straight' must be > 0");
      total += len;
    } else if (seg["arc_deg"]) {
      const double ang = number(seg["arc_deg"], at + ".arc_deg");
      const double r = seg["radius"] ? number(seg["radius"], at + ".radius") : 4.0;
      if (ang == 0 || std::abs(ang) > 3600)
        c.fail("'corridor." + at + ".arc_deg' must be non-zero and within +-3600");
      if (!(r > 0)) c.fail("'corridor." + at + ".radius' must be > 0");
      total += std::abs(ang) * kDeg * r;
    }
    if (total > kMaxCorridorLength)
      c.fail("the corridor is longer than " + std::to_string(static_cast<int>(kMaxCorridorLength)) +
             " m");
  }
}

void check_finite(const Ctx& c, const std::string& what, std::initializer_list<double> values) {
  for (double v : values)
    if (!std::isfinite(v)) c.fail(what + " must be finite");
}
void check_positive(const Ctx& c, const std::string& what, double v) {
  if (!(v > 0 && std::isfinite(v))) c.fail(what + " must be finite and > 0");
}
void check_box(const Box& b, const Ctx& c, const std::string& what) {
  check_finite(c, what + " '" + b.name + "' center / yaw_deg", {b.center.x(), b.center.y(), b.yaw});
  for (int i = 0; i < 3; ++i) check_positive(c, what + " '" + b.name + "' size", b.size[i]);
}

void validate_elements(const Scenario& s, const Ctx& c) {
  for (size_t i = 0; i < s.walls.size(); ++i) {
    const Wall& w = s.walls[i];
    const std::string at = "walls[" + std::to_string(i) + "]";
    check_finite(c, at + " end points a, b", {w.a.x(), w.a.y(), w.b.x(), w.b.y()});
    check_positive(c, at + ".thickness", w.thickness);
    check_positive(c, at + ".height", w.height);
  }
  for (const auto& b : s.boxes) check_box(b, c, "box");
  for (const auto& p : s.pillars) {
    check_finite(c, "pillar '" + p.name + "' center", {p.center.x(), p.center.y()});
    check_positive(c, "pillar '" + p.name + "' radius", p.radius);
    check_positive(c, "pillar '" + p.name + "' height", p.height);
  }
  for (const auto& p : s.posters) {
    check_finite(c, "poster '" + p.name + "' center / facing_deg / z",
                 {p.center.x(), p.center.y(), p.facing, p.z});
    check_positive(c, "poster '" + p.name + "' width", p.width);
    check_positive(c, "poster '" + p.name + "' height", p.height);
  }
  for (size_t i = 0; i < s.lights.size(); ++i) {
    const Light& l = s.lights[i];
    const std::string at = "lights[" + std::to_string(i) + "]";
    check_finite(c, at + ".pos", {l.pos.x(), l.pos.y(), l.pos.z()});
    if (!(l.intensity >= 0 && l.intensity <= 10)) c.fail(at + ".intensity must be in [0, 10]");
  }
  for (size_t i = 0; i < s.teach_route.size(); ++i)
    check_finite(c, "teach.route[" + std::to_string(i) + "]",
                 {s.teach_route[i].x(), s.teach_route[i].y()});
  if (s.teach_route.size() >= 2 && !(s.route_length() >= 0.05))
    c.fail("the teach route has zero length (teach.route)");
  if (s.teach_route.size() >= 2 && (s.teach_route[1] - s.teach_route[0]).norm() < 1e-6)
    c.fail("the first two waypoints of teach.route coincide (no start heading)");
  const auto& r = s.repeat;
  check_finite(c, "repeat.start_offset", {r.start_offset.x, r.start_offset.y, r.start_offset.yaw});
  if (!(r.odometry_noise >= 0 && r.odometry_noise <= 100))
    c.fail("repeat.odometry_noise must be in [0, 100]");
  if (!(r.light_scale >= 0 && r.light_scale <= 10)) c.fail("repeat.light_scale must be in [0, 10]");
  if (!(r.ambient_scale >= 0 && r.ambient_scale <= 3))
    c.fail("repeat.ambient_scale must be in [0, 3]");
  for (const auto& [key, t] : {std::pair{"repeat.camera_covered_from_s", r.camera_covered_from_s},
                               {"repeat.camera_covered_for_s", r.camera_covered_for_s}})
    if (t && !(*t >= 0 && *t <= 1e6)) c.fail(std::string(key) + " must be in [0, 1e6]");
  if (r.camera_covered_for_s && !r.camera_covered_from_s)
    c.fail("repeat.camera_covered_for_s needs repeat.camera_covered_from_s");
  for (const auto& [key, hour] : {std::pair{"daylight.hour", s.hour}, {"repeat.hour", r.hour}})
    if (hour && !(*hour >= 0 && *hour <= 24)) c.fail(std::string(key) + " must be in [0, 24]");
  if (!(s.daylight.sun >= 0 && s.daylight.sun <= 5)) c.fail("daylight.sun must be in [0, 5]");
  if (!(s.daylight.sky >= 0 && s.daylight.sky <= 3)) c.fail("daylight.sky must be in [0, 3]");
  if (!(s.daylight.max_elevation_deg > 0 && s.daylight.max_elevation_deg <= 90))
    c.fail("daylight.max_elevation_deg must be in (0, 90]");
  if (!(s.floor_reflectance >= 0 && s.floor_reflectance <= 1))
    c.fail("floor_reflectance must be in [0, 1]");
  for (int i : r.lights_off)
    if (i < 0 || static_cast<size_t>(i) >= s.lights.size())
      c.fail("repeat.lights_off: no light " + std::to_string(i) + " (the world has " +
             std::to_string(s.lights.size()) + ", counted from 0)");
  for (const auto& b : r.obstacles) check_box(b, c, "obstacle");
  for (const auto& m : r.moved)
    check_finite(c, "moved '" + m.name + "' center / yaw_deg", {m.center.x(), m.center.y(), m.yaw});
  for (const auto& m : r.movers) {
    check_finite(c, "mover '" + m.name + "' from / to",
                 {m.from.x(), m.from.y(), m.to.x(), m.to.y()});
    for (int i = 0; i < 3; ++i) check_positive(c, "mover '" + m.name + "' size", m.size[i]);
    if (!(m.speed >= 0 && m.speed <= 10)) c.fail("mover '" + m.name + "' speed must be in [0, 10]");
  }
}

/// Each element becomes a named MuJoCo body or geom (`box_NAME`, `mover_NAME`, ...), and the
/// model rejects a repeated name; found here, the error comes before a teach drive, not after it.
template <class T>
void check_unique_names(const std::vector<T>& elements, const Ctx& c, const std::string& what) {
  std::set<std::string> seen;
  for (const auto& e : elements)
    if (!seen.insert(e.name).second)
      c.fail("two " + what + " are named '" + e.name + "' (names must be unique; with `extends` " +
             "the lists append)");
}

template <class T>
bool has_name(const std::vector<T>& elements, const std::string& name) {
  return std::any_of(elements.begin(), elements.end(), [&](const T& e) { return e.name == name; });
}

/// Further routes need waypoints of their own and names of their own; places are named once, and
/// a mission's ends must be places.
void validate_network(const Scenario& s, const Ctx& c) {
  std::set<std::string> routes{s.route_name}, places;
  auto place = [&](const std::string& name) {
    if (!name.empty() && !places.insert(name).second)
      c.fail("two route ends are named place '" + name + "'");
  };
  place(s.start_place), place(s.end_place);
  for (const TeachRoute& r : s.more_routes) {
    if (!routes.insert(r.name).second) c.fail("two teach routes are named '" + r.name + "'");
    const std::string at = "teach.routes '" + r.name + "'";
    if (r.waypoints.size() < 2) c.fail(at + " needs at least two waypoints");
    for (const Vec2& p : r.waypoints) check_finite(c, at + " waypoint", {p.x(), p.y()});
    if (r.waypoints.size() >= 2 && (r.waypoints[1] - r.waypoints[0]).norm() < 1e-6)
      c.fail("the first two waypoints of " + at + " coincide (no start heading)");
    place(r.start_place), place(r.end_place);
  }
  for (const std::string* end : {&s.repeat.from, &s.repeat.to})
    if (!end->empty() && !places.count(*end))
      c.fail("repeat names place '" + *end + "', but no route end is named so");
  if (!s.repeat.from.empty() && s.repeat.to.empty())
    c.fail("repeat.from needs repeat.to (where the mission goes)");
}

void validate(const Scenario& s, const Ctx& c) {
  validate_elements(s, c);
  check_unique_names(s.boxes, c, "boxes");
  check_unique_names(s.pillars, c, "pillars");
  check_unique_names(s.posters, c, "posters");
  check_unique_names(s.repeat.obstacles, c, "obstacles");
  check_unique_names(s.repeat.movers, c, "movers");
  if (s.teach_route.size() < 2) c.fail("the teach route needs at least two waypoints");
  validate_network(s, c);
  if (!(s.teach_speed > 0 && s.teach_speed < 2)) c.fail("teach speed must be in (0, 2) m/s");
  // A misspelt name would otherwise change nothing, silently.
  for (const auto& m : s.repeat.moved)
    if (!has_name(s.boxes, m.name)) c.fail("'moved' names unknown box '" + m.name + "'");
  for (const auto& n : s.repeat.removed)
    if (!has_name(s.boxes, n) && !has_name(s.pillars, n) && !has_name(s.posters, n))
      c.fail("'removed' names unknown box, pillar or poster '" + n + "'");
  for (const auto& n : s.repeat.swapped)
    if (!has_name(s.posters, n)) c.fail("'swapped' names unknown poster '" + n + "'");
  for (const int i : s.repeat.repainted)
    if (i < 0 || i >= static_cast<int>(s.walls.size()))
      c.fail("'repainted' names wall " + std::to_string(i) + ", but the walls are numbered 0 to " +
             std::to_string(static_cast<int>(s.walls.size()) - 1));
  if (!(s.repeat.odometry_noise >= 0)) c.fail("odometry_noise must be >= 0");
  if (const auto p = s.camera.problem()) c.fail(*p);
}

}  // namespace

double Scenario::route_length() const {
  double d = 0;
  for (size_t i = 1; i < teach_route.size(); ++i) d += (teach_route[i] - teach_route[i - 1]).norm();
  return d;
}

Pose2 Scenario::start_pose() const {
  const Vec2 d = teach_route.at(1) - teach_route.at(0);
  return {teach_route[0].x(), teach_route[0].y(), std::atan2(d.y(), d.x())};
}

std::vector<std::string> builtin_scenarios() {
  std::vector<std::string> names;
  for (const auto& [name, text] : builtin_scenario_texts()) names.push_back(name);
  return names;
}

namespace {

/// Scenarios being loaded, outermost first: `extends` must not lead back into one of them.
using ExtendsChain = std::vector<std::string>;
constexpr size_t kMaxExtendsDepth = 16;

Scenario load_scenario_in(const std::string& name_or_path, ExtendsChain& chain,
                          const std::filesystem::path& base_dir);

/// Elements a scenario may hold: MuJoCo builds its world from each (walls include those a
/// corridor generates). The textures they need are bounded where the world is built.
constexpr size_t kMaxWalls = 8000, kMaxElements = 1000, kMaxWaypoints = 10000, kMaxSegments = 2000,
                 kMaxMovers = 100, kMaxNames = 1000;
/// Every coordinate of a world lies within +-kMaxWorldCoordinate metres of its origin.
constexpr double kMaxWorldCoordinate = 10000;

void check_list_size(const YAML::Node& n, const std::string& key, size_t max, const Ctx& c) {
  if (n && n.IsSequence() && n.size() > max)
    c.fail("'" + key + "' has " + std::to_string(n.size()) + " entries, at most " +
           std::to_string(max) + " are allowed");
}

/// List lengths before anything is built from them.
void check_list_sizes(const YAML::Node& root, const Ctx& c) {
  if (!root.IsMap()) return;
  check_list_size(root["walls"], "walls", kMaxWalls, c);
  for (const char* k : {"boxes", "pillars", "posters", "lights"})
    check_list_size(root[k], k, kMaxElements, c);
  if (const auto t = root["teach"]; t && t.IsMap()) {
    check_list_size(t["route"], "teach.route", kMaxWaypoints, c);
    check_list_size(t["routes"], "teach.routes", kMaxElements, c);
    if (t["routes"] && t["routes"].IsSequence())
      for (const auto& r : t["routes"])
        if (r.IsMap()) check_list_size(r["route"], "teach.routes[].route", kMaxWaypoints, c);
  }
  if (const auto co = root["corridor"]; co && co.IsMap())
    check_list_size(co["segments"], "corridor.segments", kMaxSegments, c);
  if (const auto r = root["repeat"]; r && r.IsMap()) {
    check_list_size(r["obstacles"], "repeat.obstacles", kMaxElements, c);
    check_list_size(r["movers"], "repeat.movers", kMaxMovers, c);
    for (const char* k : {"moved", "removed", "swapped", "repainted"})
      check_list_size(r[k], std::string("repeat.") + k, kMaxNames, c);
  }
}

/// Totals once parsed (with `extends` the lists append, and a corridor adds walls).
void check_totals(const Scenario& s, const Ctx& c) {
  const auto total = [&](size_t n, const char* what, size_t max) {
    if (n > max)
      c.fail(std::string("the world has ") + std::to_string(n) + " " + what + " (with 'extends' " +
             "and the corridor's), at most " + std::to_string(max) + " are allowed");
  };
  total(s.walls.size(), "walls", kMaxWalls);
  total(s.boxes.size(), "boxes", kMaxElements);
  total(s.pillars.size(), "pillars", kMaxElements);
  total(s.posters.size(), "posters", kMaxElements);
  total(s.lights.size(), "lights", kMaxElements);
  total(s.teach_route.size(), "route waypoints", kMaxWaypoints);
  total(s.repeat.obstacles.size(), "obstacles", kMaxElements);
  total(s.repeat.movers.size(), "movers", kMaxMovers);
}

/// Coordinates within the world's bound (a wall at 1e300 m renders nothing and breaks no check).
void check_coordinates(const Scenario& s, const Ctx& c) {
  const auto within = [&](const std::string& what, std::initializer_list<double> values) {
    for (double v : values)
      if (std::isfinite(v) && std::abs(v) > kMaxWorldCoordinate)
        c.fail(what + " (" + fmt::format("{:g}", v) + ") is beyond +-" +
               fmt::format("{:g}", kMaxWorldCoordinate) + " m of the origin");
  };
  const auto size = [&](const std::string& what, std::initializer_list<double> values) {
    for (double v : values)
      if (std::isfinite(v) && v > 1000)
        c.fail(what + " (" + fmt::format("{:g}", v) + " m) is beyond 1000 m");
  };
  for (size_t i = 0; i < s.walls.size(); ++i) {
    const Wall& w = s.walls[i];
    const std::string at = "walls[" + std::to_string(i) + "]";
    within(at + " end point", {w.a.x(), w.a.y(), w.b.x(), w.b.y()});
    size(at + ".thickness / height", {w.thickness, w.height});
  }
  for (const auto* list : {&s.boxes, &s.repeat.obstacles})
    for (const Box& b : *list) {
      within("box '" + b.name + "' center", {b.center.x(), b.center.y()});
      size("box '" + b.name + "' size", {b.size.x(), b.size.y(), b.size.z()});
    }
  for (const auto& p : s.pillars) {
    within("pillar '" + p.name + "' center", {p.center.x(), p.center.y()});
    size("pillar '" + p.name + "' radius / height", {p.radius, p.height});
  }
  for (const auto& p : s.posters) {
    within("poster '" + p.name + "' center / z", {p.center.x(), p.center.y(), p.z});
    size("poster '" + p.name + "' width / height", {p.width, p.height});
  }
  for (size_t i = 0; i < s.lights.size(); ++i)
    within("lights[" + std::to_string(i) + "].pos",
           {s.lights[i].pos.x(), s.lights[i].pos.y(), s.lights[i].pos.z()});
  for (size_t i = 0; i < s.teach_route.size(); ++i)
    within("teach.route[" + std::to_string(i) + "]", {s.teach_route[i].x(), s.teach_route[i].y()});
  for (const TeachRoute& t : s.more_routes)
    for (const Vec2& p : t.waypoints)
      within("teach.routes '" + t.name + "' waypoint", {p.x(), p.y()});
  const auto& r = s.repeat;
  within("repeat.start_offset", {r.start_offset.x, r.start_offset.y});
  for (const auto& m : r.moved)
    within("moved '" + m.name + "' center", {m.center.x(), m.center.y()});
  for (const auto& m : r.movers) {
    within("mover '" + m.name + "' from / to", {m.from.x(), m.from.y(), m.to.x(), m.to.y()});
    size("mover '" + m.name + "' size", {m.size.x(), m.size.y(), m.size.z()});
  }
}

/// Where a scenario file's relative `extends` is resolved: the folder of the file itself.
std::filesystem::path folder_of(const std::string& context) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(context, ec)) return {};
  return std::filesystem::path(context).parent_path();
}

Scenario parse_scenario_in(const std::string& yaml_text, const std::string& context,
                           ExtendsChain& chain, const std::filesystem::path& base_dir) {
  Ctx c{context};
  const YAML::Node root = parse_yaml(yaml_text, context);
  Scenario s;
  try {
    check_scenario_keys(root, c);
    check_list_sizes(root, c);
    check_corridor(root["corridor"], c);
    if (root.IsMap() && root["extends"])
      s = load_scenario_in(as<std::string>(root["extends"], "extends"), chain, base_dir);
    parse_into(root, s, c);
  } catch (const BadField& e) {
    c.fail(e.what());
  } catch (const YAML::Exception& e) {
    c.fail((e.mark.is_null() ? "" : "line " + std::to_string(e.mark.line + 1) + ": ") +
           "bad value: " + e.msg);
  }
  if (s.name.empty()) s.name = std::filesystem::path(context).stem().string();
  check_totals(s, c);
  check_coordinates(s, c);
  validate(s, c);
  return s;
}

/// What identifies a scenario in the chain: the built-in's name, or the file's canonical path.
std::string chain_identity(const std::string& name_or_path, bool builtin) {
  if (builtin) return "built-in '" + name_or_path + "'";
  std::error_code ec;
  const auto p = std::filesystem::weakly_canonical(name_or_path, ec);
  return ec ? name_or_path : p.string();
}

void enter_chain(ExtendsChain& chain, const std::string& id) {
  if (std::find(chain.begin(), chain.end(), id) != chain.end() ||
      chain.size() >= kMaxExtendsDepth) {
    std::string path;
    for (const auto& c : chain) path += c + " -> ";
    throw InputError("scenario " + (chain.empty() ? id : chain.front()) +
                     ": 'extends' forms a cycle or is deeper than " +
                     std::to_string(kMaxExtendsDepth) + " (" + path + id + ")");
  }
  chain.push_back(id);
}

Scenario load_scenario_in(const std::string& name_or_path, ExtendsChain& chain,
                          const std::filesystem::path& base_dir) {
  for (const auto& [name, text] : builtin_scenario_texts())
    if (name == name_or_path) {
      enter_chain(chain, chain_identity(name, true));
      Scenario s = parse_scenario_in(text, "built-in scenario '" + name + "'", chain, {});
      chain.pop_back();
      return s;
    }
  // A relative path in `extends` is relative to the file that names it.
  const std::filesystem::path given(name_or_path);
  const std::string path =
      given.is_relative() && !base_dir.empty() ? (base_dir / given).string() : name_or_path;
  std::error_code ec;  // a name the file system refuses (too long, ...) is no file either
  if (!std::filesystem::exists(std::filesystem::symlink_status(path, ec))) {
    std::string names;
    for (const auto& n : builtin_scenarios()) names += (names.empty() ? "" : ", ") + n;
    throw InputError(
        "unknown scenario '" + path + "': not a built-in (" + names + ") and no such file" +
        (path != name_or_path ? " ('extends' is relative to the file naming it)" : ""));
  }
  enter_chain(chain, chain_identity(path, false));
  const std::string text = read_text_file(path, "scenario", kMaxConfigBytes);
  Scenario s = parse_scenario_in(text, path, chain, folder_of(path));
  chain.pop_back();
  return s;
}

}  // namespace

Scenario parse_scenario(const std::string& yaml_text, const std::string& context) {
  std::error_code ec;
  ExtendsChain chain{std::filesystem::is_regular_file(context, ec) ? chain_identity(context, false)
                                                                   : context};
  return parse_scenario_in(yaml_text, context, chain, folder_of(context));
}

Scenario load_scenario(const std::string& name_or_path) {
  for (const bool network : {false, true}) {
    const std::string prefix = network ? "random-network:" : "random:";
    if (name_or_path.rfind(prefix, 0) != 0) continue;
    const std::string n = name_or_path.substr(prefix.size());
    if (n.empty() || n.find_first_not_of("0123456789") != std::string::npos || n.size() > 19)
      throw InputError("scenario '" + name_or_path + "': expected " + prefix +
                       "SEED with a number");
    const uint64_t seed = std::stoull(n);
    return network ? generate_network_scenario(seed) : generate_scenario(seed);
  }
  ExtendsChain chain;
  return load_scenario_in(name_or_path, chain, {});
}

}  // namespace retrace::sim
