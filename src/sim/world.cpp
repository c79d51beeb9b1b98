#include "sim/world.hpp"

#include "sim/textures.hpp"

#include "retrace/common/config.hpp"
#include "retrace/common/log.hpp"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace retrace::sim {
namespace {

template <class T>
bool contains(const std::vector<T>& v, const T& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

/// Added to the texture seed of what the repeat renews (walls, floor): beyond every seed of the
/// teach world, which stay below 2^40.
constexpr uint64_t kRenewedSeed = uint64_t{1} << 40;
// The roof of a world with daylight: an opening this wide every this many metres.
constexpr double kSkylightEvery = 3.0, kSkylightWidth = 0.9;

class Builder {
 public:
  Builder(const WorldOptions& opt, std::string scenario)
      : opt_(opt), scenario_(std::move(scenario)) {}
  /// Bounds on what the world's textures may take (MuJoCo's own limit is 1000 textures).
  static constexpr int64_t kMaxTextureBytes = int64_t{800} << 20;
  static constexpr size_t kMaxTextures = 900;
  int64_t texture_bytes() const { return texture_bytes_; }
  size_t texture_count() const { return done_.size(); }

  /// Registers a texture + material and returns the material name. `tiled` textures repeat every
  /// `extent` metres (planes); otherwise the picture covers each face of a box once, so the image
  /// is made with the face's own aspect ratio (`extent` = the face size in metres).
  std::string material(const std::string& style, uint64_t seed, bool tiled, cv::Size2d extent) {
    const int w = std::clamp(static_cast<int>(extent.width * opt_.texture_px_per_m), 32, 2048);
    const int h = std::clamp(static_cast<int>(extent.height * opt_.texture_px_per_m), 32, 2048);
    const std::string name = fmt::format("{}_{}_{}x{}", style, seed, w, h);
    if (done_.count(name)) return name;
    done_.insert({name, true});
    // MuJoCo keeps every texture decoded (a cube's single image six times over): a world of
    // many long walls needs gigabytes, refused here before any is drawn.
    const int64_t side = tiled ? 0 : std::max(w, h);
    texture_bytes_ += tiled ? int64_t{w} * h * 3 : side * side * 3 * 6;
    if (texture_bytes_ > kMaxTextureBytes || done_.size() > kMaxTextures)
      throw InputError(fmt::format(
          "scenario {}: its walls, boxes and posters need more than {} textures or {} MB of "
          "texture memory (each wall and poster has its own texture, 128 pixels a metre): "
          "fewer or shorter walls, or a shared 'texture'",
          scenario_, kMaxTextures, kMaxTextureBytes >> 20));
    cv::Mat img = make_texture(style, seed, w, h);
    cv::flip(img, img, 0);  // image rows run top-down, texture rows bottom-up
    // A single-image cube texture must be square; drawing at the face's aspect and squeezing here
    // means the face stretches it back to undistorted proportions.
    if (!tiled && w != h)
      cv::resize(img, img, cv::Size(std::max(w, h), std::max(w, h)), 0, 0, cv::INTER_CUBIC);
    std::vector<unsigned char> png;
    cv::imencode(".png", img, png);
    world_.files[name + ".png"] = std::move(png);
    assets_ += fmt::format("    <texture name=\"t_{0}\" type=\"{1}\" file=\"{0}.png\"/>\n", name,
                           tiled ? "2d" : "cube");
    if (tiled)
      assets_ += fmt::format(
          "    <material name=\"{0}\" texture=\"t_{0}\" texuniform=\"true\" texrepeat=\"{1} {2}\" "
          "specular=\"0.05\" shininess=\"0.1\"/>\n",
          name, 1.0 / extent.width, 1.0 / extent.height);
    else
      assets_ +=
          fmt::format("    <material name=\"{0}\" texture=\"t_{0}\" specular=\"0.05\"/>\n", name);
    return name;
  }

  std::string assets_, body_;
  WorldModel world_;

 private:
  WorldOptions opt_;
  std::string scenario_;
  std::map<std::string, bool> done_;
  int64_t texture_bytes_ = 0;
};

std::string box_geom(const std::string& name, Vec2 c, double z, double yaw, Vec3 half,
                     const std::string& mat, bool collide = true) {
  return fmt::format(
      "    <geom name=\"{}\" type=\"box\" pos=\"{:.4f} {:.4f} {:.4f}\" euler=\"0 0 {:.6f}\" "
      "size=\"{:.4f} {:.4f} {:.4f}\" material=\"{}\" contype=\"{}\" conaffinity=\"{}\"/>\n",
      name, c.x(), c.y(), z, yaw, half.x(), half.y(), half.z(), mat, collide ? 1 : 0,
      collide ? 1 : 0);
}

/// A pane of glass: tinted, mostly transparent, with the lights' highlights. It does not mirror
/// the world: MuJoCo 2.2 draws reflections in one geom a scene, never in a transparent one (the
/// polished floor is the world's mirror). It collides and the laser sees it, as a framed or
/// marked pane (real scanners often miss clear glass away from normal incidence; not modelled).
std::string glass_pane(Builder& b, const std::string& name, const Wall& w) {
  if (b.assets_.find("<material name=\"glass\"") == std::string::npos)
    b.assets_ +=
        "    <material name=\"glass\" rgba=\"0.62 0.72 0.74 0.22\" specular=\"0.8\" "
        "shininess=\"0.9\"/>\n";
  const Vec2 d = w.b - w.a;
  return box_geom(name, (w.a + w.b) / 2, w.height / 2, std::atan2(d.y(), d.x()),
                  Vec3(d.norm() / 2, w.thickness / 2, w.height / 2), "glass");
}

}  // namespace

WorldModel build_world(const Scenario& s, Phase phase, const RobotGeometry& rg,
                       const WorldOptions& opt, const Pose2& start) {
  Builder b(opt, s.name);
  const bool repeat = phase == Phase::Repeat;
  const RepeatChanges& rc = s.repeat;
  double minx = 1e9, miny = 1e9, maxx = -1e9, maxy = -1e9;
  for (const auto& w : s.walls)
    for (const Vec2& p : {w.a, w.b}) {
      minx = std::min(minx, p.x()), maxx = std::max(maxx, p.x());
      miny = std::min(miny, p.y()), maxy = std::max(maxy, p.y());
    }
  if (s.walls.empty()) minx = miny = -10, maxx = maxy = 10;

  // Floor and ceiling.
  const uint64_t floor_seed = repeat && rc.new_floor ? s.seed + kRenewedSeed : s.seed;
  std::string floor = b.material(s.floor_style, floor_seed, true, texture_extent(s.floor_style));
  if (s.floor_reflectance > 0) {
    // The same covering, polished: MuJoCo mirrors the scene in a reflective plane.
    const cv::Size2d e = texture_extent(s.floor_style);
    b.assets_ += fmt::format(
        "    <material name=\"{0}_polished\" texture=\"t_{0}\" texuniform=\"true\" "
        "texrepeat=\"{1} {2}\" specular=\"0.3\" shininess=\"0.6\" reflectance=\"{3:.3f}\"/>\n",
        floor, 1.0 / e.width, 1.0 / e.height, s.floor_reflectance);
    floor += "_polished";
  }
  b.body_ += fmt::format(
      "    <geom name=\"floor\" type=\"plane\" pos=\"{:.3f} {:.3f} 0\" size=\"{:.3f} {:.3f} 0.1\" "
      "material=\"{}\" friction=\"0.01 0.001 0.0001\" contype=\"2\" conaffinity=\"2\"/>\n",
      (minx + maxx) / 2, (miny + maxy) / 2, (maxx - minx) / 2 + 2, (maxy - miny) / 2 + 2, floor);
  const std::string ceil = b.material("ceiling", s.seed, true, texture_extent("ceiling"));
  const bool daylit = s.hour || rc.hour;  // either phase: the same roof in both
  if (!daylit) {
    b.body_ += fmt::format(
        "    <geom name=\"ceiling\" type=\"plane\" pos=\"{:.3f} {:.3f} 2.6\" euler=\"3.14159265 0 "
        "0\" size=\"{:.3f} {:.3f} 0.1\" material=\"{}\" contype=\"0\" conaffinity=\"0\"/>\n",
        (minx + maxx) / 2, (miny + maxy) / 2, (maxx - minx) / 2 + 2, (maxy - miny) / 2 + 2, ceil);
  } else {
    // A roof of skylights: ceiling panels with an opening of kSkylightWidth every kSkylightEvery
    // metres along y, through which the sky is seen and the sun falls (the panels cast shadows).
    int k = 0;
    for (double y = miny - 2; y < maxy + 2; y += kSkylightEvery, ++k) {
      const double w = kSkylightEvery - kSkylightWidth;
      b.body_ += box_geom("ceiling_" + std::to_string(k), Vec2((minx + maxx) / 2, y + w / 2), 2.61,
                          0, Vec3((maxx - minx) / 2 + 2, w / 2, 0.01), ceil, false);
    }
  }

  // Walls: unique texture per wall unless the scenario shares one on purpose.
  for (size_t i = 0; i < s.walls.size(); ++i) {
    const Wall& w = s.walls[i];
    const Vec2 d = w.b - w.a;
    if (w.style == "glass") {
      b.body_ += glass_pane(b, fmt::format("wall{}", i), w);
      continue;
    }
    const bool repainted = repeat && contains(rc.repainted, static_cast<int>(i));
    const uint64_t seed = (w.texture >= 0 ? s.seed * 1000 + w.texture : s.seed * 1000 + 100 + i) +
                          (repainted ? kRenewedSeed : 0);
    // Shared textures (corridor) keep one size so that they really are one texture.
    const double len = w.texture >= 0 ? 4.0 : d.norm();
    const std::string mat = b.material(w.style, seed, false, {len, w.height});
    b.body_ +=
        box_geom(fmt::format("wall{}", i), (w.a + w.b) / 2, w.height / 2, std::atan2(d.y(), d.x()),
                 Vec3(d.norm() / 2, w.thickness / 2, w.height / 2), mat);
  }

  // Furniture, with the repeat-time moves and removals.
  auto add_box = [&](Box box, const std::string& prefix) {
    if (repeat && contains(rc.removed, box.name)) return;
    if (repeat)
      for (const auto& m : rc.moved)
        if (m.name == box.name) box.center = m.center, box.yaw = m.yaw;
    const uint64_t seed = stable_hash(box.name) % 100000;
    const std::string mat = b.material(box.style, box.style == "door" ? 7 : seed, false,
                                       {std::max(box.size.x(), box.size.y()), box.size.z()});
    b.body_ +=
        box_geom(prefix + box.name, box.center, box.size.z() / 2, box.yaw, box.size / 2, mat);
  };
  for (const auto& box : s.boxes) add_box(box, "box_");
  if (repeat)
    for (const auto& box : rc.obstacles) add_box(box, "obstacle_");
  for (const auto& p : s.pillars) {
    if (repeat && contains(rc.removed, p.name)) continue;
    const std::string mat = b.material("concrete", 77, false, {1.5, p.height});
    b.body_ += fmt::format(
        "    <geom name=\"pillar_{}\" type=\"cylinder\" pos=\"{:.4f} {:.4f} {:.4f}\" size=\"{:.4f} "
        "{:.4f}\" material=\"{}\"/>\n",
        p.name, p.center.x(), p.center.y(), p.height / 2, p.radius, p.height / 2, mat);
  }
  for (const auto& p : s.posters) {
    if (repeat && contains(rc.removed, p.name)) continue;
    // The picture depends on the world seed too: same poster seed, same picture within a world.
    const uint64_t seed =
        s.seed * 7919 + ((repeat && contains(rc.swapped, p.name)) ? p.seed + 5000 : p.seed);
    const std::string mat =
        b.material("poster", seed, false, {p.width * 2, p.height * 2});  // 2x detail
    const Vec2 n(std::cos(p.facing), std::sin(p.facing));
    b.body_ += box_geom("poster_" + p.name, p.center + n * 0.07, p.z, p.facing,
                        Vec3(0.004, p.width / 2, p.height / 2), mat, false);
  }
  // Lights: OpenGL's fixed pipeline draws at most 8, the headlight one of them, so spread 7 over
  // the list (6 in a world with a sun in either phase: it is the eighth).
  const double scale = repeat ? rc.light_scale : 1.0;
  // MuJoCo's ambient light and headlight (the camera's own) light every surface; the scenario's
  // lights are the ceiling's. ambient_scale 0 leaves only those: a night.
  const double ambient = repeat ? rc.ambient_scale : 1.0;
  const size_t max_lights = s.hour || rc.hour ? 6 : 7;
  const size_t nl = s.lights.size(), used = std::min(nl, max_lights);
  for (size_t k = 0; k < used; ++k) {
    const size_t index = nl <= max_lights ? k : k * (nl - 1) / (used - 1);
    const Light& l = s.lights[index];
    const bool off = repeat && contains(rc.lights_off, static_cast<int>(index));
    const double i = off ? 0.0 : l.intensity * scale;
    b.body_ += fmt::format(
        "    <light pos=\"{:.3f} {:.3f} {:.3f}\" dir=\"0 0 -1\" directional=\"false\" "
        "castshadow=\"false\" diffuse=\"{:.3f} {:.3f} {:.3f}\" specular=\"0 0 0\" cutoff=\"85\" "
        "exponent=\"1\" attenuation=\"1 0.05 0\"/>\n",
        l.pos.x(), l.pos.y(), l.pos.z(), i, i, i);
  }
  // The sun (the eighth light): through a glass roof, so the ceiling's plane lets it pass (MuJoCo
  // planes cast no shadow) while walls, furniture, the robot and movers do. Its shadow map is
  // centred on the world and spans it (the simulator sizes it: WorldModel::shadow_half_extent_m).
  const std::optional<double> hour = repeat && rc.hour ? rc.hour : s.hour;
  double sky = 1.0;
  if (hour) sky = sun_at(*hour, s.daylight).sky;
  if (daylit) {
    // The sky seen through the skylights: blue by day, dark at night (not lit by the scene).
    const double v = std::clamp(sky / std::max(1e-9, s.daylight.sky), 0.0, 1.0);
    b.assets_ += fmt::format(
        "    <texture name=\"sky\" type=\"skybox\" builtin=\"gradient\" rgb1=\"{:.3f} {:.3f} "
        "{:.3f}\" rgb2=\"{:.3f} {:.3f} {:.3f}\" width=\"64\" height=\"64\"/>\n",
        0.55 * v + 0.02, 0.7 * v + 0.02, 0.95 * v + 0.03, 0.3 * v + 0.01, 0.45 * v + 0.01,
        0.75 * v + 0.02);
  }
  if (hour) {
    const SunState sun = sun_at(*hour, s.daylight);
    if (sun.up()) {
      const Vec3 centre((minx + maxx) / 2, (miny + maxy) / 2, 1.0);
      const double half = 0.5 * std::hypot(maxx - minx, maxy - miny) + 2;
      const Vec3 pos = centre - sun.direction * (half + 5);
      const Vec3 c = sun.colour * sun.intensity;
      b.body_ += fmt::format(
          "    <light name=\"sun\" pos=\"{:.3f} {:.3f} {:.3f}\" dir=\"{:.5f} {:.5f} {:.5f}\" "
          "directional=\"true\" castshadow=\"true\" diffuse=\"{:.3f} {:.3f} {:.3f}\" "
          "specular=\"0.1 0.1 0.1\"/>\n",
          pos.x(), pos.y(), pos.z(), sun.direction.x(), sun.direction.y(), sun.direction.z(), c.x(),
          c.y(), c.z());
      b.world_.shadow_half_extent_m = half;
    }
  }
  // Moving objects are mocap bodies driven by the simulator.
  std::string movers;
  if (repeat)
    for (const auto& m : rc.movers) {
      const std::string mat = b.material("metal", 31, false, {m.size.x(), m.size.z()});
      movers += fmt::format(
          "    <body name=\"mover_{}\" mocap=\"true\" pos=\"{:.3f} {:.3f} {:.3f}\">\n"
          "      <geom name=\"mover_{}\" type=\"box\" size=\"{:.3f} {:.3f} {:.3f}\" "
          "material=\"{}\"/>\n    </body>\n",
          m.name, m.from.x(), m.from.y(), m.size.z() / 2, m.name, m.size.x() / 2, m.size.y() / 2,
          m.size.z() / 2, mat);
    }

  // The robot: differential drive, two powered wheels, two frictionless casters.
  const double r = rg.wheel_radius;
  const double hb = rg.wheel_separation / 2;
  const double cz = r + rg.chassis_height / 2 + 0.02;
  const double cq = std::cos(start.yaw / 2), sq = std::sin(start.yaw / 2);
  const std::string robot_mat = b.material("metal", 99, false, {0.5, 0.2});
  const std::string robot = fmt::format(
      R"(    <body name="robot" pos="{x:.4f} {y:.4f} 0.001" quat="{cq:.6f} 0 0 {sq:.6f}">
      <freejoint name="robot_root"/>
      <geom name="chassis" type="box" pos="0 0 {cz:.3f}" size="{hl:.3f} {hw:.3f} {hh:.3f}" mass="18" material="{mat}"/>
      <geom name="mast" type="box" pos="{camx:.3f} 0 {mz:.3f}" size="0.03 0.1 {mh:.3f}" mass="1" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
      <geom name="caster_front" type="sphere" pos="{cfx:.3f} 0 0.04" size="0.04" mass="0.3" friction="0.01 0.001 0.0001" condim="1" contype="2" conaffinity="2"/>
      <geom name="caster_back" type="sphere" pos="{cbx:.3f} 0 0.04" size="0.04" mass="0.3" friction="0.01 0.001 0.0001" condim="1" contype="2" conaffinity="2"/>
      <body name="wheel_left" pos="0 {hb:.3f} {r:.3f}">
        <joint name="wheel_left" type="hinge" axis="0 1 0" damping="0.01" armature="0.02"/>
        <geom name="wheel_left" type="sphere" size="{r:.3f}" mass="1" friction="1.2 0.01 0.0001" condim="3" contype="2" conaffinity="2" rgba="0 0 0 0"/>
        <geom name="wheel_left_tyre" type="cylinder" size="{r:.3f} {ww:.3f}" euler="1.5707963 0 0" mass="0.01" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="wheel_right" pos="0 {nhb:.3f} {r:.3f}">
        <joint name="wheel_right" type="hinge" axis="0 1 0" damping="0.01" armature="0.02"/>
        <geom name="wheel_right" type="sphere" size="{r:.3f}" mass="1" friction="1.2 0.01 0.0001" condim="3" contype="2" conaffinity="2" rgba="0 0 0 0"/>
        <geom name="wheel_right_tyre" type="cylinder" size="{r:.3f} {ww:.3f}" euler="1.5707963 0 0" mass="0.01" rgba="0.1 0.1 0.1 1"/>
      </body>
      <camera name="cam_left" pos="{camx:.3f} {hbl:.3f} {camz:.3f}" xyaxes="0 -1 0 0 0 1" fovy="{fovy:.3f}"/>
      <camera name="cam_right" pos="{camx:.3f} {nhbl:.3f} {camz:.3f}" xyaxes="0 -1 0 0 0 1" fovy="{fovy:.3f}"/>
      <site name="laser" pos="{lx:.3f} 0 {lz:.3f}" size="0.02"/>
    </body>
)",
      fmt::arg("x", start.x), fmt::arg("y", start.y), fmt::arg("cq", cq), fmt::arg("sq", sq),
      fmt::arg("cz", cz), fmt::arg("hl", rg.chassis_length / 2),
      fmt::arg("hw", rg.chassis_width / 2), fmt::arg("hh", rg.chassis_height / 2),
      fmt::arg("mat", robot_mat), fmt::arg("camx", rg.camera_x),
      fmt::arg("mz", (cz + rg.camera_z) / 2), fmt::arg("mh", (rg.camera_z - cz) / 2 - 0.02),
      fmt::arg("cfx", rg.chassis_length / 2 - 0.06), fmt::arg("cbx", -rg.chassis_length / 2 + 0.06),
      fmt::arg("hb", hb), fmt::arg("nhb", -hb), fmt::arg("r", r),
      fmt::arg("ww", rg.wheel_width / 2), fmt::arg("hbl", rg.baseline / 2),
      fmt::arg("nhbl", -rg.baseline / 2), fmt::arg("camz", rg.camera_z),
      fmt::arg("fovy", rg.fovy_deg), fmt::arg("lx", rg.laser_x), fmt::arg("lz", rg.laser_z));

