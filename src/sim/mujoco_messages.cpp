#include "sim/mujoco_messages.hpp"

#include "retrace/common/log.hpp"

#include <mujoco/mujoco.h>

#include <mutex>
#include <string>

namespace retrace::sim {
namespace {

// MuJoCo requires the error handler not to return; unwinding out of it ends the failed call.
void on_mujoco_error(const char* message) {
  throw MujocoError(std::string("simulator (MuJoCo) error: ") + (message ? message : "unknown"));
}

void on_mujoco_warning(const char* message) {
  log().warn("simulator (MuJoCo) warning: {}", message ? message : "unknown");
}

}  // namespace

void route_mujoco_messages() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = on_mujoco_error;
    mju_user_warning = on_mujoco_warning;
  });
}

}  // namespace retrace::sim
