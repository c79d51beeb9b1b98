#pragma once
// One interface for every teach-and-repeat method the closed loop (and the bench) can run: ours
// and its ablations (ours.hpp), and the baselines (src/baselines/). A drive loop feeds it the
// frames of a teach drive and then, one cycle at a time, the repeat's sensors, and sends the
// command it returns; it knows nothing of where the frames come from (simulator or recording).
// A new method is a class implementing this and one line in src/methods/registry.cpp.
#include "retrace/bow/vocabulary.hpp"
#include "retrace/map/map.hpp"
#include "retrace/repeat/repeater.hpp"
#include "retrace/teach/teacher.hpp"

#include <memory>
#include <string>

namespace retrace {

/// What a method is made with: the vocabulary and the configs (as the user gave them).
struct MethodOptions {
  const Vocabulary* vocabulary = nullptr;
  TeachConfig teach;
  RepeatConfig repeat;
};

/// What the robot is, for the repeat.
struct MethodRobot {
  StereoCamera stereo;
  LaserGeometry laser;
  double footprint_length = 0.5, footprint_width = 0.44;  ///< m (PlannerConfig's footprint)
  /// `planner` with this robot's footprint: one robot description for every method.
  PlannerConfig fitted(PlannerConfig planner) const {
    planner.robot_length = footprint_length;
    planner.robot_width = footprint_width;
    return planner;
  }
};

struct MethodTeachStats {
  int keyframes_raw = 0;  ///< before clustering
  int keyframes = 0;      ///< in the map the method repeats on
};

/// One repeat cycle's outcome: the command and why, and whether the frame was localised.
struct MethodStep {
  RepeatOutput out;        ///< ours' output; a baseline fills v, w, status, message, timings
  bool localised = false;  ///< the frame was localised against the method's map
};

class TeachRepeatMethod {
 public:
  virtual ~TeachRepeatMethod() = default;
  /// The teach config the shared teach drive runs ours' teacher with (every method's drive
  /// teaches our map too, for the taught path; an ablation changes it here).
  virtual TeachConfig teach_config() const = 0;
  /// Whether the method keeps the teach frame at `odom` (its images are rendered only then).
  virtual bool wants_teach_frame(const Pose2& /*odom*/, bool /*last*/) const { return false; }
  virtual void teach_frame(const cv::Mat& /*left*/, const Pose2& /*odom*/, bool /*last*/) {}
  /// The end of the teach: `map` is ours, taught from the same drive (or loaded, when the
  /// method repeats on our map), `keyframes_raw` its keyframes before clustering.
  virtual void finish_teach(Map map, int keyframes_raw) = 0;
  /// Whether the method repeats on our map (so that a given map may replace the taught one).
  virtual bool repeats_on_our_map() const = 0;
  /// Our map, when the method repeats on it (saved beside the report), else null.
  virtual Map* map() { return nullptr; }
  virtual MethodTeachStats teach_stats() const = 0;

  virtual void start_repeat(const MethodRobot& robot) = 0;
  /// Whether the next cycle needs the laser, the right image.
  virtual bool uses_laser() const { return true; }
  virtual bool wants_right_image() const { return false; }
  virtual MethodStep repeat_step(const RepeatInput& in) = 0;
  virtual RepeatStats repeat_stats() const = 0;
  /// Fraction of the taught route passed so far (0..1).
  virtual double route_progress() const = 0;
  /// Without a laser the method pushes against whatever it meets: the drive loop ends a run in
  /// contact without progress.
  virtual bool blind() const { return false; }
};

}  // namespace retrace
