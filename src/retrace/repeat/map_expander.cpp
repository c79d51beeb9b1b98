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
  // Where the later match puts the camera now against where odometry carried the earlier one,
  // in the earlier match's camera (c0). Measured here rather than taken from the localiser, so
  // that a match made without prediction (the robot localised again after a gap, which is where
  // expansion matters most) is checked as well.
  const SE3 T_c0_o = T_o_c_prev.inverse();
  const Vec3 p_c0_now_odometry = (T_c0_o * T_o_c_now).translation();
  const Vec3 p_c0_now_seen =
      (prev.T_k_c.inverse() * map_.relative(prev.keyframe, now.keyframe) * now.T_k_c).translation();
  const Vec3 correction = p_c0_now_seen - p_c0_now_odometry;
  if (cfg_.max_correction_m > 0) {
    const double moved = correction.norm();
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
  // Each kept frame in the earlier match's keyframe (ka): from that match through odometry, its
  // position moved by its share of the correction. Only the position: the check bounds the two
  // matches' disagreement in position, not in heading, and odometry's heading over a gap is
  // better than one match's.
  const bool share = cfg_.share_correction && cfg_.max_correction_m > 0;
  const std::vector<double> shares = way_shares(T_o_c_prev, T_o_c_now);
  // Keyframes between the two matched ones; each kept frame joins the nearest (paper Sec.
  // III-C.2).
  const size_t a = map_.position(prev.keyframe), b = map_.position(now.keyframe);
  const size_t lo = std::min(a, b), hi = std::max(a, b);
  int attached = 0;
  for (size_t j = 0; j < pending_.size(); ++j) {
    Pending& p = pending_[j];
    SE3 T_c0_p = T_c0_o * p.T_o_c;
    if (share) T_c0_p.translation() += shares[j] * correction;
    const SE3 T_ka_p = prev.T_k_c * T_c0_p;
    size_t best = lo;
    double bd = 1e18;
    SE3 T_ka_best = SE3::Identity();
    for (size_t i = lo; i <= hi; ++i) {
      const SE3 T_ka_k = map_.relative(prev.keyframe, map_.keyframes()[i].id);
      const double d = (T_ka_k.translation() - T_ka_p.translation()).norm();
      if (d < bd) bd = d, best = i, T_ka_best = T_ka_k;
    }
    const KeyframeId kf = map_.keyframes()[best].id;
    const size_t e = map_.attach_expanded(kf, T_ka_best.inverse() * T_ka_p, std::move(p.features));
    route.add_expanded(kf, e);
    ++attached;
  }
  pending_.clear();
  return attached;
}

std::vector<double> MapExpander::way_shares(const SE3& T_o_c_prev, const SE3& T_o_c_now) const {
  // The way driven: from the earlier match through each kept frame to the later one.
  std::vector<double> along;
  Vec3 at = T_o_c_prev.translation();
  double d = 0;
  for (const auto& p : pending_) {
    d += (p.T_o_c.translation() - at).norm();
    at = p.T_o_c.translation();
    along.push_back(d);
  }
  const double total = d + (T_o_c_now.translation() - at).norm();
  for (double& s : along) s = total > 0 ? s / total : 0;
  return along;
}

}  // namespace retrace
