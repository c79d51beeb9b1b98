// Bad scenarios and simulator configs get a clear InputError before anything is built or driven.
#include "retrace/config/yaml.hpp"
#include "sim/mujoco_messages.hpp"
#include "sim/recorder.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "support/config_sweep.hpp"
#include "support/scratch.hpp"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <chrono>
#include <fstream>

using namespace retrace;
using namespace retrace::sim;
namespace fs = std::filesystem;

namespace {

test::ScratchDir scratch(const std::string& name) {
  return test::ScratchDir("sim_hardening_" + name);
}

template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not an InputError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no error thrown";
  return {};
}

/// A valid small scenario; `extra` is appended (YAML keys at the top level).
std::string scenario_text(const std::string& extra = {}) {
  return "walls:\n  - {a: [-1, -1], b: [3, -1]}\n"
         "teach:\n  route: [[0, 0], [1, 0]]\n" +
         extra;
}

}  // namespace

TEST(SimInputHardening, ScenarioGeneratorMakesAValidScenario) {
  const Scenario s = parse_scenario(scenario_text(), "gen.yaml");
  EXPECT_NEAR(s.route_length(), 1.0, 1e-12);
}

TEST(SimInputHardening, ScenarioExtendingItselfOrACycleIsRejected) {
  const auto dir = scratch("extends");
  std::ofstream(dir / "self.yaml") << "extends: " << (dir / "self.yaml").string() << "\n"
                                   << scenario_text();
  EXPECT_NE(input_error([&] { load_scenario((dir / "self.yaml").string()); }).find("cycle"),
            std::string::npos);
  std::ofstream(dir / "a.yaml") << "extends: " << (dir / "b.yaml").string() << "\n";
  std::ofstream(dir / "b.yaml") << "extends: " << (dir / "a.yaml").string() << "\n"
                                << scenario_text();
  const std::string msg = input_error([&] { load_scenario((dir / "a.yaml").string()); });
  EXPECT_NE(msg.find("cycle"), std::string::npos) << msg;
  EXPECT_NE(msg.find("b.yaml"), std::string::npos) << msg;
  // Extending the same base twice along different branches is no cycle.
  std::ofstream(dir / "ok.yaml") << "extends: hallway\n";
  EXPECT_NO_THROW(load_scenario((dir / "ok.yaml").string()));
}

TEST(SimInputHardening, UnknownNestedScenarioKeysAreRejectedWithASuggestion) {
  const std::pair<std::string, std::string> cases[] = {
      {"walls:\n  - {a: [0, 1], b: [2, 1], thicknes: 0.2}\nteach:\n  route: [[0, 0], [1, 0]]\n",
       "'walls[0].thicknes' (did you mean 'thickness'?)"},
      {"teach:\n  route: [[0, 0], [1, 0]]\n  sped: 0.3\n", "'teach.sped' (did you mean 'speed'?)"},
      {scenario_text("repeat:\n  movers: [{from: [0, 0], to: [1, 0], sped: 1}]\n"),
       "'repeat.movers[0].sped'"},
      {scenario_text("corridor:\n  segments: [{straigth: 3}]\n"), "'straight'"},
  };
  for (const auto& item : cases) {
    const auto& yaml = item.first;
    const auto& expected = item.second;
    const std::string msg = input_error([&] { parse_scenario(yaml, "s.yaml"); });
    EXPECT_NE(msg.find(expected), std::string::npos) << yaml << " -> " << msg;
  }
}

TEST(SimInputHardening, ScenarioElementsAreValidatedNamingTheElement) {
  const std::pair<std::string, std::string> cases[] = {
      {"walls:\n  - {a: [.nan, 0], b: [3, 0]}\nteach:\n  route: [[0, 0], [1, 0]]\n", "walls[0]"},
      {scenario_text("boxes:\n  - {name: crate, center: [1, .inf]}\n"), "box 'crate'"},
      {scenario_text("pillars:\n  - {name: p, center: [1, 1], radius: -0.2}\n"), "radius"},
      {"teach:\n  route: [[1, 1], [1, 1], [1, 1]]\n", "zero length"},
      {"teach:\n  route: [[0, 0], [.nan, 0]]\n", "teach.route[1]"},
      {"corridor:\n  width: -2\n  segments: [{straight: 4}]\n", "corridor.width"},
      {"corridor:\n  segments: [{straight: .nan}]\n", "segments[0].straight"},
      {scenario_text("repeat:\n  light_scale: -1\n"), "light_scale"},
  };
  for (const auto& item : cases) {
    const auto& yaml = item.first;
    const auto& expected = item.second;
    const std::string msg = input_error([&] { parse_scenario(yaml, "s.yaml"); });
    EXPECT_NE(msg.find(expected), std::string::npos) << yaml << " -> " << msg;
  }
}

