#include "retrace/repeat/repeater.hpp"

#include "retrace/common/log.hpp"
#include "retrace/sensors/camera_checks.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace retrace {
namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void check_descriptors(const DescriptorSettings& map, const Vocabulary& voc,
                       const FrontendConfig& frontend) {
  if (map != frontend.descriptor_settings())
    throw InputError("repeat: the map's descriptors are " + map.text() +
                     " (as taught), this repeat's frontend computes " +
                     frontend.descriptor_settings().text() +
                     ": set frontend.descriptor and frontend.describe_scale as at teach");
  voc.check_descriptor_type(frontend.descriptor, "repeat");
}

Repeater::Repeater(Map& map, const Vocabulary& voc, const StereoCamera& camera,
                   const LaserGeometry& laser, RepeatConfig cfg)
    : map_(map),
      voc_(voc),
      cfg_(std::move(cfg)),
      frontend_(cfg_.frontend),
      route_(map, voc, cfg_.localizer),
      expander_(
          map, camera,
          {cfg_.expansion_spacing_m, cfg_.expansion_min_features, cfg_.expansion_max_correction_m,
           cfg_.expansion_drift_per_m, cfg_.expansion_share_correction}),
      control_(map, laser, cfg_) {
  check_descriptors(map.descriptors, voc, cfg_.frontend);
  if (map.vocabulary_checksum != 0 && map.vocabulary_checksum != voc.checksum())
    log().warn("repeat: the map was taught with another vocabulary; place recognition may suffer");
}

double view_hidden_by(const std::vector<MovingObstacle>& movers, const SE3& T_o_c,
                      const PinholeCamera& K) {
  if (movers.empty() || K.width <= 0) return 0;
  const SE3 T_c_o = T_o_c.inverse();
  std::vector<std::pair<double, double>> spans;  // covered columns [from, to]
  for (const auto& m : movers) {
    const Vec3 p = T_c_o * Vec3(m.position_o.x(), m.position_o.y(), T_o_c.translation().z());
    const double range = std::hypot(p.x(), p.z());
    if (range <= m.radius) return 1;  // at the lens
    const double bearing = std::atan2(p.x(), p.z()), half = std::asin(m.radius / range);
    auto column = [&](double a) {
      if (a <= -M_PI / 2) return -1e9;
      if (a >= M_PI / 2) return 1e9;
      return K.cx + K.fx * std::tan(a);
    };
    const double from = std::max(0.0, column(bearing - half));
    const double to = std::min(static_cast<double>(K.width), column(bearing + half));
    if (to > from && p.z() > 0) spans.emplace_back(from, to);
  }
  std::sort(spans.begin(), spans.end());
  double covered = 0, end = 0;
  for (const auto& [from, to] : spans) {
    covered += std::max(0.0, to - std::max(from, end));
    end = std::max(end, to);
  }
  return covered / K.width;
}

RepeatStats Repeater::stats() const {
  RepeatStats s = stats_;
  s.detours = control_.stats().detours;
  s.waits = control_.stats().waits;
  s.driven_m = control_.stats().driven_m;
  s.longest_unmatched_m = control_.stats().longest_unmatched_m;
  return s;
}

RepeatOutput Repeater::step(const RepeatInput& in) {
  const auto t0 = std::chrono::steady_clock::now();
  ++stats_.frames;
  RepeatOutput out;
  const std::string blank = blank_camera(in);
  if (blank.empty() && !is_final(control_.status()) && in.odom.finite() && in.scan) {
    const SE3 T_o_c = in.odom.to_se3() * map_.T_robot_camera();
    out.localization = localize(in, T_o_c, out.timings);
  }
  const auto tp = std::chrono::steady_clock::now();
  const bool stand = !blank.empty() && cfg_.blank_image_timeout_s > 0 &&
                     in.time_s - blank_since_ >= cfg_.blank_image_timeout_s;
  if (stand != standing_blind_) {  // said once when it starts and once when it ends
    if (stand)
      log().warn("repeat t={:.1f}s: {}", in.time_s, blank);
    else
      log().info("repeat t={:.1f}s: the camera shows the scene again: going on", in.time_s);
    standing_blind_ = stand;
  }
  const ControlOutput c =
      stand ? control_.stand(in.time_s, blank)
            : control_.step(in.odom, in.scan, out.localization, in.time_s, in.scan_odom);
  out.timings.plan_ms = ms_since(tp);
  out.v = c.v, out.w = c.w, out.status = c.status, out.goals = c.goals, out.message = c.message;
  out.timings.total_ms = ms_since(t0);
  if (out.message != last_logged_) {
    log().debug("repeat t={:.1f}s: {} ({} goals)", in.time_s, out.message, out.goals);
    last_logged_ = out.message;
  }
  return out;
}

