#pragma once
// Rigid transforms. Convention: T_a_b maps a point in frame b into frame a: p_a = T_a_b * p_b, and
// T_a_c = T_a_b * T_b_c. Frames: o odometry (drifts), r robot base, c camera (x right, y down,
// z forward), k keyframe camera, g goal.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace retrace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using SE3 = Eigen::Isometry3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Skew-symmetric matrix: hat(a) * b == a.cross(b).
inline Mat3 hat(const Vec3& a) {
  Mat3 m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

/// SO(3) exponential (Rodrigues).
inline Mat3 so3_exp(const Vec3& w) {
  const double th = w.norm();
  if (th < 1e-10) return Mat3::Identity() + hat(w);
  return Eigen::AngleAxisd(th, w / th).toRotationMatrix();
}

/// Left-multiplicative update used by the PnP: exp([dt, dw]) applied as (R, t) <- (dR R, dR t +
/// dt). With this parameterisation d(T p)/d(xi) = [I, -(T p)^] exactly as in the paper.
inline SE3 se3_left_update(const Vec6& xi, const SE3& T) {
  SE3 out;
  const Mat3 dR = so3_exp(xi.tail<3>());
  out.linear() = dR * T.linear();
  out.translation() = dR * T.translation() + xi.head<3>();
  return out;
}

inline double wrap_angle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

/// z of the cross product of two plane vectors: positive when b lies to the left of a.
inline double cross2d(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

/// Planar pose (x, y, yaw) of a ground robot.
struct Pose2 {
  double x = 0, y = 0, yaw = 0;
  SE3 to_se3() const {
    SE3 T = SE3::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
    T.translation() = Vec3(x, y, 0);
    return T;
  }
  static Pose2 from_se3(const SE3& T) {
    const Mat3& R = T.linear();
    return {T.translation().x(), T.translation().y(), std::atan2(R(1, 0), R(0, 0))};
  }
  bool finite() const { return std::isfinite(x) && std::isfinite(y) && std::isfinite(yaw); }
};

/// Rotation angle of a transform in radians.
inline double rotation_angle(const SE3& T) {
  return Eigen::AngleAxisd(T.linear()).angle();
}

inline bool is_finite(const SE3& T) {
  return T.matrix().allFinite();
}

}  // namespace retrace
