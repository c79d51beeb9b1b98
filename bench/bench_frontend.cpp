// The frontend against OpenCV's ORB on one real image, single thread, in the same binary so the
// ratio of the two comes from one run on one machine load.
#include "retrace/features/frontend.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>

using namespace retrace;
namespace fs = std::filesystem;

namespace {

/// rtabmap-loops/20.jpg resized to 640x480, or an empty image when the shared data is absent.
const cv::Mat& real_image() {
  static const cv::Mat img = [] {
    const fs::path file = fs::path(RETRACE_SHARED_DATA) / "rtabmap-loops" / "20.jpg";
    cv::Mat m = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
    if (!m.empty()) cv::resize(m, m, cv::Size(640, 480));
    return m;
  }();
  return img;
}

/// Both sides get one thread: OpenCV would otherwise spread some of its loops over the cores.
bool real_image_or_skip(benchmark::State& state) {
  cv::setNumThreads(1);
  if (!real_image().empty()) return true;
  state.SkipWithError("shared data missing: rtabmap-loops/20.jpg");
  return false;
}

constexpr int kFeatures = 1000;  // the frontend's default max_features

}  // namespace

// Arg: pyramid levels (1.2 apart, the frontend's default scale and ORB's).
static void BM_FrontendReal640x480(benchmark::State& state) {
  if (!real_image_or_skip(state)) return;
  FrontendConfig cfg;
  cfg.max_features = kFeatures;
  cfg.pyramid_levels = static_cast<int>(state.range(0));
  const Frontend fe(cfg);
  size_t n = 0;
  for (auto _ : state) n = fe.extract(real_image()).size();
  state.counters["features"] = static_cast<double>(n);
}
BENCHMARK(BM_FrontendReal640x480)->Arg(1)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond);

// The default 4 levels shared out over Arg threads (FrontendConfig::threads, OpenCV's pool):
// wall time, as the work runs on other threads than the one timed. On a machine with other work
// on its cores this measures the wait for them too.
static void BM_FrontendReal640x480Threads(benchmark::State& state) {
  if (!real_image_or_skip(state)) return;
  FrontendConfig cfg;
  cfg.max_features = kFeatures;
  cfg.threads = static_cast<int>(state.range(0));
  cv::setNumThreads(cfg.threads);
  const Frontend fe(cfg);
  size_t n = 0;
  for (auto _ : state) n = fe.extract(real_image()).size();
  state.counters["features"] = static_cast<double>(n);
  cv::setNumThreads(1);
}
BENCHMARK(BM_FrontendReal640x480Threads)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

static void BM_OrbReal640x480(benchmark::State& state) {
  if (!real_image_or_skip(state)) return;
  const auto orb = cv::ORB::create(kFeatures, 1.2f, static_cast<int>(state.range(0)));
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  for (auto _ : state) orb->detectAndCompute(real_image(), cv::noArray(), kps, desc);
  state.counters["features"] = static_cast<double>(kps.size());
}
BENCHMARK(BM_OrbReal640x480)->Arg(1)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond);

// ORB, default 4 levels, with OpenCV's pool at Arg threads (its own loops use what they can).
static void BM_OrbReal640x480Threads(benchmark::State& state) {
  if (!real_image_or_skip(state)) return;
  cv::setNumThreads(static_cast<int>(state.range(0)));
  const auto orb = cv::ORB::create(kFeatures, 1.2f, 4);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  for (auto _ : state) orb->detectAndCompute(real_image(), cv::noArray(), kps, desc);
  state.counters["features"] = static_cast<double>(kps.size());
  cv::setNumThreads(1);
}
BENCHMARK(BM_OrbReal640x480Threads)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

// ORB with FAST's threshold lowered to the frontend's lowest adaptive one: on a texture-poor image
// ORB's default threshold (20) finds about half the requested features; this one delivers about
// as many as the frontend does.
static void BM_OrbLowThresholdReal640x480(benchmark::State& state) {
  if (!real_image_or_skip(state)) return;
  const auto orb = cv::ORB::create(kFeatures, 1.2f, static_cast<int>(state.range(0)), 31, 0, 2,
                                   cv::ORB::HARRIS_SCORE, 31, FrontendConfig{}.min_fast_threshold);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  for (auto _ : state) orb->detectAndCompute(real_image(), cv::noArray(), kps, desc);
  state.counters["features"] = static_cast<double>(kps.size());
}
BENCHMARK(BM_OrbLowThresholdReal640x480)->Arg(4)->Unit(benchmark::kMillisecond);
