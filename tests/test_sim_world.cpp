#include "retrace/common/stats.hpp"
#include "retrace/features/frontend.hpp"
#include "sim/renderer.hpp"
#include "sim/simulator.hpp"
#include "sim/world.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>
#include <map>

using namespace retrace;
using namespace retrace::sim;

namespace {
SimConfig small_config() {
  SimConfig c;
  c.width = 160, c.height = 120;
  return c;
}
SimConfig noiseless(SimConfig c) {
  c.odom_scale_sigma = c.odom_diff_sigma = c.odom_white_sigma = c.odom_baseline_sigma = 0;
  c.laser_noise_m = 0;
  return c;
}
}  // namespace

TEST(SimScenario, BuiltinsParseAndUnknownNamesFail) {
  for (const auto& name : builtin_scenarios()) {
    const Scenario s = load_scenario(name);
    EXPECT_EQ(s.name, name);
    EXPECT_GE(s.teach_route.size(), 2u);
  }
  EXPECT_NEAR(load_scenario("office").route_length(), 29.0, 1e-9);
  const double corridor = load_scenario("corridor").route_length();
  EXPECT_GT(corridor, 30);
  EXPECT_LT(corridor, 50);
  EXPECT_THROW(load_scenario("no-such-world"), InputError);
  EXPECT_THROW(parse_scenario("walls: [{a: [0, 0]}]\nteach: {route: [[0,0],[1,0]]}", "t"),
               InputError);
  EXPECT_THROW(parse_scenario("bogus_key: 1", "t"), InputError);
}

TEST(SimWorld, SameSeedSameImagesBitForBit) {
  const Scenario s = load_scenario("hallway");
  Simulator a(s, Phase::Teach, small_config(), 3), b(s, Phase::Teach, small_config(), 3);
  for (Simulator* sim : {&a, &b}) {
    sim->set_command(0.3, 0.2);
    sim->step(1.0);
  }
  const cv::Mat ia = a.render(true).left, ib = b.render(true).left;
  ASSERT_FALSE(ia.empty());
  EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(ia, cv::NORM_L1), 0.0);  // not a black image
  EXPECT_EQ(a.odometry().x, b.odometry().x);
  // The world's textures come from the scenario seed: another seed, another world.
  Scenario other = s;
  other.seed += 1;
  Simulator c(other, Phase::Teach, small_config(), 3);
  c.set_command(0.3, 0.2);
  c.step(1.0);
  EXPECT_GT(cv::norm(ia, c.render(false).left, cv::NORM_L1), 0.0);
}

TEST(SimWorld, LaserMatchesAnalyticWallDistances) {
  // Hallway: side walls' inner faces at y = +-1.44 m; the robot starts at the origin facing +x.
  const Scenario s = load_scenario("hallway");
  Simulator sim(s, Phase::Teach, noiseless(small_config()), 1);
  const LaserScan scan = sim.laser();
  const Calibration c = sim.calibration();
  ASSERT_EQ(static_cast<int>(scan.ranges.size()), c.laser.count);
  EXPECT_GE(c.laser.count, 361);
  int checked = 0;
  for (int i = 0; i < c.laser.count; ++i) {
    const double a = c.laser.angle_min + i * c.laser.angle_increment;
    const double deg = std::abs(a) * 180 / M_PI;
    if (deg < 50 || deg > 90) continue;
    const double expected = 1.44 / std::sin(std::abs(a));
    EXPECT_NEAR(scan.ranges[i], expected, 2e-3) << "beam at " << a * 180 / M_PI << " deg";
    ++checked;
  }
  EXPECT_GT(checked, 100);
  // With noise: same geometry, spread about the configured sigma.
  SimConfig noisy = small_config();
  noisy.laser_noise_m = 0.01;
  Simulator sim2(s, Phase::Teach, noisy, 2);
  const LaserScan s2 = sim2.laser();
  double sq = 0;
  int n = 0;
  for (int i = 0; i < c.laser.count; ++i) {
    const double a = c.laser.angle_min + i * c.laser.angle_increment;
    const double deg = std::abs(a) * 180 / M_PI;
    if (deg < 50 || deg > 90) continue;
    sq += std::pow(s2.ranges[i] - 1.44 / std::sin(std::abs(a)), 2), ++n;
  }
  EXPECT_NEAR(std::sqrt(sq / n), 0.01, 0.004);
}

