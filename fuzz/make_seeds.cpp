// Writes a small seed corpus per fuzz target (valid inputs, without the checksum the targets
// append themselves): fuzz_make_seeds OUT_DIR -> OUT_DIR/{map,vocabulary,scenario,run_dir}/.
#include "retrace/bow/vocabulary.hpp"
#include "retrace/map/map.hpp"
#include "sim/builtin_scenarios.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

namespace fs = std::filesystem;
using namespace retrace;

namespace {

void strip_checksum(const fs::path& from, const fs::path& to) {
  std::ifstream in(from, std::ios::binary);
  std::vector<char> b{std::istreambuf_iterator<char>(in), {}};
  b.resize(b.size() - 8);
  std::ofstream(to, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const fs::path out = argv[1];
  for (const char* t : {"map", "vocabulary", "scenario", "run_dir"})
    fs::create_directories(out / t);
  std::mt19937_64 rng(1);
  // Map: three keyframes, a loop edge, an expanded frame, a thumbnail.
  PinholeCamera K;
  K.width = 64, K.height = 48, K.fx = K.fy = 50, K.cx = 31.5, K.cy = 23.5;
  Map m(K, SE3::Identity());
  for (int i = 0; i < 3; ++i) {
    Keyframe k;
    k.T_prev_this.translation() = Vec3(0, 0, 0.5);
    for (int f = 0; f < 3; ++f) {
      k.features.points.emplace_back(0.1f * f, 0.1f, 2.f);
      k.features.pixels.emplace_back(0, 0);
      k.features.descriptors.push_back({rng(), rng(), rng(), rng()});
    }
    k.thumbnail = cv::Mat(2, 3, CV_8UC1, cv::Scalar(i));
    m.add(std::move(k));
  }
  m.set_loop(KeyframeId{2}, LoopEdge{KeyframeId{0}, SE3::Identity(), 30});
  m.attach_expanded(KeyframeId{1}, SE3::Identity(), m.keyframes()[0].features);
  m.save(out / "seed.rmap");
  strip_checksum(out / "seed.rmap", out / "map" / "seed");
  fs::remove(out / "seed.rmap");
  // Vocabulary: k = 3, L = 2 on random descriptors.
  std::vector<std::vector<Descriptor>> images(4);
  for (auto& img : images)
    for (int i = 0; i < 20; ++i) img.push_back({rng(), rng(), rng(), rng()});
  VocabularyParams p;
  p.branching = 3, p.depth = 2;
  Vocabulary::train(images, p).save(out / "seed.rvoc");
  strip_checksum(out / "seed.rvoc", out / "vocabulary" / "seed");
  fs::remove(out / "seed.rvoc");
  // Scenarios: the built-ins.
  for (const auto& [name, text] : sim::builtin_scenario_texts())
    std::ofstream(out / "scenario" / name) << text;
  // Run directory: calibration, two frames, two scans.
  std::ofstream(out / "run_dir" / "seed")
      << R"({"camera": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5,)"
      << R"( "baseline": 0.12}, "T_robot_camera": [0,0,1,0.2, -1,0,0,0.06, 0,-1,0,0.6, 0,0,0,1],)"
      << R"( "laser": {"angle_min": -1.57, "angle_increment": 0.5, "count": 3, "range_min": 0.1,)"
      << R"( "range_max": 10, "T_robot_laser": [0.24, 0, 0]}})"
      << "\n%%\nindex,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n0,0,0,0,0,0,0,0\n1,0.1,0.03,"
         "0,"
         "0.01,,,\n%%\nindex,time_s,ranges...\n0,0,1.5,2,0\n1,0.1,1.4,2.1,inf\n";
  return 0;
}
