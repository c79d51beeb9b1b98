#include "sim/renderer.hpp"

#include "sim/mujoco_messages.hpp"

#include <EGL/egl.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace retrace::sim {

namespace {
std::string egl_error() {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%04x", eglGetError());
  return buf;
}
}  // namespace

Renderer::Renderer(const mjModel* model, int width, int height) : width_(width), height_(height) {
  // Mesa needs a platform without a window system; keep a user's explicit choice.
  setenv("EGL_PLATFORM", "surfaceless", 0);
  route_mujoco_messages();
  EGLDisplay dpy = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  EGLint major = 0, minor = 0;
  if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, &major, &minor))
    throw RenderError(
        "no EGL display available (EGL error " + egl_error() +
        "); install libegl-mesa0 and libgl1-mesa-dri, or set EGL_PLATFORM=surfaceless");
  const EGLint attribs[] = {EGL_SURFACE_TYPE,
                            EGL_PBUFFER_BIT,
                            EGL_RENDERABLE_TYPE,
                            EGL_OPENGL_BIT,
                            EGL_RED_SIZE,
                            8,
                            EGL_GREEN_SIZE,
                            8,
                            EGL_BLUE_SIZE,
                            8,
                            EGL_DEPTH_SIZE,
                            24,
                            EGL_NONE};
  EGLConfig cfg;
  EGLint n = 0;
  if (!eglChooseConfig(dpy, attribs, &cfg, 1, &n) || n < 1)
    throw RenderError("no suitable EGL config for offscreen OpenGL rendering");
  if (!eglBindAPI(EGL_OPENGL_API)) throw RenderError("EGL cannot bind the OpenGL API");
  EGLContext ctx = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, nullptr);
  if (ctx == EGL_NO_CONTEXT)
    throw RenderError("cannot create an EGL context (" + egl_error() + ")");
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx))
    throw RenderError("cannot make the EGL context current (" + egl_error() + ")");
  display_ = dpy;
  context_ = ctx;
  mjv_defaultScene(&scene_);
  mjv_defaultCamera(&camera_);
  mjv_defaultOption(&option_);
  mjr_defaultContext(&context_mj_);
  try {
    // Room for every geom of the model (and the few decorative ones MuJoCo adds): a fixed
    // buffer silently drops the geoms beyond it, which in a long world are whole corridors.
    mjv_makeScene(model, &scene_, model->ngeom + 1000);
    mjr_makeContext(model, &context_mj_, mjFONTSCALE_100);
    mjr_setBuffer(mjFB_OFFSCREEN, &context_mj_);
    if (context_mj_.offWidth < width || context_mj_.offHeight < height)
      throw RenderError("offscreen buffer smaller than the requested image");
  } catch (...) {
    release();  // the destructor does not run for a constructor that throws
    throw;
  }
}

Renderer::~Renderer() {
  release();
}

void Renderer::release() {
  mjr_freeContext(&context_mj_);
  mjv_freeScene(&scene_);
  auto dpy = static_cast<EGLDisplay>(display_);
  eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(dpy, static_cast<EGLContext>(context_));
}

void Renderer::cull_far_geoms() {
  // Drawing costs per geom, and a long route has thousands; what lies this far off is a few
  // pixels at most (and nothing of the built-in worlds, which are smaller). The floor and
  // ceiling planes are one geom each whose size spans the world: never culled.
  constexpr float kRenderDistance = 60.0f;
  const float* eye = scene_.camera[0].pos;
  int kept = 0;
  for (int i = 0; i < scene_.ngeom; ++i) {
    const mjvGeom& g = scene_.geoms[i];
    const float dx = g.pos[0] - eye[0], dy = g.pos[1] - eye[1], dz = g.pos[2] - eye[2];
    const float reach =
        std::sqrt(g.size[0] * g.size[0] + g.size[1] * g.size[1] + g.size[2] * g.size[2]);
    if (g.type == mjGEOM_PLANE || std::sqrt(dx * dx + dy * dy + dz * dz) - reach < kRenderDistance)
      scene_.geoms[kept++] = g;
  }
  scene_.ngeom = kept;
}

cv::Mat Renderer::render(const mjModel* m, mjData* d, int camera_id, cv::Mat* depth) {
  eglMakeCurrent(static_cast<EGLDisplay>(display_), EGL_NO_SURFACE, EGL_NO_SURFACE,
                 static_cast<EGLContext>(context_));
  camera_.type = mjCAMERA_FIXED;
  camera_.fixedcamid = camera_id;
  mjv_updateScene(m, d, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  cull_far_geoms();
  const mjrRect vp{0, 0, width_, height_};
  mjr_render(vp, &scene_, &context_mj_);
  cv::Mat rgb(height_, width_, CV_8UC3);
  std::vector<float> z;
  if (depth) z.resize(static_cast<size_t>(width_) * height_);
  mjr_readPixels(rgb.data, depth ? z.data() : nullptr, vp, &context_mj_);
  cv::Mat out;
  cv::flip(rgb, out, 0);  // OpenGL rows run bottom-up
  cv::cvtColor(out, out, cv::COLOR_RGB2BGR);
  if (depth) {
    // Linearise the depth buffer: z = near / (1 - d (1 - near/far)).
    const double extent = m->stat.extent;
    const double znear = m->vis.map.znear * extent, zfar = m->vis.map.zfar * extent;
    cv::Mat zb(height_, width_, CV_32F, z.data());
    cv::Mat lin(height_, width_, CV_32F);
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) {
        const double dv = zb.at<float>(y, x);
        lin.at<float>(y, x) = static_cast<float>(znear / (1.0 - dv * (1.0 - znear / zfar)));
      }
    cv::flip(lin, *depth, 0);
  }
  return out;
}

}  // namespace retrace::sim
