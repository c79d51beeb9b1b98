#include "retrace/repeat/repeater.hpp"

#include "retrace/common/log.hpp"

#include <algorithm>
#include <chrono>

namespace retrace {
namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Repeater::Repeater(Map& map, const Vocabulary& voc, const StereoCamera& camera,
                   const LaserGeometry& laser, RepeatConfig cfg)
    : map_(map),
      voc_(voc),
      camera_(camera),
      cfg_(std::move(cfg)),
      frontend_(cfg_.frontend),
      route_(map, voc, cfg_.localizer),
      control_(map, laser, cfg_) {
  if (map.vocabulary_checksum != 0 && map.vocabulary_checksum != voc.checksum())
    log().warn("repeat: the map was taught with another vocabulary; place recognition may suffer");
}

RepeatStats Repeater::stats() const {
  RepeatStats s = stats_;
  s.detours = control_.stats().detours;
  s.waits = control_.stats().waits;
  s.driven_m = control_.stats().driven_m;
  return s;
}

RepeatOutput Repeater::step(const RepeatInput& in) {
  const auto t0 = std::chrono::steady_clock::now();
  ++stats_.frames;
  RepeatOutput out;
  if (!is_final(control_.status()) && in.odom.finite() && in.scan) {
    const SE3 T_o_c = in.odom.to_se3() * map_.T_robot_camera();
    out.localization = localise(in, T_o_c, out.timings);
  }
  const auto tp = std::chrono::steady_clock::now();
  const ControlOutput c = control_.step(in.odom, in.scan, out.localization, in.time_s);
  out.timings.plan_ms = ms_since(tp);
  out.v = c.v, out.w = c.w, out.status = c.status, out.goals = c.goals, out.message = c.message;
  out.timings.total_ms = ms_since(t0);
  if (out.message != last_logged_) {
    log().debug("repeat t={:.1f}s: {} ({} goals)", in.time_s, out.message, out.goals);
    last_logged_ = out.message;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Localisation and map expansion.

std::optional<Localization> Repeater::localise(const RepeatInput& in, const SE3& T_o_c,
                                               StepTimings& timings) {
  if (in.left.empty() || in.left.type() != CV_8UC1) return std::nullopt;
  const auto tf = std::chrono::steady_clock::now();
  FrameFeatures f = frontend_.extract(in.left);
  timings.frontend_ms = ms_since(tf);
  const auto tl = std::chrono::steady_clock::now();
  const std::optional<Localization> prev = route_.last_match();
  const SE3 T_o_c_prev = route_.T_o_c_at_last_match();
  // Route progress bounds where we can be: never behind the passed goals, never a later pass of
  // the same place (laps).
  auto loc = route_.localize(f, T_o_c, control_.match_bounds());
  timings.localize_ms = ms_since(tl);
  if (!loc) {
    if (cfg_.expand_map && prev && !in.right.empty()) keep_unmatched(f, in, T_o_c);
    return std::nullopt;
  }
  ++stats_.localizations;
  const Vec3 moved = loc->correction.value_or(Vec3::Zero());  // 0: matched without prediction
  log().trace(
      "repeat t={:.1f}s: matched keyframe {} ({}/{} inliers, rms {:.2f} px), T_k_c t = "
      "({:.2f}, {:.2f}, {:.2f}), {:.2f} m ahead of and {:.2f} m beside the prediction",
      in.time_s, loc->keyframe.value, loc->inliers, loc->matches, loc->rms_px,
      loc->T_k_c.translation().x(), loc->T_k_c.translation().y(), loc->T_k_c.translation().z(),
      moved.z(), moved.x());
  if (cfg_.expand_map) {
    if (prev)
      attach_pending(*prev, T_o_c_prev, *loc);
    else
      pending_.clear();
  }
  return loc;
}

void Repeater::keep_unmatched(const FrameFeatures& f0, const RepeatInput& in, const SE3& T_o_c) {
  // A frame that matched nothing: keep it (with stereo 3D) until the next match places it.
  const Vec2 pos = T_o_c.translation().head<2>();
  if (last_pending_pos_ && (pos - *last_pending_pos_).norm() < cfg_.expansion_spacing_m) return;
  FrameFeatures f = f0;
  frontend_.triangulate_stereo(f, in.left, in.right, camera_);
  Pending p{T_o_c, {}};
  for (size_t i = 0; i < f.size(); ++i)
    if (f.has_point(i)) {
      p.features.pixels.emplace_back(f.keypoints[i].x, f.keypoints[i].y);
      p.features.descriptors.push_back(f.descriptors[i]);
      p.features.points.push_back(f.points[i]);
    }
  if (static_cast<int>(p.features.size()) < cfg_.expansion_min_features) return;
  pending_.push_back(std::move(p));
  last_pending_pos_ = pos;
}

void Repeater::attach_pending(const Localization& prev, const SE3& T_o_c_prev,
                              const Localization& now) {
  // Keyframes between the two matched ones, with their odometry-frame poses from the earlier
  // match; each pending frame joins the nearest (paper Sec. III-C.2).
  const size_t a = map_.position(prev.keyframe), b = map_.position(now.keyframe);
  const size_t lo = std::min(a, b), hi = std::max(a, b);
  const SE3 T_o_ka = T_o_c_prev * prev.T_k_c.inverse();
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
    route_.add_expanded(kf, e);
    ++stats_.expanded_frames;
  }
  pending_.clear();
}

}  // namespace retrace