TEST(SimWorld, OdometryWithoutNoiseMatchesGroundTruth) {
  const Scenario s = load_scenario("hallway");
  Simulator sim(s, Phase::Teach, noiseless(small_config()), 1);
  for (int i = 0; i < 60; ++i) {
    sim.set_command(0.3, i < 30 ? 0.0 : 0.25);
    sim.step(0.1);
  }
  const Pose2 o = sim.odometry(), g = sim.ground_truth();  // start pose is the origin
  ASSERT_GT(sim.distance(), 1.2);
  EXPECT_LT(std::hypot(o.x - g.x, o.y - g.y) / sim.distance(), 0.015);
  EXPECT_LT(std::abs(wrap_angle(o.yaw - g.yaw)) * 180 / M_PI, 1.0);
  EXPECT_EQ(sim.collisions(), 0);
}

TEST(SimWorld, StereoDepthAgreesWithRenderedDepthAtThreeMetres) {
  // Face the hallway's end wall (inner face at x = 9.94) from 3 m: camera at x = 6.94.
  Scenario s = load_scenario("hallway");
  s.teach_route = {Vec2(6.94 - 0.2, 0), Vec2(8, 0)};
  SimConfig cfg = small_config();
  cfg.width = 640, cfg.height = 480;
  Simulator sim(s, Phase::Teach, cfg, 1);
  const StereoImages img = sim.render(true, true);
  ASSERT_FALSE(img.depth.empty());
  const Calibration c = sim.calibration();
  Frontend fe;
  FrameFeatures f = fe.extract(img.left);
  fe.triangulate_stereo(f, img.left, img.right, c.stereo);
  std::vector<double> rel, signed_err;
  for (size_t i = 0; i < f.size(); ++i) {
    if (!f.has_point(i)) continue;
    const int u = static_cast<int>(std::lround(f.keypoints[i].x)),
              v = static_cast<int>(std::lround(f.keypoints[i].y));
    const double z = img.depth.at<float>(v, u);
    // Corners on the end wall (3 m, facing the camera); side walls seen at grazing angles are a
    // different, harder case.
    if (std::abs(z - 3.0) > 0.05 || std::abs(u - c.stereo.left.cx) > c.stereo.left.width / 4)
      continue;
    rel.push_back(std::abs(f.points[i].z() - z) / z);
    signed_err.push_back((f.points[i].z() - z) / z);
  }
  if (!signed_err.empty())
    std::printf("stereo vs rendered depth at 3 m: %zu corners, signed median %+.2f %%\n",
                signed_err.size(), 100 * stats::median(signed_err));
  ASSERT_GT(rel.size(), 20u);
  EXPECT_LT(stats::median(rel), 0.01);
  EXPECT_LT(stats::quantile(rel, 0.9), 0.02);
}

TEST(SimWorld, RepeatPhaseAppliesChanges) {
  const Scenario s = load_scenario("office-obstacle");
  ASSERT_EQ(s.repeat.obstacles.size(), 1u);
  const WorldModel teach =
      build_world(s, Phase::Teach, RobotGeometry{}, WorldOptions{}, s.start_pose());
  const WorldModel repeat =
      build_world(s, Phase::Repeat, RobotGeometry{}, WorldOptions{}, s.start_pose());
  EXPECT_EQ(teach.xml.find("obstacle_"), std::string::npos);
  EXPECT_NE(repeat.xml.find("obstacle_obstacle"), std::string::npos);
  const Scenario changed = load_scenario("office-changed");
  const WorldModel rc =
      build_world(changed, Phase::Repeat, RobotGeometry{}, WorldOptions{}, changed.start_pose());
  EXPECT_EQ(rc.xml.find("box_cabinet1"), std::string::npos);  // removed
  EXPECT_NE(rc.xml.find("mover_person"), std::string::npos);
}

/// The material of geom `name` in a world's MJCF.
std::string material_of(const std::string& xml, const std::string& name) {
  const size_t g = xml.find("name=\"" + name + "\"");
  if (g == std::string::npos) return "";
  const size_t m = xml.find("material=\"", g), end = xml.find('"', m + 10);
  return xml.substr(m + 10, end - m - 10);
}

