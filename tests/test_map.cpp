#include "retrace/common/config.hpp"
#include "retrace/map/map.hpp"
#include "support/scratch.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <random>

using namespace retrace;

namespace {

PinholeCamera camera() {
  PinholeCamera K;
  K.width = 640, K.height = 480, K.fx = 460, K.fy = 460, K.cx = 319.5, K.cy = 239.5;
  return K;
}

/// A small synthetic map: `n` keyframes 0.5 m apart along the camera's z axis, random features.
Map synthetic_map(int n, int features, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  Map m(camera(), Pose2{0.2, 0.06, 0}.to_se3());
  for (int i = 0; i < n; ++i) {
    Keyframe k;
    if (i > 0) k.T_prev_this.translation() = Vec3(0.02 * i, 0, 0.5);
    for (int f = 0; f < features; ++f) {
      const Eigen::Vector3f p(u(rng) * 2, u(rng), 3 + 2 * u(rng));
      k.features.points.push_back(p);
      k.features.pixels.emplace_back(460 * p.x() / p.z() + 319.5f, 460 * p.y() / p.z() + 239.5f);
      k.features.descriptors.push_back({rng(), rng(), rng(), rng()});
    }
    k.teach_odom = {0.5 * i, 0, 0};
    if (i % 3 == 0) k.teach_ground_truth = Pose2{0.5 * i, 0.01, 0};
    k.thumbnail = cv::Mat(60, 80, CV_8UC1, cv::Scalar(i));
    m.add(std::move(k));
  }
  m.set_loop(m.keyframes()[n - 1].id, LoopEdge{KeyframeId{1}, Pose2{0.1, 0.2, 0.3}.to_se3(), 42});
  m.attach_expanded(m.keyframes()[2].id, Pose2{0.1, 0, 0.05}.to_se3(), m.keyframes()[0].features);
  m.raw_keyframes = n;
  return m;
}

std::vector<char> bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST(Map, SaveLoadSaveGivesIdenticalBytes) {
  const test::ScratchDir dir("map_test");
  const Map m = synthetic_map(12, 200, 3);
  m.save(dir / "a.rmap");
  const Map loaded = Map::load(dir / "a.rmap");
  loaded.save(dir / "b.rmap");
  EXPECT_EQ(bytes(dir / "a.rmap"), bytes(dir / "b.rmap"));
  ASSERT_EQ(loaded.size(), m.size());
  EXPECT_EQ(loaded.stats().loops, 1u);
  EXPECT_EQ(loaded.stats().expanded_frames, 1u);
  // Pixels are recomputed from the points on load and agree with the originals.
  for (size_t i = 0; i < m.keyframes()[4].features.size(); ++i)
    EXPECT_LT(
        (loaded.keyframes()[4].features.pixels[i] - m.keyframes()[4].features.pixels[i]).norm(),
        1e-3);
}

TEST(Map, RelativeTransformsComposeAlongTheChain) {
  const Map m = synthetic_map(6, 10, 1);
  const SE3 T_1_4 = m.relative(KeyframeId{1}, KeyframeId{4});
  SE3 expected =
      m.keyframes()[2].T_prev_this * m.keyframes()[3].T_prev_this * m.keyframes()[4].T_prev_this;
  EXPECT_LT((T_1_4.matrix() - expected.matrix()).norm(), 1e-12);
  EXPECT_LT(
      (m.relative(KeyframeId{4}, KeyframeId{1}).matrix() - expected.inverse().matrix()).norm(),
      1e-12);
  EXPECT_EQ(m.next(KeyframeId{5}), std::nullopt);
  EXPECT_EQ(m.next(KeyframeId{2})->value, 3u);
}

TEST(Map, CorruptOrTruncatedFilesAreRejectedAndNeverReplaceAGoodOne) {
  const test::ScratchDir dir("map_corrupt");
  const Map m = synthetic_map(5, 50, 2);
  m.save(dir / "good.rmap");
  auto b = bytes(dir / "good.rmap");
  auto write = [&](const std::string& name, const std::vector<char>& data) {
    std::ofstream(dir / name, std::ios::binary)
        .write(data.data(), static_cast<std::streamsize>(data.size()));
  };
  auto flipped = b;
  flipped[flipped.size() / 3] ^= 1;
  write("flipped.rmap", flipped);
  EXPECT_THROW(Map::load(dir / "flipped.rmap"), InputError);
  write("truncated.rmap",
        std::vector<char>(b.begin(), b.begin() + static_cast<long>(b.size() / 2)));
  EXPECT_THROW(Map::load(dir / "truncated.rmap"), InputError);
  write("empty.rmap", {});
  EXPECT_THROW(Map::load(dir / "empty.rmap"), InputError);
  EXPECT_THROW(Map::load(dir / "missing.rmap"), InputError);
  // A failed save (target is a directory) leaves no partial file and the good map intact.
  std::filesystem::create_directories(dir / "is_a_dir.rmap");
  EXPECT_THROW(m.save(dir / "is_a_dir.rmap"), InputError);
  EXPECT_EQ(bytes(dir / "good.rmap"), b);
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}
