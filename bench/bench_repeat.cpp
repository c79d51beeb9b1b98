// The repeat step's stages (frontend, localisation, planning) over a recorded run, single thread.
// Needs a run directory with a laser (`retrace sim record office --out RUN`) and a map taught on
// it or on another drive of the route (`retrace teach RUN --out MAP`):
//   RETRACE_BENCH_RUN=RUN RETRACE_BENCH_MAP=MAP retrace_bench --benchmark_filter=Repeat
// Skipped when RETRACE_BENCH_RUN is not set. The map defaults to RUN/map.rmap.
#include "retrace/bow/vocabulary.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/map/map.hpp"
#include "retrace/repeat/repeater.hpp"
#include "thread_cpu.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>

using namespace retrace;
using retrace::bench::thread_cpu_ms;
namespace fs = std::filesystem;

namespace {

struct StageTimes {
  std::vector<double> total, frontend, localize, plan;
  std::vector<double> cpu;  ///< the whole step, thread CPU time
  void add(const StepTimings& t) {
    total.push_back(t.total_ms), frontend.push_back(t.frontend_ms);
    localize.push_back(t.localize_ms), plan.push_back(t.plan_ms);
  }
  void append(const StageTimes& o) {
    auto cat = [](std::vector<double>& a, const std::vector<double>& b) {
      a.insert(a.end(), b.begin(), b.end());
    };
    cat(total, o.total), cat(frontend, o.frontend), cat(localize, o.localize), cat(plan, o.plan);
    cat(cpu, o.cpu);
  }
};

/// One open-loop pass of the Repeater over the run (nothing is driven; image decoding is not
/// timed). A fresh copy of the map each pass: the repeater expands it in place.
StageTimes repeat_pass(const RunDir& run, const Map& taught, const Vocabulary& voc) {
  Map map = taught;
  Repeater rep(map, voc, run.calibration().stereo, run.calibration().laser);
  StageTimes t;
  const auto& frames = run.frames();
  for (size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].odom.finite()) continue;
    RepeatInput in;
    in.left = run.left(static_cast<int>(i));
    in.odom = frames[i].odom;
    in.scan = &run.laser(static_cast<int>(i));
    in.time_s = frames[i].time_s;
    const double c0 = thread_cpu_ms();
    t.add(rep.step(in).timings);
    t.cpu.push_back(thread_cpu_ms() - c0);
    if (is_final(rep.status())) break;
  }
  return t;
}

}  // namespace

static void BM_RepeatStepRecordedRun(benchmark::State& state) {
  const char* run_env = std::getenv("RETRACE_BENCH_RUN");
  if (!run_env) {
    state.SkipWithError("RETRACE_BENCH_RUN not set (a recorded run directory with a laser)");
    return;
  }
  cv::setNumThreads(1);
  const RunDir run{fs::path(run_env)};
  if (!run.has_laser()) {
    state.SkipWithError("the run has no laser: the repeater needs one");
    return;
  }
  const char* map_env = std::getenv("RETRACE_BENCH_MAP");
  const Map map = Map::load(map_env ? fs::path(map_env) : fs::path(run_env) / "map.rmap");
  const Vocabulary voc =
      Vocabulary::load(fs::path(RETRACE_SOURCE_DIR) / "data" / "vocab" / "default.rvoc");
  StageTimes all;
  for (auto _ : state) {
    const StageTimes t = repeat_pass(run, map, voc);
    double sum = 0;
    for (double ms : t.total) sum += ms;
    state.SetIterationTime(sum * 1e-3);
    all.append(t);
  }
  state.counters["steps"] = static_cast<double>(all.total.size());
  state.counters["step_p50_ms"] = stats::median(all.total, 0);
  state.counters["step_p99_ms"] = stats::quantile(all.total, 0.99, 0);
  state.counters["step_cpu_p50_ms"] = stats::median(all.cpu, 0);
  state.counters["step_cpu_p99_ms"] = stats::quantile(all.cpu, 0.99, 0);
  state.counters["frontend_p50_ms"] = stats::median(all.frontend, 0);
  state.counters["localise_p50_ms"] = stats::median(all.localize, 0);
  state.counters["localise_p99_ms"] = stats::quantile(all.localize, 0.99, 0);
  state.counters["plan_p50_ms"] = stats::median(all.plan, 0);
}
BENCHMARK(BM_RepeatStepRecordedRun)->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
