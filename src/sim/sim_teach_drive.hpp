#pragma once
// The simulator as a teach drive (retrace/teach/teach_drive.hpp): the scripted operator drives
// the teach route, frames come at the camera rate, and images are rendered only for the frames
// that become keyframes.
#include "retrace/teach/teach_drive.hpp"
#include "sim/operator.hpp"
#include "sim/simulator.hpp"

#include <vector>

namespace retrace::sim {

class SimTeachDrive : public TeachDrive {
 public:
  /// Drives `sim` along `route` at `speed`, a frame every `period_s`; the drive ends without a
  /// last frame after `timeout_s` of simulated time.
  SimTeachDrive(Simulator& sim, std::vector<Vec2> route, double speed, double period_s,
                double timeout_s);
  std::optional<DriveFrame> next() override;
  void images(TeachFrame& frame) override;
  double progress() const override;
  bool reached_end() const { return op_.done(); }
  /// Ground-truth positions of every frame so far.
  const std::vector<Vec2>& path() const { return path_; }

 private:
  Simulator& sim_;
  PurePursuit op_;
  double length_, timeout_s_, period_;
  double v_ = 0, w_ = 0;  ///< the command for the frame just returned
  bool started_ = false;
  std::vector<Vec2> path_;
};

}  // namespace retrace::sim
