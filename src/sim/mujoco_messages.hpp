#pragma once
// MuJoCo reports fatal errors and warnings through two global callbacks. Left alone it writes
// MUJOCO_LOG.TXT into the working directory and, on an error, waits for Enter before exiting; we
// route warnings to the library's log and errors to exceptions instead.
#include "retrace/common/config.hpp"

namespace retrace::sim {

/// A fatal MuJoCo error (bad model, offscreen buffer that cannot be made, ...).
class MujocoError : public InputError {
 public:
  using InputError::InputError;
};

/// Installs the handlers (idempotent, thread-safe). Called before any MuJoCo use.
void route_mujoco_messages();

}  // namespace retrace::sim
