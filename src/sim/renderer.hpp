#pragma once
// Headless offscreen rendering of MuJoCo cameras through EGL (Mesa's software renderer works; no
// display or GPU needed).
#include <mujoco/mujoco.h>
#include <opencv2/core.hpp>

#include <stdexcept>

namespace retrace::sim {

class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Renderer {
 public:
  /// Creates an EGL context and MuJoCo render context; throws RenderError with a clear message
  /// when no EGL device is available.
  Renderer(const mjModel* model, int width, int height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders fixed camera `camera_id`: 8-bit BGR image, and metric depth (CV_32F) when asked.
  cv::Mat render(const mjModel* m, mjData* d, int camera_id, cv::Mat* depth = nullptr);

 private:
  void release();         ///< frees the MuJoCo and EGL contexts
  void cull_far_geoms();  ///< drops the scene's geoms beyond the render distance
  int width_, height_;
  void* display_ = nullptr;
  void* context_ = nullptr;
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_mj_;
};

}  // namespace retrace::sim
