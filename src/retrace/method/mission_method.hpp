#pragma once
// Ours on a route network: a mission (MissionRunner) behind TeachRepeatMethod, so that the
// closed loop's one repeat drive runs it as it runs any method. Its map is the network, given
// whole: finish_teach is not used.
#include "retrace/method/teach_repeat_method.hpp"
#include "retrace/network/mission_runner.hpp"

#include <memory>

namespace retrace {

class MissionMethod : public TeachRepeatMethod {
 public:
  MissionMethod(const MethodOptions& opt, RouteNetwork& net, NodeRef goal,
                MissionRunnerConfig mcfg = {});
  TeachConfig teach_config() const override { return opt_.teach; }
  void finish_teach(Map, int) override {}
  bool repeats_on_our_map() const override { return true; }
  /// The chain being driven (where expanded frames go until merge_expanded), or null.
  Map* map() override { return runner_ ? runner_->chain() : nullptr; }
  MethodTeachStats teach_stats() const override;
  void start_repeat(const MethodRobot& robot) override;
  bool wants_right_image() const override { return want_right_; }
  MethodStep repeat_step(const RepeatInput& in) override;
  RepeatStats repeat_stats() const override;
  double route_progress() const override;
  const MissionRunner* runner() const { return runner_.get(); }
  MissionRunner* runner() { return runner_.get(); }

 private:
  MethodOptions opt_;
  RouteNetwork& net_;
  NodeRef goal_;
  MissionRunnerConfig mcfg_;
  std::unique_ptr<MissionRunner> runner_;
  bool want_right_ = false;
};

}  // namespace retrace