std::string Repeater::blank_camera(const RepeatInput& in) {
  if (in.left.empty()) return {};  // no image this cycle: the caller's watchdog judges that
  const double structure = image_structure(in.left);
  if (structure >= cfg_.blank_image_structure) {
    blank_since_ = -1;
    return {};
  }
  // A surface close in front fills the view, and a plain one (a wall, a cart passing by the lens)
  // is plain close up: what the laser sees near explains it.
  if (in.scan && near_fraction_in_view(*in.scan, control_.laser(), map_.T_robot_camera(),
                                       map_.camera(), cfg_.blank_near_m) >= 0.5) {
    blank_since_ = -1;
    return {};
  }
  ++stats_.blank_frames;
  if (blank_since_ < 0) blank_since_ = in.time_s;
  return fmt::format(
      "the camera shows nothing (image structure {:.1f} < blank_image_structure {:.1f}: covered, "
      "dark or blinded) for {:.1f} s: stopped",
      structure, cfg_.blank_image_structure, in.time_s - blank_since_);
}

// ---------------------------------------------------------------------------------------------
// Localisation and map expansion.

std::optional<Localization> Repeater::localize(const RepeatInput& in, const SE3& T_o_c,
                                               StepTimings& timings) {
  if (in.left.empty() || in.left.type() != CV_8UC1) return std::nullopt;
  const auto tf = std::chrono::steady_clock::now();
  FrameFeatures f = frontend_.extract(in.left);
  timings.frontend_ms = ms_since(tf);
  const auto tl = std::chrono::steady_clock::now();
  // Movers hiding much of the view: what is left of the map is floor and near walls, which
  // alias; odometry carries the pose until the view clears. Not a failure: no global search.
  const double hidden = view_hidden_by(control_.moving_obstacles(), T_o_c, map_.camera());
  if (cfg_.hidden_view_fraction > 0 && hidden >= cfg_.hidden_view_fraction) {
    log().trace("repeat t={:.1f}s: movers hide {:.0f}% of the view: not localised", in.time_s,
                100 * hidden);
    ++stats_.hidden_frames;
    timings.localize_ms = ms_since(tl);
    return std::nullopt;
  }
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
      "repeat t={:.1f}s: matched keyframe {}{} ({}/{} inliers, rms {:.2f} px, forward sigma {:.2f} "
      "m), "
      "T_k_c t = ({:.2f}, {:.2f}, {:.2f}), {:.2f} m ahead of and {:.2f} m beside the prediction",
      in.time_s, loc->keyframe.value,
      loc->expanded ? fmt::format(" (expanded frame {})", loc->expanded->value) : "", loc->inliers,
      loc->matches, loc->rms_px, loc->forward_sigma_m, loc->T_k_c.translation().x(),
      loc->T_k_c.translation().y(), loc->T_k_c.translation().z(), moved.z(), moved.x());
  if (cfg_.expand_map) {
    // The expanded frames that keep matching are the ones a bounded map keeps.
    if (loc->expanded) map_.count_use(loc->keyframe, *loc->expanded);
    if (prev)
      stats_.expanded_frames += expander_.attach(*prev, T_o_c_prev, *loc, T_o_c, route_);
    else
      expander_.drop();
  }
  return loc;
}

}  // namespace retrace
