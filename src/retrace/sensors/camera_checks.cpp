#include "retrace/sensors/camera_checks.hpp"

#include <opencv2/imgproc.hpp>

namespace retrace {

double image_structure(const cv::Mat& grey) {
  if (grey.empty()) return 0;
  cv::Mat thumb;
  cv::resize(grey, thumb, cv::Size(40, 30), 0, 0, cv::INTER_AREA);
  cv::Scalar mean, sd;
  cv::meanStdDev(thumb, mean, sd);
  return sd[0];
}

}  // namespace retrace