TEST(SimWorld, RepaintedWallsAndANewFloorChangeOnlyThoseTextures) {
  Scenario s = load_scenario("office");
  s.repeat.repainted = {0, 4};
  s.repeat.new_floor = true;
  const WorldModel teach =
      build_world(s, Phase::Teach, RobotGeometry{}, WorldOptions{}, s.start_pose());
  const WorldModel repeat =
      build_world(s, Phase::Repeat, RobotGeometry{}, WorldOptions{}, s.start_pose());
  for (int i = 0; i < static_cast<int>(s.walls.size()); ++i) {
    const std::string wall = "wall" + std::to_string(i);
    const std::string a = material_of(teach.xml, wall), b = material_of(repeat.xml, wall);
    ASSERT_FALSE(a.empty()) << wall;
    if (i == 0 || i == 4)
      EXPECT_NE(a, b) << wall << " is repainted";
    else
      EXPECT_EQ(a, b) << wall << " is not";
  }
  EXPECT_NE(material_of(teach.xml, "floor"), material_of(repeat.xml, "floor"));
  EXPECT_EQ(material_of(teach.xml, "ceiling"), material_of(repeat.xml, "ceiling"));
  // A repainted wall does not take another wall's texture of the teach world.
  EXPECT_EQ(teach.xml.find(material_of(repeat.xml, "wall0")), std::string::npos);
}

TEST(Daylight, TheSunRisesInTheEastStandsSouthAtNoonAndSetsInTheWest) {
  const SunState dawn = sun_at(6), noon = sun_at(12), morning = sun_at(9), afternoon = sun_at(15);
  EXPECT_NEAR(dawn.elevation_deg, 0, 1e-9);
  EXPECT_FALSE(dawn.up());
  EXPECT_NEAR(noon.elevation_deg, 60, 1e-9);
  // The way the light travels: down, and away from the sun (north at noon, west in the morning).
  EXPECT_LT(noon.direction.z(), -0.8);
  EXPECT_GT(noon.direction.y(), 0.4);
  EXPECT_NEAR(noon.direction.x(), 0, 1e-9);
  EXPECT_LT(morning.direction.x(), -0.3);
  EXPECT_GT(afternoon.direction.x(), 0.3);
  EXPECT_NEAR(noon.direction.norm(), 1, 1e-9);
  // A low sun is dimmer and redder; the night has neither sun nor sky.
  const SunState dusk = sun_at(17.5);
  EXPECT_GT(dusk.elevation_deg, 0);
  EXPECT_LT(dusk.intensity, noon.intensity);
  EXPECT_LT(dusk.colour.z(), dusk.colour.y());
  EXPECT_LT(dusk.colour.y(), dusk.colour.x());
  EXPECT_EQ(noon.colour, Vec3(1, 1, 1));
  EXPECT_EQ(sun_at(2).sky, 0);
  EXPECT_FALSE(sun_at(2).up());
  EXPECT_EQ(noon.sky, 1);
  EXPECT_GT(sun_at(18.2).sky, 0);  // twilight: the sun is down, the sky not yet dark
  EXPECT_LT(sun_at(18.2).sky, 0.5);
  EXPECT_FALSE(sun_at(18.2).up());
  EXPECT_EQ(sun_at(36).direction, noon.direction);
  EXPECT_EQ(sun_at(-12).direction, noon.direction);
}

