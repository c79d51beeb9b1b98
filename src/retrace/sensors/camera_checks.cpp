#include "retrace/sensors/camera_checks.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace retrace {

double image_structure(const cv::Mat& grey) {
  if (grey.empty()) return 0;
  cv::Mat thumb;
  cv::resize(grey, thumb, cv::Size(40, 30), 0, 0, cv::INTER_AREA);
  cv::Scalar mean, sd;
  cv::meanStdDev(thumb, mean, sd);
  return sd[0];
}

double near_fraction_in_view(const LaserScan& scan, const LaserGeometry& laser,
                             const SE3& T_robot_camera, const PinholeCamera& camera,
                             double near_m) {
  if (static_cast<int>(scan.ranges.size()) != laser.count || camera.fx <= 0) return 0;
  const SE3 T_c_r = T_robot_camera.inverse();
  const SE3 T_r_l = laser.T_robot_laser.to_se3();
  const double height = T_robot_camera.translation().z();  // beams taken at the camera's height
  int in_view = 0, near = 0;
  for (int i = 0; i < laser.count; ++i) {
    const double r = scan.ranges[static_cast<size_t>(i)];
    const Beam b = classify_beam(r, laser);
    if (b == Beam::Unknown) continue;
    const double a = laser.angle_min + i * laser.angle_increment;
    const double d = b == Beam::Return     ? r
                     : b == Beam::TooClose ? laser.range_min
                                           : laser.range_max;
    Vec3 p_r = T_r_l * Vec3(d * std::cos(a), d * std::sin(a), 0);
    p_r.z() = height;
    const Vec3 p_c = T_c_r * p_r;
    const auto px = camera.project(p_c);  // within the image's columns: in the view
    if (!px || px->x() < 0 || px->x() > camera.width) continue;
    ++in_view;
    if (b != Beam::NoReturn && p_c.norm() < near_m) ++near;
  }
  return in_view == 0 ? 0 : static_cast<double>(near) / in_view;
}

}  // namespace retrace
