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
      cfg_(std::move(cfg)),
      frontend_(cfg_.frontend),
      route_(map, voc, cfg_.localizer),
      expander_(map, camera, {cfg_.expansion_spacing_m, cfg_.expansion_min_features}),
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
    if (cfg_.expand_map && prev) expander_.keep(f, frontend_, in.left, in.right, in.depth, T_o_c);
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
      stats_.expanded_frames += expander_.attach(*prev, T_o_c_prev, *loc, route_);
    else
      expander_.drop();
  }
  return loc;
}

}  // namespace retrace
