#pragma once
// The teach drive loop, once for every frame source (a recorded run directory, the simulator, the
// tests): frames in order go into the Teacher, the last one as the route's final keyframe, and a
// frame's images are produced (loaded, rendered) only when the teacher would make it a keyframe.
#include "retrace/teach/teacher.hpp"

#include <functional>
#include <optional>
#include <string>

namespace retrace {

/// One frame of a teach drive, before its images are known.
struct DriveFrame {
  Pose2 odom;  ///< T_o_r
  double time_s = 0;
  std::optional<Pose2> ground_truth;
  bool last = false;  ///< the drive's last frame: becomes the final keyframe
};

/// A source of teach frames.
class TeachDrive {
 public:
  virtual ~TeachDrive() = default;
  /// The next frame, or nothing when the drive ends before a frame marked `last` (e.g. a
  /// timeout). Moves the drive on: the previous frame is done with.
  virtual std::optional<DriveFrame> next() = 0;
  /// Fills in the images of the frame `next` just returned (left, and right or depth). Leaving
  /// `left` empty (an unreadable image) makes the teacher skip and count the frame.
  virtual void images(TeachFrame& frame) = 0;
  /// How far the drive has got, 0 to 1, for progress reports.
  virtual double progress() const = 0;
};

struct TeachDriveResult {
  int frames = 0;            ///< frames fed to the teacher
  int images = 0;            ///< frames whose images were produced (and not empty)
  bool reached_end = false;  ///< a frame marked `last` arrived
};

/// Drives `drive` to its end through `teacher`. `progress(fraction, status)` is called every
/// 10 frames and at the end (may be empty).
TeachDriveResult drive_teach(Teacher& teacher, TeachDrive& drive,
                             const std::function<void(double, const std::string&)>& progress = {});

}  // namespace retrace
