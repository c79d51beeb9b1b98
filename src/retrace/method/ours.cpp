#include "retrace/method/ours.hpp"

namespace retrace {

OursMethod::OursMethod(const MethodOptions& opt, OursVariant variant) : opt_(opt) {
  opt_.teach.cluster = opt_.teach.cluster && variant.cluster;
  if (variant.single_goal) opt_.repeat.goals.single_goal = true;
}

TeachConfig OursMethod::teach_config() const {
  return opt_.teach;
}

void OursMethod::finish_teach(Map map, int keyframes_raw) {
  map_ = std::move(map);
  keyframes_raw_ = keyframes_raw;
}

MethodTeachStats OursMethod::teach_stats() const {
  return {keyframes_raw_, static_cast<int>(map_.size())};
}

void OursMethod::start_repeat(const MethodRobot& robot) {
  RepeatConfig cfg = opt_.repeat;
  cfg.planner = robot.fitted(cfg.planner);
  repeater_.emplace(map_, *opt_.vocabulary, robot.stereo, robot.laser, cfg);
}

MethodStep OursMethod::repeat_step(const RepeatInput& in) {
  MethodStep s;
  s.out = repeater_->step(in);
  s.localised = s.out.localization.has_value();
  // The next frame's right image, to expand the map where this one found no match.
  want_right_ = opt_.repeat.expand_map && !s.localised;
  return s;
}

RepeatStats OursMethod::repeat_stats() const {
  return repeater_ ? repeater_->stats() : RepeatStats{};
}

double OursMethod::route_progress() const {
  return repeater_ ? repeater_->route_progress() : 0;
}

}  // namespace retrace
