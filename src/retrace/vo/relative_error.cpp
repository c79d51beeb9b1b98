#include "retrace/vo/relative_error.hpp"

#include <stdexcept>

namespace retrace {

RelativeError kitti_relative_error(const std::vector<SE3>& gt, const std::vector<SE3>& est,
                                   const std::vector<double>& lengths, int step) {
  if (gt.size() != est.size())
    throw std::invalid_argument("kitti_relative_error: trajectories differ in length");
  if (step < 1) throw std::invalid_argument("kitti_relative_error: step must be >= 1");
  // Distance travelled along the ground truth up to each frame.
  std::vector<double> dist(gt.size(), 0.0);
  for (size_t i = 1; i < gt.size(); ++i)
    dist[i] = dist[i - 1] + (gt[i].translation() - gt[i - 1].translation()).norm();
  RelativeError out;
  double t_sum = 0, r_sum = 0;
  for (const double len : lengths) {
    RelativeErrorAtLength at;
    at.length_m = len;
    double t = 0, r = 0;
    for (size_t first = 0; first < gt.size(); first += static_cast<size_t>(step)) {
      // The devkit's lastFrameFromSegmentLength: the first frame beyond first + len.
      size_t last = first;
      while (last < gt.size() && dist[last] <= dist[first] + len) ++last;
      if (last >= gt.size()) continue;
      const SE3 d_gt = gt[first].inverse() * gt[last];
      const SE3 d_est = est[first].inverse() * est[last];
      const SE3 e = d_est.inverse() * d_gt;
      t += e.translation().norm() / len;
      r += rotation_angle(e) / len;
      ++at.segments;
    }
    if (at.segments == 0) continue;
    t_sum += t, r_sum += r;
    out.segments += at.segments;
    at.translation_percent = 100 * t / at.segments;
    at.rotation_deg_per_m = r / at.segments * 180 / M_PI;
    out.per_length.push_back(at);
  }
  if (out.segments > 0) {
    out.translation_percent = 100 * t_sum / out.segments;
    out.rotation_deg_per_m = r_sum / out.segments * 180 / M_PI;
  }
  return out;
}

}  // namespace retrace
