#include "retrace/network/mission_runner.hpp"

#include "retrace/common/log.hpp"

#include <fmt/format.h>

namespace retrace {
namespace {

void add_stats(RepeatStats& to, const RepeatStats& s) {
  to.frames += s.frames, to.localizations += s.localizations;
  to.expanded_frames += s.expanded_frames, to.detours += s.detours, to.waits += s.waits;
  to.hidden_frames += s.hidden_frames, to.driven_m += s.driven_m;
  to.blank_frames += s.blank_frames;
  to.longest_unmatched_m = std::max(to.longest_unmatched_m, s.longest_unmatched_m);
}

}  // namespace

MissionRunner::MissionRunner(RouteNetwork& net, NodeRef goal, const Vocabulary& voc,
                             const StereoCamera& camera, const LaserGeometry& laser,
                             RepeatConfig cfg, MissionRunnerConfig mcfg)
    : net_(net),
      goal_(goal),
      voc_(voc),
      camera_(camera),
      laser_(laser),
      cfg_(std::move(cfg)),
      mcfg_(mcfg),
      frontend_(cfg_.frontend) {
  if (!net_.contains(goal_)) throw InputError("mission: the goal is not a keyframe of the map");
  check_descriptors(net_.route(0).map.descriptors, voc_, cfg_.frontend);  // every route's alike
}

void MissionRunner::start_locating(double now) {
  locator_ = std::make_unique<NetworkLocator>(net_, voc_, cfg_.localizer);
  look_ = LookAround(mcfg_.look);
  locate_since_s_ = now;
}

std::string start_path_against_laser(const Map& chain, const SE3& T_k_c, const SE3& T_robot_camera,
                                     const LaserScan& scan, const LaserGeometry& laser) {
  const SE3 T_r_k = T_robot_camera * T_k_c.inverse();  // the matched keyframe's camera
  const KeyframeId first = chain.keyframes().front().id;
  int checked = 0, near = 0;
  for (const Keyframe& k : chain.keyframes()) {
    const SE3 T_r_g = T_r_k * chain.relative(first, k.id) * T_robot_camera.inverse();
    const Vec2 g = T_r_g.translation().head<2>();
    const double dist = g.norm();
    if (dist > 3.0) break;
    if (dist < 0.5) {
      ++near;
      continue;
    }
    // The goal in the laser's frame, and the beam towards it.
    const Vec2 d = to_robot_frame(laser.T_robot_laser, g);
    const double bearing = std::atan2(d.y(), d.x());
    const long beam = beam_towards(laser, d);
    if (beam < 0 || beam >= static_cast<long>(scan.ranges.size()) || beam >= laser.count) continue;
    const Beam b = classify_beam(scan.ranges[static_cast<size_t>(beam)], laser);
    if (b == Beam::Unknown) continue;  // says nothing
    const double r = b == Beam::TooClose ? laser.range_min : scan.ranges[static_cast<size_t>(beam)];
    ++checked;
    if (b != Beam::NoReturn && r < d.norm() - 0.3)
      return fmt::format(
          "the path's keyframe {} ({:.1f} m ahead, {:.0f} deg) lies {:.1f} m behind what the laser "
          "sees there",
          k.id.value, g.x(), bearing * 180 / M_PI, d.norm() - r);
  }
  if (checked == 0 && near + 1 < static_cast<int>(chain.size()))
    return "the laser sees none of the path's first metres";
  return {};
}

RepeatOutput MissionRunner::locate(const RepeatInput& in) {
  RepeatOutput out;
  out.status = RepeatStatus::Localising;
  out.message = "localising on the route network";
  ++done_stats_.frames;
  std::optional<NetworkFix> fix;
  if (!in.left.empty() && in.odom.finite()) {
    const SE3 T_o_c = in.odom.to_se3() * net_.route(0).map.T_robot_camera();
    fix = locator_->localize(frontend_.extract(in.left), T_o_c);
  }
  std::optional<MissionPlan> plan;
  std::unique_ptr<MissionMap> mission;
  if (fix) {
    plan = plan_mission(net_, fix->node, goal_, mcfg_.plan);
    if (plan->path) {
      // The laser's word on the fix: a look-alike place elsewhere puts the path into walls.
      mission = std::make_unique<MissionMap>(linearize(net_, *plan->path));
      const std::string disagree =
          in.scan ? start_path_against_laser(mission->map, fix->match.T_k_c,
                                             net_.route(0).map.T_robot_camera(), *in.scan, laser_)
                  : "no laser scan to check it against";
      if (!disagree.empty()) {
        log().debug("mission: fix at {} not trusted: {}", net_.describe(fix->node), disagree);
        ++laser_refused_;
        fix.reset();
      }
    }
  }
  const double waited = in.time_s - locate_since_s_;
  if (!fix) {
    // Only the heading changes, and only where nothing the laser sees is in the way of turning.
    const double radius = cfg_.planner.footprint().turn_clearance();
    if (in.scan && in.odom.finite() && room_to_turn(*in.scan, laser_, radius))
      out.w = look_.turn_rate(waited, in.odom.yaw);
    if (waited > mcfg_.locate_timeout_s) {
      out.w = 0;
      out.status = RepeatStatus::Lost;
      out.message = fmt::format(
          "not localised on the route network within {:.0f} s: the robot did not drive{}",
          mcfg_.locate_timeout_s,
          laser_refused_ ? fmt::format(" ({} fixes refused: their paths ran into what the "
                                       "laser sees)",
                                       laser_refused_)
                         : "");
      done_ = true;
      log().warn("mission: {}", out.message);
    }
    return out;
  }
  fix_ = fix;
  fix_s_ = in.time_s - started_s_;
  if (first_fix_s_ < 0) first_fix_s_ = fix_s_;
  if (!plan->path) {
    refusal_ = plan->refusal;
    out.status = RepeatStatus::Lost;
    out.message = "refused: " + plan->refusal;
    done_ = true;
    log().warn("mission {}", out.message);
    return out;
  }
  path_ = plan->path;
  mission_ = std::move(mission);
  repeater_ = std::make_unique<Repeater>(mission_->map, voc_, camera_, laser_, cfg_);
  locator_.reset();
  out.message = "localised at " + net_.describe(fix->node) + "; path " + path_->describe(net_);
  log().info("mission: {} after {:.1f} s", out.message, waited);
  return out;
}

RepeatOutput MissionRunner::step(const RepeatInput& in) {
  if (started_s_ < 0) {
    started_s_ = in.time_s;
    start_locating(in.time_s);
  }
  if (done_) {
    RepeatOutput out;
    out.status = RepeatStatus::Lost;
    out.message = refused() ? "refused: " + refusal_ : "lost";
    return out;
  }
  if (!repeater_) return locate(in);
  RepeatOutput out = repeater_->step(in);
  if (out.status != RepeatStatus::Lost || relocalized_ >= mcfg_.relocalizations) return out;
  // Lost on the path: stop, and find the robot on the whole network again.
  ++relocalized_;
  log().warn("mission: lost on the path ({}); localising on the whole network again ({} of {})",
             out.message, relocalized_, mcfg_.relocalizations);
  add_stats(done_stats_, repeater_->stats());
  repeater_.reset();
  driven_.push_back(std::move(mission_));
  start_locating(in.time_s);
  out.v = out.w = 0;
  out.status = RepeatStatus::Localising;
  out.message = "lost on the path: localising on the route network";
  return out;
}

RepeatStats MissionRunner::stats() const {
  RepeatStats s = done_stats_;
  if (repeater_) add_stats(s, repeater_->stats());
  return s;
}

double MissionRunner::route_progress() const {
  return repeater_ ? repeater_->route_progress() : 0;
}

size_t MissionRunner::merge_expanded() {
  size_t n = 0;
  for (const auto& m : driven_) n += retrace::merge_expanded(net_, *m);
  if (mission_) n += retrace::merge_expanded(net_, *mission_);
  driven_.clear();
  if (mission_) {  // merged: what it came with now includes them
    for (size_t i = 0; i < mission_->map.size(); ++i)
      mission_->expanded_before[i] = mission_->map.keyframes()[i].expanded.size();
  }
  return n;
}

}  // namespace retrace
