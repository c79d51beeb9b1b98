#pragma once
// BVTR behind TeachRepeatMethod: its own keyframes from the teach drive (left camera, its own
// spacing), its goal chain and image corrections, driven by its drive-to-pose law (`bvtr`) or
// by our local planner on the laser scan (`bvtr-planner`). A frame counts as localised when its
// best correlation reaches BVTR's recognition threshold.
#include "baselines/bvtr/bvtr.hpp"
#include "retrace/method/teach_repeat_method.hpp"
#include "retrace/repeat/obstacle_memory.hpp"
#include "retrace/repeat/planner.hpp"
#include "retrace/repeat/recovery.hpp"

#include <optional>

namespace retrace::bvtr {

class BvtrMethod : public TeachRepeatMethod {
 public:
  /// `with_planner`: bvtr-planner.
  BvtrMethod(const MethodOptions& opt, bool with_planner);
  TeachConfig teach_config() const override { return opt_.teach; }
  bool wants_teach_frame(const Pose2& odom, bool last) const override;
  void teach_frame(const cv::Mat& left, const Pose2& odom, bool last) override;
  void finish_teach(Map map, int keyframes_raw) override;
  bool repeats_on_our_map() const override { return false; }
  MethodTeachStats teach_stats() const override;
  void start_repeat(const MethodRobot& robot) override;
  bool uses_laser() const override { return with_planner_; }
  MethodStep repeat_step(const RepeatInput& in) override;
  RepeatStats repeat_stats() const override { return stats_; }
  double route_progress() const override;
  bool blind() const override { return !with_planner_; }

 private:
  /// Our local planner towards BVTR's goals; v, w, status and message into `out`.
  void plan(const RepeatInput& in, const StepInfo& info, RepeatOutput& out);

  MethodOptions opt_;
  bool with_planner_;
  BvtrConfig cfg_;
  Teacher teacher_;
  std::vector<Keyframe> route_;
  std::optional<Repeater> repeater_;
  std::optional<LocalPlanner> planner_;
  std::optional<ObstacleMemory> memory_;
  LaserGeometry laser_;
  RepeatStats stats_;
  double blocked_since_ = -1;
};

}  // namespace retrace::bvtr
