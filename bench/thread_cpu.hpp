#pragma once
// Per-step timing for the benchmarks that time stages themselves.
#include <ctime>

namespace retrace::bench {

/// This thread's CPU time in ms: unlike the wall clock, not inflated when other processes take
/// the core mid-step (the machine is shared).
inline double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

}  // namespace retrace::bench
