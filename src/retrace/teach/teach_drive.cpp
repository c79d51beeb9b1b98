#include "retrace/teach/teach_drive.hpp"

namespace retrace {

TeachDriveResult drive_teach(Teacher& teacher, TeachDrive& drive,
                             const std::function<void(double, const std::string&)>& progress) {
  TeachDriveResult r;
  const auto report = [&] {
    if (progress)
      progress(drive.progress(), std::to_string(teacher.stats().keyframes_raw) + " keyframes");
  };
  while (const std::optional<DriveFrame> d = drive.next()) {
    TeachFrame f;
    f.odom = d->odom;
    f.time_s = d->time_s;
    f.ground_truth = d->ground_truth;
    // Images only for frames that will be looked at: the teacher ignores the others.
    if (f.odom.finite() && (d->last || teacher.wants_keyframe(f.odom))) {
      drive.images(f);
      r.images += !f.left.empty();
    }
    ++r.frames;
    if (d->last) {
      teacher.add_final_frame(f);
      r.reached_end = true;
      break;
    }
    teacher.add_frame(f);
    if (r.frames % 10 == 0) report();
  }
  report();
  return r;
}

}  // namespace retrace