TEST(SimInputHardening, RepeatedElementNamesAreRejectedAlsoAcrossExtends) {
  // MuJoCo refuses a model with two bodies of one name; the scenario says so when it is loaded.
  const std::string two_movers = scenario_text(
      "repeat:\n  movers:\n    - {name: p, from: [0, 0], to: [1, 0]}\n"
      "    - {name: p, from: [0, 1], to: [1, 1]}\n");
  EXPECT_NE(input_error([&] { parse_scenario(two_movers, "s.yaml"); }).find("movers are named 'p'"),
            std::string::npos);
  const std::string two_boxes =
      scenario_text("boxes:\n  - {name: b, center: [1, 1]}\n  - {name: b, center: [2, 1]}\n");
  EXPECT_NE(input_error([&] { parse_scenario(two_boxes, "s.yaml"); }).find("'b'"),
            std::string::npos);
  // `extends` appends lists: a mover named like one of the base's is a repeated name.
  const std::string ext =
      "extends: corridor-people\nrepeat:\n  movers:\n"
      "    - {name: crossing, from: [5, -0.7], to: [5, 0.7]}\n";
  EXPECT_NE(input_error([&] { parse_scenario(ext, "ext.yaml"); }).find("'crossing'"),
            std::string::npos);
  // Different names, and equal names in different kinds of element, are fine.
  EXPECT_NO_THROW(parse_scenario(
      "extends: corridor-people\nrepeat:\n  movers:\n    - {name: third, from: [5, -0.7], to: "
      "[5, 0.7]}\n  obstacles:\n    - {name: crossing, center: [2, 0]}\n",
      "ext2.yaml"));
}

TEST(SimInputHardening, RepeatChangesNamingNothingAreRejected) {
  // A misspelt name in a change would otherwise leave the world unchanged, silently.
  const std::pair<const char*, const char*> cases[] = {
      {"extends: office\nrepeat: {removed: [poster44]}\n", "'removed' names unknown"},
      {"extends: office\nrepeat: {swapped: [desk1]}\n", "'swapped' names unknown poster 'desk1'"},
      {"extends: office\nrepeat: {repainted: [9]}\n", "walls are numbered 0 to 8"},
      {"extends: office\nrepeat: {repainted: [-1]}\n", "'repainted' names wall -1"},
  };
  for (const auto& [yaml, expected] : cases) {
    const std::string msg = input_error([&] { parse_scenario(yaml, "s.yaml"); });
    EXPECT_NE(msg.find(expected), std::string::npos) << yaml << " -> " << msg;
  }
  EXPECT_NO_THROW(parse_scenario(
      "extends: office\nrepeat: {removed: [pillar1, desk1, poster4], swapped: [poster1], "
      "repainted: [0, 8], new_floor: true}\n",
      "ok.yaml"));
}

TEST(SimInputHardening, ACorridorRunningIntoItselfIsRejected) {
  // Straight on, a loop to the left of 270 degrees, straight on across the first leg: the
  // walls of one stretch would stand across the other.
  const std::string crossing =
      "corridor:\n  width: 2\n  segments:\n    - {straight: 12}\n"
      "    - {arc_deg: 270, radius: 3}\n    - {straight: 12}\n";
  EXPECT_NE(input_error([&] { parse_scenario(crossing, "c.yaml"); }).find("runs into itself"),
            std::string::npos);
  // Two legs of a tight U-turn are one stretch, not a crossing; nor is a loop that stays clear.
  EXPECT_NO_THROW(
      parse_scenario("corridor:\n  width: 2\n  segments:\n    - {straight: 12}\n"
                     "    - {arc_deg: 180, radius: 2.2}\n    - {straight: 12}\n",
                     "u.yaml"));
  EXPECT_NO_THROW(
      parse_scenario("corridor:\n  width: 2\n  segments:\n    - {straight: 4}\n"
                     "    - {arc_deg: 270, radius: 4}\n    - {straight: 1}\n",
                     "loop.yaml"));
}