  b.world_.xml = fmt::format(
      R"(<mujoco model="{name}">
  <compiler angle="radian"/>
  <option timestep="0.005" integrator="implicit" noslip_iterations="4"/>
  <!-- Wheels touch the floor through a sphere: one contact point, so the effective track is the
       nominal wheel separation, as on a real robot with narrow tyres. Collision bit 2 is the floor
       with wheel spheres and casters; bit 1 is the world with chassis and tyres. -->
  <visual>
    <global offwidth="{w}" offheight="{h}"/>
    <quality shadowsize="{shadow}" offsamples="0"/>
    <headlight ambient="{amb:.3f} {amb:.3f} {amb:.3f}" diffuse="{head:.3f} {head:.3f} {head:.3f}" specular="0 0 0"/>
    <map znear="0.002" zfar="4"/>
  </visual>
  <asset>
{assets}  </asset>
  <worldbody>
{body}{movers}{robot}  </worldbody>
  <actuator>
    <velocity name="wheel_left" joint="wheel_left" kv="3" ctrlrange="-12 12" ctrllimited="true"/>
    <velocity name="wheel_right" joint="wheel_right" kv="3" ctrlrange="-12 12" ctrllimited="true"/>
  </actuator>
</mujoco>
)",
      fmt::arg("name", s.name), fmt::arg("w", opt.image_width), fmt::arg("h", opt.image_height),
      fmt::arg("assets", b.assets_), fmt::arg("body", b.body_), fmt::arg("movers", movers),
      fmt::arg("robot", robot), fmt::arg("amb", 0.3 * ambient * sky),
      fmt::arg("head", 0.4 * ambient * sky),
      fmt::arg("shadow", b.world_.shadow_half_extent_m > 0 ? 4096 : 0));
  log().debug("world {}: {} textures, {} MB decoded", s.name, b.texture_count(),
              b.texture_bytes() >> 20);
  return b.world_;
}

}  // namespace retrace::sim
