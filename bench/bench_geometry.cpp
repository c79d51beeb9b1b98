#include "retrace/geometry/se3.hpp"

#include <benchmark/benchmark.h>

static void BM_Se3Compose(benchmark::State& state) {
  retrace::SE3 a = retrace::Pose2{1, 2, 0.3}.to_se3(), b = retrace::Pose2{0.5, -1, -0.2}.to_se3();
  for (auto _ : state) {
    a = a * b;
    benchmark::DoNotOptimize(a);
  }
}
BENCHMARK(BM_Se3Compose);
