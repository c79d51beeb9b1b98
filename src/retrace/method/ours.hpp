#pragma once
// Ours (the paper's method) behind TeachRepeatMethod, with its ablations as configurations:
// single-goal (the goal list cut to its first goal) and no-clustering (every raw keyframe kept).
#include "retrace/method/teach_repeat_method.hpp"

#include <optional>

namespace retrace {

struct OursVariant {
  bool single_goal = false;
  bool cluster = true;
};

class OursMethod : public TeachRepeatMethod {
 public:
  OursMethod(const MethodOptions& opt, OursVariant variant);
  TeachConfig teach_config() const override;
  void finish_teach(Map map, int keyframes_raw) override;
  bool repeats_on_our_map() const override { return true; }
  Map* map() override { return &map_; }
  MethodTeachStats teach_stats() const override;
  void start_repeat(const MethodRobot& robot) override;
  bool wants_right_image() const override { return want_right_; }
  MethodStep repeat_step(const RepeatInput& in) override;
  RepeatStats repeat_stats() const override;
  double route_progress() const override;

 private:
  MethodOptions opt_;
  Map map_;
  int keyframes_raw_ = 0;
  std::optional<Repeater> repeater_;
  bool want_right_ = false;
};

}  // namespace retrace