TEST(SimWorld, DaylightComesThroughSkylightsCastsShadowsAndLeavesAtNight) {
  Scenario s = load_scenario("office");
  // Without daylight: the roof and light of worlds written before.
  const WorldModel plain =
      build_world(s, Phase::Repeat, RobotGeometry{}, WorldOptions{}, s.start_pose());
  EXPECT_NE(plain.xml.find("name=\"ceiling\""), std::string::npos);
  EXPECT_EQ(plain.xml.find("name=\"sun\""), std::string::npos);
  EXPECT_EQ(plain.shadow_half_extent_m, 0);
  s.hour = 12;
  const WorldModel noon =
      build_world(s, Phase::Repeat, RobotGeometry{}, WorldOptions{}, s.start_pose());
  EXPECT_EQ(noon.xml.find("name=\"ceiling\""), std::string::npos);
  EXPECT_NE(noon.xml.find("name=\"ceiling_0\""), std::string::npos);  // panels between openings
  EXPECT_NE(noon.xml.find("name=\"sun\""), std::string::npos);
  EXPECT_NE(noon.xml.find("castshadow=\"true\""), std::string::npos);
  EXPECT_GT(noon.shadow_half_extent_m, 5);
  s.repeat.hour = 2;
  const WorldModel night =
      build_world(s, Phase::Repeat, RobotGeometry{}, WorldOptions{}, s.start_pose());
  EXPECT_EQ(night.xml.find("name=\"sun\""), std::string::npos);
  // The teach keeps its own hour.
  const WorldModel teach =
      build_world(s, Phase::Teach, RobotGeometry{}, WorldOptions{}, s.start_pose());
  EXPECT_NE(teach.xml.find("name=\"sun\""), std::string::npos);

  // Rendered, facing along the first corridor: the floor at noon is sunlit in stripes beside the
  // panels' shadows (a wide spread of brightness); at night only the ceiling lights are left, and
  // with them off too, next to nothing.
  const auto floor_of = [&](std::optional<double> hour, std::vector<int> off = {}) {
    Scenario w = load_scenario("office");
    w.hour = 12;
    w.repeat.hour = hour;
    w.repeat.lights_off = std::move(off);
    w.repeat.start_offset = {2, 0, 0};
    Simulator sim(w, Phase::Repeat, small_config(), 1);
    sim.step(0.05);
    const cv::Mat grey = sim.render(false).left;
    return grey(cv::Rect(0, grey.rows * 2 / 3, grey.cols, grey.rows / 3)).clone();
  };
  const auto spread = [](const cv::Mat& m) {
    std::vector<double> v(m.begin<uint8_t>(), m.end<uint8_t>());
    return stats::quantile(v, 0.95, 0) - stats::quantile(v, 0.05, 0);
  };
  const cv::Mat lit = floor_of(12), dark = floor_of(2);
  std::vector<int> all(s.lights.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const cv::Mat black = floor_of(2, all);
  Scenario no_sun = load_scenario("office");
  no_sun.repeat.start_offset = {2, 0, 0};
  Simulator before(no_sun, Phase::Repeat, small_config(), 1);
  before.step(0.05);
  const cv::Mat old = before.render(false).left;
  const cv::Mat old_floor = old(cv::Rect(0, old.rows * 2 / 3, old.cols, old.rows / 3));
  EXPECT_GT(spread(lit), spread(old_floor) + 40) << "no sunlit stripes";
  EXPECT_GT(cv::mean(lit)[0], 2 * cv::mean(dark)[0]);
  EXPECT_GT(cv::mean(dark)[0], 3 * cv::mean(black)[0] + 1);
}

TEST(SimWorld, APolishedFloorReflects) {
  Scenario s = load_scenario("office");
  const WorldModel matt =
      build_world(s, Phase::Teach, RobotGeometry{}, WorldOptions{}, s.start_pose());
  EXPECT_EQ(matt.xml.find("reflectance"), std::string::npos);
  s.floor_reflectance = 0.3;
  const WorldModel polished =
      build_world(s, Phase::Teach, RobotGeometry{}, WorldOptions{}, s.start_pose());
  const std::string m = material_of(polished.xml, "floor");
  const size_t def = polished.xml.find("<material name=\"" + m + "\"");
  ASSERT_NE(def, std::string::npos);
  EXPECT_NE(polished.xml.find("reflectance=\"0.300\"", def), std::string::npos);
  // Rendered: the floor mirrors the walls and posters, so it changes.
  Simulator a(load_scenario("office"), Phase::Teach, small_config(), 1);
  Simulator b(s, Phase::Teach, small_config(), 1);
  const cv::Mat ia = a.render(false).left, ib = b.render(false).left;
  const cv::Rect floor(0, ia.rows * 2 / 3, ia.cols, ia.rows / 3);
  EXPECT_GT(cv::norm(ia(floor), ib(floor), cv::NORM_L1) / floor.area(), 2.0);
}

TEST(SimWorld, AGlassPaneIsSeenThroughAndStopsTheLaser) {
  // A pane 2 m wide, 1.5 m ahead of the office's start, across the way; the same as an opaque
  // wall of style plain, and none at all.
  const Scenario office = load_scenario("office");
  const Pose2 p = office.start_pose();
  const Vec2 f(std::cos(p.yaw), std::sin(p.yaw)), l(-f.y(), f.x()), at = Vec2(p.x, p.y) + 1.5 * f;
  const auto with_pane = [&](const std::string& style) {
    Scenario s = office;
    Wall w;
    w.a = at + l, w.b = at - l, w.height = 2.0, w.thickness = 0.02, w.style = style;
    s.walls.push_back(w);
    return s;
  };
  const auto view = [&](const Scenario& s) {
    Simulator sim(s, Phase::Teach, noiseless(small_config()), 1);
    const cv::Mat grey = sim.render(false).left;
    const LaserScan scan = sim.laser();
    const Calibration c = sim.calibration();
    const int ahead = static_cast<int>(std::lround(-c.laser.angle_min / c.laser.angle_increment));
    return std::pair{
        grey(cv::Rect(grey.cols / 4, grey.rows / 4, grey.cols / 2, grey.rows / 2)).clone(),
        scan.ranges.at(ahead)};
  };
  const auto differ = [](const cv::Mat& a, const cv::Mat& b) {
    return cv::norm(a, b, cv::NORM_L1) / a.total();
  };
  const auto [none, none_range] = view(office);
  const auto [glass, glass_range] = view(with_pane("glass"));
  const auto [plain, plain_range] = view(with_pane("plain"));
  const double to_pane = 1.5 - RobotGeometry{}.laser_x;
  // The laser stops at the pane as at a wall, and sees past where there is none.
  EXPECT_NEAR(glass_range, to_pane, 0.05);
  EXPECT_NEAR(plain_range, to_pane, 0.05);
  EXPECT_TRUE(none_range == 0 || none_range > to_pane + 0.5) << none_range;
  // The camera sees through it: the view changes (the tint), far less than behind a wall, and
  // what lies behind stays in view (its structure correlates with the view without the pane).
  EXPECT_GT(differ(glass, none), 1.0);
  EXPECT_LT(differ(glass, none), 0.5 * differ(plain, none));
  cv::Mat score;
  cv::matchTemplate(glass, none, score, cv::TM_CCOEFF_NORMED);
  EXPECT_GT(score.at<float>(0, 0), 0.8);
  cv::matchTemplate(plain, none, score, cv::TM_CCOEFF_NORMED);
  EXPECT_LT(score.at<float>(0, 0), 0.5);
}

TEST(SimScenario, TheShippedScenarioFilesLoadAndBuild) {
  // Every file there, so that one added later is checked too.
  std::map<std::string, Scenario> shipped;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(RETRACE_SOURCE_DIR) + "/data/scenarios")) {
    if (e.path().extension() != ".yaml") continue;
    SCOPED_TRACE(e.path().string());
    const Scenario s = load_scenario(e.path().string());
    EXPECT_GE(s.teach_route.size(), 2u);
    EXPECT_FALSE(
        build_world(s, Phase::Repeat, RobotGeometry{}, WorldOptions{}, s.start_pose()).xml.empty());
    shipped.emplace(e.path().filename().string(), s);
  }
  for (const char* file : {"office-glass.yaml", "route-1km.yaml", "vocab-world.yaml"})
    EXPECT_EQ(shipped.count(file), 1u) << file;
  const Scenario& glass = shipped.at("office-glass.yaml");
  EXPECT_EQ(std::count_if(glass.walls.begin(), glass.walls.end(),
                          [](const Wall& w) { return w.style == "glass"; }),
            3);
  // The corridor generator's bound lies past the 1 km route and is still enforced.
  try {
    parse_scenario("corridor: {segments: [{straight: 1500}, {straight: 600}]}\n", "t");
    ADD_FAILURE() << "a 2.1 km corridor was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("longer than 2000 m"), std::string::npos) << e.what();
  }
}

