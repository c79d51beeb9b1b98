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

TEST(Map, ExperiencesSurviveSaveAndLoadAndABoundedMapKeepsTheMostUsedFrames) {
  const test::ScratchDir dir("map_experiences");
  Map m = synthetic_map(6, 50, 5);  // one unlabelled expanded frame on keyframe 2
  const KeyframeId k2 = m.keyframes()[2].id, k4 = m.keyframes()[4].id;
  const FeatureSet& f = m.keyframes()[0].features;
  // A repeat that expands nothing leaves no experience behind.
  m.begin_experience("dawn run", "06:00");
  EXPECT_TRUE(m.experiences().empty());
  const uint32_t dusk = m.begin_experience("dusk run", "18:00");
  m.attach_expanded(k2, Pose2{0.2, 0, 0}.to_se3(), f);
  m.attach_expanded(k2, Pose2{0.3, 0, 0}.to_se3(), f);
  const uint32_t night = m.begin_experience("night run", "02:00");
  m.attach_expanded(k2, Pose2{0.4, 0, 0}.to_se3(), f);
  m.attach_expanded(k4, Pose2{0.1, 0, 0}.to_se3(), f);
  ASSERT_EQ(m.experiences().size(), 2u);
  EXPECT_EQ(m.experiences()[0].label, "dusk run");
  EXPECT_EQ(m.expanded_of(dusk), 2u);
  EXPECT_EQ(m.expanded_of(night), 2u);
  EXPECT_EQ(m.expanded_of(kUnlabelledExperience), 1u);
  // The second dusk frame keeps matching; the first night frame once.
  const auto& e2 = m.at(k2).expanded;
  for (int i = 0; i < 3; ++i) m.count_use(k2, e2[2].id);
  m.count_use(k2, e2[3].id);

  m.save(dir / "a.rmap");
  const Map loaded = Map::load(dir / "a.rmap");
  ASSERT_EQ(loaded.experiences().size(), 2u);
  EXPECT_EQ(loaded.experiences()[1].label, "night run");
  EXPECT_EQ(loaded.experiences()[1].when, "02:00");
  ASSERT_EQ(loaded.at(k2).expanded.size(), 4u);
  EXPECT_EQ(loaded.at(k2).expanded[2].uses, 3u);
  EXPECT_EQ(loaded.at(k2).expanded[2].experience, dusk);
  loaded.save(dir / "b.rmap");
  EXPECT_EQ(bytes(dir / "a.rmap"), bytes(dir / "b.rmap"));

  // Bounded to 2 per keyframe: keyframe 2 keeps its two used frames (dusk's second, night's
  // first) in their order; keyframe 4 is within the cap. Unlabelled and dusk's first go.
  Map bounded = loaded;
  EXPECT_EQ(bounded.prune_expanded(2), 2u);
  ASSERT_EQ(bounded.at(k2).expanded.size(), 2u);
  EXPECT_EQ(bounded.at(k2).expanded[0].id, loaded.at(k2).expanded[2].id);
  EXPECT_EQ(bounded.at(k2).expanded[1].id, loaded.at(k2).expanded[3].id);
  EXPECT_EQ(bounded.at(k4).expanded.size(), 1u);
  // Among frames never used, the newer experience stays.
  Map one = loaded;
  one.attach_expanded(k4, Pose2{0.2, 0, 0}.to_se3(), f, dusk);  // newer frame, older experience
  one.prune_expanded(1);
  EXPECT_EQ(one.at(k2).expanded[0].uses, 3u);
  EXPECT_EQ(one.at(k4).expanded[0].experience, night);
  // Dusk has frames left in `bounded`; with a cap of 0 every experience is forgotten.
  Map none = loaded;
  none.prune_expanded(0);
  EXPECT_TRUE(none.experiences().empty());
  EXPECT_EQ(none.stats().expanded_frames, 0u);
  // A map without experiences is still written as the earlier versions were.
  none.save(dir / "c.rmap");
  const auto c = bytes(dir / "c.rmap");
  ASSERT_GT(c.size(), 12u);
  EXPECT_EQ(c[8], 1);
}

