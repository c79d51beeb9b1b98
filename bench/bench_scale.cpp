// Per-frame cost along one long route, for our localiser and for the BVTR baseline, over the
// frames of a drive through the repeat world (`retrace sim record SCENARIO --world repeat`):
//   RETRACE_BENCH_TEACH_RUN=TEACH RETRACE_BENCH_MAP=MAP RETRACE_BENCH_REPEAT_RUN=DRIVE
//   retrace_bench --benchmark_filter=AlongRoute
// TEACH is the teach recording (BVTR keeps its own keyframes from it), MAP our map taught on it.
// Counters: median thread CPU time per frame in the first, middle and last tenth of the drive
// (and in each tenth),
// and the share of frames localised (ours) or recognised (BVTR, best correlation >= threshold).
// Skipped when the variables are not set.
#include "baselines/bvtr/bvtr.hpp"
#include "retrace/bow/vocabulary.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/map/map.hpp"
#include "retrace/repeat/route_localizer.hpp"
#include "thread_cpu.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

using namespace retrace;
using retrace::bench::thread_cpu_ms;
namespace fs = std::filesystem;

namespace {

/// Medians of the first, middle and last tenth of per-frame times, as counters.
void tenths(benchmark::State& state, const std::vector<double>& ms) {
  const size_t n = ms.size(), t = std::max<size_t>(1, n / 10);
  auto part = [&](size_t from) {
    return stats::median({ms.begin() + static_cast<std::ptrdiff_t>(std::min(from, n)),
                          ms.begin() + static_cast<std::ptrdiff_t>(std::min(from + t, n))},
                         0);
  };
  state.counters["start_ms"] = part(0);
  state.counters["middle_ms"] = part(n / 2 - t / 2);
  state.counters["end_ms"] = part(n - t);
  for (size_t k = 0; k < 10; ++k)  // every tenth of the route, for time against route length
    state.counters["tenth" + std::to_string(k + 1) + "_ms"] = part(k * n / 10);
  state.counters["frames"] = static_cast<double>(n);
}

const char* env_or_skip(benchmark::State& state, const char* name) {
  const char* v = std::getenv(name);
  if (!v) state.SkipWithError((std::string(name) + " not set (see bench_scale.cpp)").c_str());
  return v;
}

}  // namespace

// Our localisation only (the frontend is timed apart: its cost does not depend on the map),
// predicted from the last match and odometry as the Repeater predicts.
static void BM_OursAlongRoute(benchmark::State& state) {
  const char* map_env = env_or_skip(state, "RETRACE_BENCH_MAP");
  const char* run_env = map_env ? env_or_skip(state, "RETRACE_BENCH_REPEAT_RUN") : nullptr;
  if (!run_env) return;
  cv::setNumThreads(1);
  const RunDir run{fs::path(run_env)};
  const Map map = Map::load(map_env);
  const Vocabulary voc =
      Vocabulary::load(fs::path(RETRACE_SOURCE_DIR) / "data" / "vocab" / "default.rvoc");
  const Frontend frontend;
  const SE3& T_r_c = map.T_robot_camera();
  std::vector<double> ms;
  int localised = 0;
  for (auto _ : state) {
    RouteLocalizer route(map, voc);
    for (size_t i = 0; i < run.frames().size(); ++i) {
      const FrameFeatures f = frontend.extract(run.left(static_cast<int>(i)));
      const SE3 T_o_c = run.frames()[i].odom.to_se3() * T_r_c;
      const double c0 = thread_cpu_ms();
      const auto l = route.localize(f, T_o_c);
      ms.push_back(thread_cpu_ms() - c0);
      localised += l.has_value();
    }
  }
  tenths(state, ms);
  state.counters["keyframes"] = static_cast<double>(map.size());
  state.counters["localised"] = localised / static_cast<double>(ms.size());
}
BENCHMARK(BM_OursAlongRoute)->Iterations(1)->Unit(benchmark::kMillisecond);

// BVTR's whole step (image preparation, shift correlations against the nearest teach images,
// goal chaining), its keyframes taken from the teach recording at its own spacing.
static void BM_BvtrAlongRoute(benchmark::State& state) {
  const char* teach_env = env_or_skip(state, "RETRACE_BENCH_TEACH_RUN");
  const char* run_env = teach_env ? env_or_skip(state, "RETRACE_BENCH_REPEAT_RUN") : nullptr;
  if (!run_env) return;
  cv::setNumThreads(1);
  const RunDir teach{fs::path(teach_env)}, run{fs::path(run_env)};
  bvtr::Teacher teacher;
  const auto& tf = teach.frames();
  for (size_t i = 0; i < tf.size(); ++i)
    if (tf[i].odom.finite() && (i + 1 == tf.size() || teacher.wants_keyframe(tf[i].odom))) {
      if (i + 1 == tf.size())
        teacher.add_final(teach.left(static_cast<int>(i)), tf[i].odom);
      else
        teacher.add(teach.left(static_cast<int>(i)), tf[i].odom);
    }
  const size_t keyframes = teacher.keyframes().size();
  const auto& cam = run.calibration().stereo.left;
  const double fov = 2 * std::atan(cam.width / (2 * cam.fx));
  std::vector<double> ms;
  int recognised = 0;
  const bvtr::BvtrConfig cfg;
  for (auto _ : state) {
    bvtr::Repeater rep(teacher.finish(), fov, cfg);
    for (size_t i = 0; i < run.frames().size() && !rep.finished(); ++i) {
      const cv::Mat img = run.left(static_cast<int>(i));
      const double c0 = thread_cpu_ms();
      const bvtr::StepInfo info = rep.update(img, run.frames()[i].odom);
      ms.push_back(thread_cpu_ms() - c0);
      recognised += info.correlation >= cfg.recognition_threshold;
    }
  }
  tenths(state, ms);
  state.counters["keyframes"] = static_cast<double>(keyframes);
  state.counters["recognised"] = recognised / static_cast<double>(std::max<size_t>(1, ms.size()));
}
BENCHMARK(BM_BvtrAlongRoute)->Iterations(1)->Unit(benchmark::kMillisecond);