TEST(SimScenario, DaylightAndLightsOffAreCheckedWhenLoaded) {
  const std::string base = "extends: office\n";
  const Scenario ok =
      parse_scenario(base +
                         "daylight: {hour: 17.5, sun: 0.6}\nfloor_reflectance: 0.2\n"
                         "repeat: {hour: 3, lights_off: [0, 2]}\n",
                     "t");
  EXPECT_EQ(ok.hour, 17.5);
  EXPECT_EQ(ok.daylight.sun, 0.6);
  EXPECT_EQ(ok.repeat.hour, 3.0);
  EXPECT_EQ(ok.repeat.lights_off, (std::vector<int>{0, 2}));
  EXPECT_EQ(ok.floor_reflectance, 0.2);
  const auto error = [&](const std::string& yaml) {
    try {
      parse_scenario(base + yaml, "t");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(error("daylight: {hour: 25}\n").find("daylight.hour must be in [0, 24]"),
            std::string::npos);
  EXPECT_NE(error("daylight: {hour: 3, suun: 1}\n").find("suun"), std::string::npos);
  EXPECT_NE(error("repeat: {lights_off: [99]}\n").find("no light 99"), std::string::npos);
  EXPECT_NE(error("floor_reflectance: 2\n").find("floor_reflectance"), std::string::npos);
  EXPECT_NE(error("glass_reflectance: -0.1\n").find("glass_reflectance"), std::string::npos);
}

TEST(SimWorld, AWorldOfMoreGeomsThanAFixedSceneBufferStillRendersAll) {
  // 4,200 short wall pieces behind the robot come first in the model, the box in front of it
  // last: a scene buffer of fixed size (it was 4,000 geoms) dropped the box, and in a long
  // route the corridors far along it.
  auto world = [](bool with_box) {
    std::string yaml = "teach: {route: [[0, 0], [2, 0]]}\nwalls:\n";
    for (int i = 0; i < 4200; ++i)
      yaml += fmt::format("  - {{a: [{:.3f}, -1], b: [{:.3f}, -1], texture: 0}}\n", -3 - 0.01 * i,
                          -3.005 - 0.01 * i);
    if (with_box) yaml += "boxes:\n  - {name: b, center: [2.5, 0], size: [0.5, 1.5, 1.5]}\n";
    return parse_scenario(yaml, "many geoms");
  };
  Simulator with(world(true), Phase::Teach, noiseless(small_config()), 1);
  Simulator without(world(false), Phase::Teach, noiseless(small_config()), 1);
  const cv::Mat a = with.render(false).left, b = without.render(false).left;
  ASSERT_EQ(a.size(), b.size());
  // The box fills the middle of the view.
  const cv::Rect mid(a.cols / 3, a.rows / 3, a.cols / 3, a.rows / 3);
  cv::Mat diff;
  cv::absdiff(a(mid), b(mid), diff);
  EXPECT_GT(cv::countNonZero(diff > 20), mid.area() / 2);
}

namespace {
/// A standing robot in an empty room, facing `yaw_deg`, and one person walking along the x axis
/// at `offset` beside the robot's centre (0: straight at it).
int contacts_with_person_walking_by_robot(bool attentive, double offset = 0, double yaw_deg = 0) {
  Scenario s = parse_scenario(R"(
walls:
  - {a: [-3, -3], b: [6, -3]}
  - {a: [6, -3], b: [6, 3]}
  - {a: [6, 3], b: [-3, 3]}
  - {a: [-3, 3], b: [-3, -3]}
teach: {route: [[0, 0], [2, 0]]}
repeat:
  movers:
    - {name: p, from: [4, 0], to: [-2, 0], speed: 0.6}
)",
                              "person test");
  const double yaw = yaw_deg * M_PI / 180;
  s.teach_route[1] = Vec2(2 * std::cos(yaw), 2 * std::sin(yaw));
  s.repeat.movers[0].from.y() = s.repeat.movers[0].to.y() = offset;
  s.repeat.movers[0].attentive = attentive;
  Simulator sim(s, Phase::Repeat, noiseless(small_config()), 1);
  sim.set_command(0, 0);
  for (int i = 0; i < 160; ++i) sim.step(0.05);  // 8 s: a blind walker meets the robot by 6 s
  return sim.collisions();
}
}  // namespace

TEST(SimWorld, AttentivePeopleStopShortOfTheRobotAndBlindOnesWalkIntoIt) {
  EXPECT_EQ(contacts_with_person_walking_by_robot(true), 0);
  EXPECT_GE(contacts_with_person_walking_by_robot(false), 1);
  // Crossing just in front of the robot's nose (the robot faces the person's path, straight or
  // at an angle): the corners of the person's box come closest, and an attentive person still
  // never brushes the robot. (A person modelled as the circle inside its box did, at 0.45 m.)
  int blind = 0;
  for (double offset : {0.4, 0.45, 0.5})
    for (double yaw : {75.0, 90.0}) {
      SCOPED_TRACE(testing::Message() << "offset " << offset << " m, yaw " << yaw << " deg");
      EXPECT_EQ(contacts_with_person_walking_by_robot(true, offset, yaw), 0);
      blind += contacts_with_person_walking_by_robot(false, offset, yaw) > 0;
    }
  EXPECT_GE(blind, 1);  // the sweep does reach the robot
}