// A repeat not to be trusted is forgotten whole: its frames on every keyframe and its entry,
// and nothing of the experiences before it.
TEST(Map, ForgettingAnExperienceRemovesItsFramesAndKeepsTheOthers) {
  Map m = synthetic_map(6, 50, 5);  // one unlabelled expanded frame on keyframe 2
  const KeyframeId k2 = m.keyframes()[2].id, k4 = m.keyframes()[4].id;
  const FeatureSet& f = m.keyframes()[0].features;
  EXPECT_FALSE(m.current_experience());
  const uint32_t dusk = m.begin_experience("dusk run", "18:00");
  m.attach_expanded(k2, Pose2{0.2, 0, 0}.to_se3(), f);
  m.count_use(k2, m.at(k2).expanded.back().id);
  const uint32_t night = m.begin_experience("night run", "02:00");
  EXPECT_EQ(m.current_experience(), night);
  m.attach_expanded(k2, Pose2{0.4, 0, 0}.to_se3(), f);
  m.attach_expanded(k4, Pose2{0.1, 0, 0}.to_se3(), f);
  m.attach_expanded(k4, Pose2{0.3, 0, 0}.to_se3(), f);
  EXPECT_EQ(m.forget_experience(night), 3u);
  ASSERT_EQ(m.experiences().size(), 1u);
  EXPECT_EQ(m.experiences()[0].id, dusk);
  ASSERT_EQ(m.at(k2).expanded.size(), 2u);  // the unlabelled frame and dusk's
  EXPECT_EQ(m.at(k2).expanded[1].experience, dusk);
  EXPECT_EQ(m.at(k2).expanded[1].uses, 1u);
  EXPECT_TRUE(m.at(k4).expanded.empty());
  EXPECT_EQ(m.forget_experience(night), 0u);  // twice: nothing more
  EXPECT_EQ(m.stats().expanded_frames, 2u);
}

TEST(Map, AnExpandedFrameOfAnExperienceTheFileDoesNotListIsRefused) {
  const test::ScratchDir dir("map_experiences_bad");
  Map m = synthetic_map(4, 20, 6);
  m.begin_experience("run", "");
  m.attach_expanded(m.keyframes()[1].id, SE3::Identity(), m.keyframes()[1].features);
  m.attach_expanded(m.keyframes()[1].id, SE3::Identity(), m.keyframes()[1].features, 7);
  m.save(dir / "bad.rmap");
  try {
    Map::load(dir / "bad.rmap");
    FAIL() << "loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown experience 7"), std::string::npos) << e.what();
  }
}

// A repeat reads the robot's pose through the camera's taught mount: a mount that moved (a
// camera remounted, a wrong TF) is named with both, within the tolerance it is not.
TEST(Map, ACameraMountedElsewhereThanTaughtIsNamedWithinTheToleranceNot) {
  SE3 taught = SE3::Identity();
  taught.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // camera z forward = robot x
  taught.translation() = Vec3(0.2, 0.0, 0.4);
  const Map map(PinholeCamera{}, taught);
  EXPECT_EQ(camera_mount_difference(map, taught), "");
  SE3 nudged = taught;  // recalibrated: 1 cm and 1 degree
  nudged.translation().x() += 0.01;
  nudged.linear() = nudged.linear() * Eigen::AngleAxisd(M_PI / 180, Vec3::UnitY()).matrix();
  EXPECT_EQ(camera_mount_difference(map, nudged), "");
  SE3 turned = taught;  // turned 5 degrees about the robot's vertical
  turned.linear() = Eigen::AngleAxisd(5 * M_PI / 180, Vec3::UnitZ()).matrix() * taught.linear();
  const std::string t = camera_mount_difference(map, turned);
  EXPECT_NE(t.find("5.0 deg"), std::string::npos) << t;
  SE3 moved = taught;  // 10 cm further back
  moved.translation().x() -= 0.1;
  const std::string m = camera_mount_difference(map, moved);
  EXPECT_NE(m.find("0.100 m"), std::string::npos) << m;
  EXPECT_NE(m.find("(0.200, 0.000, 0.400)"), std::string::npos) << m;
  EXPECT_EQ(camera_mount_difference(map, moved, 0.2, 2.0), "");  // a wider tolerance
  SE3 broken = taught;
  broken.translation().y() = NAN;
  EXPECT_NE(camera_mount_difference(map, broken), "");
}
