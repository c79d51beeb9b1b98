#include "retrace/method/mission_method.hpp"

namespace retrace {

MissionMethod::MissionMethod(const MethodOptions& opt, RouteNetwork& net, NodeRef goal,
                             MissionRunnerConfig mcfg)
    : opt_(opt), net_(net), goal_(goal), mcfg_(mcfg) {}

MethodTeachStats MissionMethod::teach_stats() const {
  MethodTeachStats s;
  for (const Route& r : net_.routes()) {
    s.keyframes_raw += static_cast<int>(r.map.raw_keyframes);
    s.keyframes += static_cast<int>(r.map.size());
  }
  return s;
}

void MissionMethod::start_repeat(const MethodRobot& robot) {
  RepeatConfig cfg = opt_.repeat;
  cfg.planner = robot.fitted(cfg.planner);
  runner_ = std::make_unique<MissionRunner>(net_, goal_, *opt_.vocabulary, robot.stereo,
                                            robot.laser, cfg, mcfg_);
}

MethodStep MissionMethod::repeat_step(const RepeatInput& in) {
  MethodStep s;
  s.out = runner_->step(in);
  s.localised = s.out.localization.has_value();
  want_right_ = opt_.repeat.expand_map && runner_->repeater() && !s.localised;
  return s;
}

RepeatStats MissionMethod::repeat_stats() const {
  return runner_ ? runner_->stats() : RepeatStats{};
}

double MissionMethod::route_progress() const {
  return runner_ ? runner_->route_progress() : 0;
}

}  // namespace retrace
