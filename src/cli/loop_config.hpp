#pragma once
// The closed loop's config file (`retrace sim --config`, `retrace bench --config`).
#include "retrace/repeat/controller.hpp"
#include "retrace/teach/teacher.hpp"
#include "sim/simulator.hpp"

namespace retrace::cli {

/// Config file for the closed loop: sections sim, teach, repeat (all optional).
struct LoopConfig {
  sim::SimConfig sim;
  TeachConfig teach;
  RepeatConfig repeat;
  template <class V>
  void visit(V& v) {
    v.section("sim", sim), v.section("teach", teach), v.section("repeat", repeat);
  }
};

}  // namespace retrace::cli
