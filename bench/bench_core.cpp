// Speed and size targets of the core (figures quoted in docs/evaluation.md).
#include "retrace/bow/database.hpp"
#include "retrace/bow/vocabulary.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/map/map.hpp"
#include "retrace/pnp/pnp.hpp"
#include "retrace/repeat/distance_transform.hpp"

#include <benchmark/benchmark.h>
#include <unistd.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <random>

using namespace retrace;
namespace fs = std::filesystem;

namespace {

/// A 640x480 image: a real one (rtabmap-loops, resized) when the shared data is there, else a
/// synthetic textured image.
cv::Mat test_image() {
  const fs::path real = fs::path(RETRACE_SHARED_DATA) / "rtabmap-loops" / "20.jpg";
  cv::Mat img = cv::imread(real.string(), cv::IMREAD_GRAYSCALE);
  if (img.empty()) {
    img = cv::Mat(480, 640, CV_8UC1);
    cv::RNG rng(1);
    rng.fill(img, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(img, img, cv::Size(7, 7), 2.0);
  }
  cv::resize(img, img, cv::Size(640, 480));
  return img;
}

std::vector<Descriptor> random_descriptors(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Descriptor> d(n);
  for (auto& x : d) x = {rng(), rng(), rng(), rng()};
  return d;
}

/// Descriptors with cluster structure (like real ones): noisy copies of random centres.
std::vector<std::vector<Descriptor>> structured_images(int images, int per, uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto centres = random_descriptors(20000, seed + 1);
  std::vector<std::vector<Descriptor>> out(images);
  for (auto& img : out)
    for (int i = 0; i < per; ++i) {
      Descriptor d = centres[rng() % centres.size()];
      for (int b = 0; b < 20; ++b) d[rng() % 4] ^= uint64_t{1} << (rng() % 64);
      img.push_back(d);
    }
  return out;
}

const Vocabulary& big_vocabulary() {
  // ~10^5 words: k = 10, L = 5 trained on 300k structured descriptors.
  static const Vocabulary v = [] {
    VocabularyParams p;
    p.branching = 10, p.depth = 5, p.iterations = 3;
    return Vocabulary::train(structured_images(300, 1000, 7), p);
  }();
  return v;
}

/// A file in the temporary directory, named per process (parallel runs never share one), removed
/// when the object goes.
struct BenchFile {
  BenchFile(const std::string& stem, const std::string& ext)
      : path(fs::temp_directory_path() / (stem + "_" + std::to_string(getpid()) + ext)) {}
  ~BenchFile() {
    std::error_code ec;
    fs::remove(path, ec);
  }
  BenchFile(const BenchFile&) = delete;
  BenchFile& operator=(const BenchFile&) = delete;
  fs::path path;
};

const fs::path& big_vocabulary_file() {
  static const BenchFile f("retrace_bench_vocab", ".rvoc");
  static const bool saved = (big_vocabulary().save(f.path), true);
  (void)saved;
  return f.path;
}

}  // namespace

static void BM_Frontend640x480(benchmark::State& state) {
  const cv::Mat img = test_image();
  FrontendConfig cfg;
  cfg.pyramid_levels = static_cast<int>(state.range(0));
  Frontend fe(cfg);
  size_t n = 0;
  for (auto _ : state) n = fe.extract(img).size();
  state.counters["features"] = static_cast<double>(n);
}
BENCHMARK(BM_Frontend640x480)->Arg(1)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond);

static void BM_BowTransform1000(benchmark::State& state) {
  const Vocabulary& voc = big_vocabulary();
  const auto d = structured_images(1, 1000, 99).front();
  for (auto _ : state) benchmark::DoNotOptimize(voc.transform(d));
  state.counters["words"] = static_cast<double>(voc.size());
}
BENCHMARK(BM_BowTransform1000)->Unit(benchmark::kMillisecond);

static void BM_BowQuery10000(benchmark::State& state) {
  const Vocabulary& voc = big_vocabulary();
  BowDatabase db(&voc);
  const auto imgs = structured_images(10000, 300, 5);
  for (const auto& img : imgs) db.add(voc.transform(img));
  const BowVector q = voc.transform(structured_images(1, 1000, 77).front());
  for (auto _ : state) benchmark::DoNotOptimize(db.query(q));
  state.counters["entries"] = static_cast<double>(db.size());
}
BENCHMARK(BM_BowQuery10000)->Unit(benchmark::kMillisecond);

static void BM_VocabularyLoad(benchmark::State& state) {
  const fs::path& f = big_vocabulary_file();
  size_t words = 0;
  for (auto _ : state) words = Vocabulary::load(f).size();
  state.counters["words"] = static_cast<double>(words);
}
BENCHMARK(BM_VocabularyLoad)->Unit(benchmark::kMillisecond);

static void BM_MapLoad1000Keyframes(benchmark::State& state) {
  const BenchFile file("retrace_bench_map", ".rmap");
  const fs::path& f = file.path;
  {
    PinholeCamera K;
    Map m(K, SE3::Identity());
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<float> u(-1, 1);
    for (int i = 0; i < 1000; ++i) {
      Keyframe k;
      k.T_prev_this.translation() = Vec3(0, 0, 0.85);
      for (int n = 0; n < 950; ++n) {  // the office map's points per clustered keyframe
        const Eigen::Vector3f p(u(rng) * 2, u(rng), 3 + 2 * u(rng));
        k.features.points.push_back(p);
        k.features.pixels.emplace_back(500 * p.x() / p.z() + 320, 500 * p.y() / p.z() + 240);
        k.features.descriptors.push_back({rng(), rng(), rng(), rng()});
      }
      m.add(std::move(k));
    }
    m.save(f);
  }
  for (auto _ : state) benchmark::DoNotOptimize(Map::load(f).size());
  state.counters["MB"] = static_cast<double>(fs::file_size(f)) / 1e6;
}
BENCHMARK(BM_MapLoad1000Keyframes)->Unit(benchmark::kMillisecond);

static void BM_Pnp300Points(benchmark::State& state) {
  PinholeCamera K;
  K.fx = K.fy = 460, K.cx = 319.5, K.cy = 239.5;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  SE3 T = Pose2{0.1, 0.05, 0.05}.to_se3();
  std::vector<Vec3> P;
  std::vector<Vec2> U;
  while (P.size() < 300) {
    const Vec3 p(u(rng) * 3, u(rng), 4 + u(rng));
    if (auto px = K.project(T * p)) P.push_back(p), U.push_back(*px);
  }
  for (auto _ : state) benchmark::DoNotOptimize(solve_pnp(P, U, K));
}
BENCHMARK(BM_Pnp300Points)->Unit(benchmark::kMillisecond);

// The local planner's clearance map: the chamfer distance transform of its 160 x 160 grid (8 m
// at 5 cm) with a laser scan's worth of obstacle cells, once per repeat step.
static void BM_DistanceTransformPlannerGrid(benchmark::State& state) {
  const int n = 160;
  std::vector<float> cells(static_cast<size_t>(n) * n, 1.0f);
  std::mt19937 rng(3);
  for (int k = 0; k < 400; ++k) cells[rng() % cells.size()] = 0.0f;
  std::vector<float> work;
  for (auto _ : state) {
    work = cells;
    distance_transform(work, n, 0.05f);
    benchmark::DoNotOptimize(work.data());
  }
}
BENCHMARK(BM_DistanceTransformPlannerGrid)->Unit(benchmark::kMicrosecond);