TEST(SimInputHardening, HugeCorridorIsRejectedBeforeItIsGenerated) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string msg = input_error(
      [&] { parse_scenario("corridor:\n  segments: [{straight: 1e9}]\n", "long.yaml"); });
  EXPECT_NE(msg.find("corridor is longer"), std::string::npos) << msg;
  // Not a timing test: a generated 1e9 m corridor takes minutes and gigabytes, a check nothing.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
}

TEST(SimInputHardening, SimConfigIsValidatedWhenLoaded) {
  const std::pair<const char*, const char*> cases[] = {
      {"widht: 320", "did you mean 'width'"},
      {"width: 0", "'width'"},
      {"width: 100000", "'width'"},
      {"camera_rate_hz: 0", "'camera_rate_hz'"},
      {"max_accel: -1", "'max_accel'"},
      {"laser_range_max: -1", "'laser_range_max'"},
      {"laser_resolution_deg: 0", "'laser_resolution_deg'"},
      {"max_route_m: .inf", "'max_route_m'"},
  };
  for (const auto& item : cases) {
    const auto& yaml = item.first;
    const auto& expected = item.second;
    SimConfig cfg;
    const std::string msg = input_error([&] { load_config(YAML::Load(yaml), cfg, "sim.yaml"); });
    EXPECT_NE(msg.find(expected), std::string::npos) << yaml << " -> " << msg;
  }
}

TEST(SimInputHardening, EveryNumericSimConfigValueIsRangeChecked) {
  test::expect_every_number_range_checked<SimConfig>({});
}

TEST(SimInputHardening, RouteBeyondTheBoundsIsRefusedBeforeDriving) {
  const auto dir = scratch("bounds");
  // Within the world's coordinate bound, but 27 km long.
  const Scenario far =
      parse_scenario("teach:\n  route: [[0, 0], [9000, 0], [-9000, 0]]\n", "far.yaml");
  EXPECT_NE(input_error([&] {
              parse_scenario("teach:\n  route: [[0, 0], [1e9, 0]]\n", "f");
            }).find("teach.route[1] (1e+09) is beyond"),
            std::string::npos);
  SimConfig cfg;
  EXPECT_NE(input_error([&] { Simulator::check_drive_bounds(far, cfg); }).find("max_route_m"),
            std::string::npos);
  EXPECT_NE(
      input_error([&] { record_teach_run(far, cfg, 1, dir / "run", false); }).find("max_route_m"),
      std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "run")) << "nothing is written for a refused drive";
  Scenario slow = parse_scenario(scenario_text(), "slow.yaml");
  slow.teach_speed = 1e-6;
  EXPECT_NE(input_error([&] { Simulator::check_drive_bounds(slow, cfg); }).find("max_duration_s"),
            std::string::npos);
  cfg.camera_rate_hz = 0;  // given in code, not a file: the simulator still refuses it
  EXPECT_NE(input_error([&] {
              Simulator(parse_scenario(scenario_text(), "s"), Phase::Teach, cfg, 1);
            }).find("camera_rate_hz"),
            std::string::npos);
}

TEST(SimInputHardening, MujocoErrorsBecomeExceptionsAndWriteNoLogFile) {
  const auto dir = scratch("mujoco");
  const auto cwd = fs::current_path();
  fs::current_path(dir);
  route_mujoco_messages();
  // MuJoCo's own handler prints "Press Enter to exit", blocks on stdin and writes a log file.
  EXPECT_THROW(mju_error("crafted fatal error"), MujocoError);
  EXPECT_NO_THROW(mju_warning("crafted warning"));
  char error[256] = {0};
  EXPECT_EQ(mj_loadXML("no-such-model.xml", nullptr, error, sizeof error), nullptr);
  fs::current_path(cwd);
  EXPECT_FALSE(fs::exists(dir / "MUJOCO_LOG.TXT"));
}
