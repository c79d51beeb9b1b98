#pragma once
#include "retrace/geometry/se3.hpp"

#include <cmath>
#include <optional>

namespace retrace {

/// Pinhole intrinsics of a rectified camera (no distortion).
struct PinholeCamera {
  int width = 640;
  int height = 480;
  double fx = 500, fy = 500, cx = 320, cy = 240;

  /// Pixel of a camera-frame point, or nothing when it is behind the camera.
  std::optional<Vec2> project(const Vec3& p) const {
    if (p.z() <= 1e-6) return std::nullopt;
    return Vec2(fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy);
  }
  Vec3 backproject(const Vec2& px, double depth) const {
    return Vec3((px.x() - cx) / fx * depth, (px.y() - cy) / fy * depth, depth);
  }
  bool inside(const Vec2& px, double border = 0) const {
    return px.x() >= border && px.y() >= border && px.x() < width - border &&
           px.y() < height - border;
  }
  bool valid() const {
    return width > 0 && height > 0 && fx > 0 && fy > 0 && std::isfinite(fx) && std::isfinite(fy) &&
           std::isfinite(cx) && std::isfinite(cy);
  }
};

/// Rectified stereo pair: the right camera is displaced by `baseline` along the left camera's x.
struct StereoCamera {
  PinholeCamera left;
  double baseline = 0.12;
  /// Depth from disparity (pixels): z = fx * b / d.
  double depth_from_disparity(double d) const { return left.fx * baseline / d; }
};

}  // namespace retrace
