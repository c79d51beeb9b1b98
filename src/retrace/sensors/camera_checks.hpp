#pragma once
// Whether a camera image shows anything at all. A covered lens, a camera in the dark or one
// blinded by the sun gives images in which no place can be recognised: the repeat must not take
// them for an unfamiliar view (driven through on odometry, paper Sec. III-C) but for a camera
// that sees nothing.
#include "retrace/geometry/camera.hpp"
#include "retrace/geometry/se3.hpp"
#include "retrace/sensors/laser.hpp"

#include <opencv2/core.hpp>

namespace retrace {

/// The standard deviation, in grey levels, of the image averaged down to a 40x30 thumbnail: the
/// scene's structure once the pixel noise is averaged away (each thumbnail cell averages 64 pixels
/// of a 320x240 image, 256 of a 640x480 one). A covered or unlit camera gives well under 1 even at
/// a high gain; the dimmest simulated night and the real recordings give several times the floor
/// used by the repeat (docs/architecture.md, "A camera that sees nothing"). An empty image: 0.
double image_structure(const cv::Mat& grey);

/// Of the laser's beams within the camera's horizontal field of view, the fraction that return
/// within `near_m` of the camera (0 when none lies within the view). A plain view with most of it
/// near is a surface close in front (a plain wall, a cart passing by the lens), not a camera that
/// sees nothing: close up, a surface fills the whole image (at 0.6 m high with a 55 degree
/// vertical view, the floor shows only beyond 1.15 m).
double near_fraction_in_view(const LaserScan& scan, const LaserGeometry& laser,
                             const SE3& T_robot_camera, const PinholeCamera& camera, double near_m);

}  // namespace retrace
