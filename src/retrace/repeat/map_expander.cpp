#include "retrace/repeat/map_expander.hpp"

#include "retrace/common/log.hpp"

#include <algorithm>

namespace retrace {

MapExpander::MapExpander(Map& map, const StereoCamera& camera, MapExpanderConfig cfg)
    : map_(map), camera_(camera), cfg_(cfg) {}

void MapExpander::keep(const FrameFeatures& f0, const Frontend& frontend, const cv::Mat& left,
                       const cv::Mat& right, const cv::Mat& depth, const SE3& T_o_c) {
  if (right.empty() && depth.empty()) return;
  // 3D points only from an image the size of the left one: a depth image not registered to the
  // left camera would put each feature at another pixel's depth.
  if ((!right.empty() ? right.size() : depth.size()) != left.size()) return;
  const Vec2 pos = T_o_c.translation().head<2>();
  if (last_pos_ && (pos - *last_pos_).norm() < cfg_.spacing_m) return;
  FrameFeatures f = f0;
  try {
    if (!right.empty())
      frontend.triangulate_stereo(f, left, right, camera_);
    else
      frontend.points_from_depth(f, depth, camera_.left);
  } catch (const InputError&) {
    return;  // an unusable second image: the frame is not kept, the repeat goes on
  }
  Pending p{T_o_c, {}};
  for (size_t i = 0; i < f.size(); ++i)
    if (f.has_point(i)) {
      p.features.pixels.emplace_back(f.keypoints[i].x, f.keypoints[i].y);
      p.features.descriptors.push_back(f.descriptors[i]);
      p.features.points.push_back(f.points[i]);
    }
  if (static_cast<int>(p.features.size()) < cfg_.min_features) return;
  pending_.push_back(std::move(p));
  last_pos_ = pos;
}

int MapExpander::attach(const Localization& prev, const SE3& T_o_c_prev, const Localization& now,
                        const SE3& T_o_c_now, RouteLocalizer& route) {
  if (pending_.empty()) return 0;
  if (cfg_.max_correction_m > 0) {
    // Where the earlier match and odometry put the camera now, in the later match's keyframe;
    // measured here rather than taken from the localiser, so that a match made without
    // prediction (the robot localised again after a gap, which is where expansion matters
    // most) is checked as well.
    const SE3 T_k_c_odometry =
        map_.relative(now.keyframe, prev.keyframe) * prev.T_k_c * T_o_c_prev.inverse() * T_o_c_now;
    const double moved = (T_k_c_odometry.inverse() * now.T_k_c).translation().norm();
    const double driven = (T_o_c_now.translation() - T_o_c_prev.translation()).norm();
    const double allowed = cfg_.max_correction_m + cfg_.drift_per_m * driven;
    if (moved > allowed) {
      log().debug(
          "map expansion: {} kept frames dropped: the match after them is {:.2f} m from where "
          "odometry carried the one before (at most {:.2f} m after {:.1f} m)",
          pending_.size(), moved, allowed, driven);
      dropped_disagreeing_ += static_cast<int>(pending_.size());
      pending_.clear();
      return 0;
    }
  }
  // Keyframes between the two matched ones, with their odometry-frame poses from the earlier
  // match; each kept frame joins the nearest (paper Sec. III-C.2).
  const size_t a = map_.position(prev.keyframe), b = map_.position(now.keyframe);
  const size_t lo = std::min(a, b), hi = std::max(a, b);
  const SE3 T_o_ka = T_o_c_prev * prev.T_k_c.inverse();
  int attached = 0;
  for (auto& p : pending_) {
    size_t best = lo;
    double bd = 1e18;
    SE3 T_o_best = T_o_ka;
    for (size_t i = lo; i <= hi; ++i) {
      const KeyframeId k = map_.keyframes()[i].id;
      const SE3 T_o_k = T_o_ka * map_.relative(prev.keyframe, k);
      const double d = (T_o_k.translation() - p.T_o_c.translation()).norm();
      if (d < bd) bd = d, best = i, T_o_best = T_o_k;
    }
    const KeyframeId kf = map_.keyframes()[best].id;
    const size_t e = map_.attach_expanded(kf, T_o_best.inverse() * p.T_o_c, std::move(p.features));
    route.add_expanded(kf, e);
    ++attached;
  }
  pending_.clear();
  return attached;
}

}  // namespace retrace
