#include "sim/sim_teach_drive.hpp"

#include <algorithm>
#include <tuple>

namespace retrace::sim {

namespace {
double polyline_length(const std::vector<Vec2>& route) {
  double d = 0;
  for (size_t i = 1; i < route.size(); ++i) d += (route[i] - route[i - 1]).norm();
  return d;
}
}  // namespace

SimTeachDrive::SimTeachDrive(Simulator& sim, std::vector<Vec2> route, double speed, double period_s,
                             double timeout_s)
    : sim_(sim),
      op_(route, speed),
      length_(polyline_length(route)),
      timeout_s_(timeout_s),
      period_(period_s) {}

std::optional<DriveFrame> SimTeachDrive::next() {
  // The previous frame's command runs for one camera period before the next frame.
  if (started_) {
    sim_.set_command(v_, w_);
    sim_.step(period_);
  }
  started_ = true;
  if (op_.done() || sim_.time() >= timeout_s_) return std::nullopt;
  const Pose2 gt = sim_.ground_truth();
  path_.emplace_back(gt.x, gt.y);
  std::tie(v_, w_) = op_.command(gt);
  return DriveFrame{sim_.odometry(), sim_.time(), gt, op_.done()};
}

void SimTeachDrive::images(TeachFrame& f) {
  const StereoImages img = sim_.render(true);
  f.left = img.left;
  f.right = img.right;
}

double SimTeachDrive::progress() const {
  return std::min(1.0, sim_.distance() / std::max(1e-6, length_));
}

}  // namespace retrace::sim
