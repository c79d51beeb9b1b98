#include "retrace/io/run_teach.hpp"

#include "retrace/common/input_file.hpp"
#include "retrace/common/log.hpp"
#include "retrace/teach/teach_drive.hpp"

namespace retrace {

namespace {

/// A recorded run directory as a teach drive: images are loaded on demand; unreadable ones are
/// counted (the teacher skips the frame), a readable image of the wrong size is refused.
class RunDirDrive : public TeachDrive {
 public:
  RunDirDrive(const RunDir& run, RunTeachReport& report)
      : run_(run), report_(report), warnings_("unreadable images") {}
  ~RunDirDrive() override { warnings_.summary(); }

  std::optional<DriveFrame> next() override {
    const auto& frames = run_.frames();
    if (next_ >= frames.size()) return std::nullopt;
    current_ = next_++;
    const FrameRecord& r = frames[current_];
    return DriveFrame{r.odom, r.time_s, r.ground_truth, next_ == frames.size()};
  }

  void images(TeachFrame& f) override {
    const int i = static_cast<int>(current_);
    try {
      f.left = run_.left(i);
      if (run_.has_right())
        f.right = run_.right(i);
      else
        f.depth = run_.depth(i);
    } catch (const ImageSizeError&) {
      throw;  // a readable image of the wrong size: the calibration or the run is wrong
    } catch (const InputError& e) {
      warnings_.warn(e.what());
      if (report_.unreadable_images++ == 0) report_.first_unreadable = e.what();
      f.left = cv::Mat(), f.right = cv::Mat(), f.depth = cv::Mat();
      return;
    }
  }

  double progress() const override {
    return static_cast<double>(next_) / std::max<size_t>(1, run_.frames().size());
  }

 private:
  const RunDir& run_;
  RunTeachReport& report_;
  size_t next_ = 0, current_ = 0;
  LimitedWarnings warnings_;
};

}  // namespace

Map teach_run(const RunDir& run, const Vocabulary& voc, const TeachConfig& cfg,
              RunTeachReport& report,
              const std::function<void(double, const std::string&)>& progress) {
  if (!run.has_right() && !run.has_depth())
    throw InputError("teach: run directory " + run.path().string() +
                     " has neither right images nor depth (3D points needed)");
  check_run_for_teach(run);
  report = {};
  report.non_finite_odometry = run.non_finite_odometry();
  Teacher teacher(voc, run.calibration().stereo, run.calibration().T_robot_camera, cfg);
  RunDirDrive drive(run, report);
  const TeachDriveResult r = drive_teach(teacher, drive, progress);
  if (r.images == 0)
    throw InputError("teach: no readable image in " + run.path().string() +
                     (report.unreadable_images == 0
                          ? std::string(" (no frame with finite odometry)")
                          : " (" + std::to_string(report.unreadable_images) +
                                " frames tried; the first: " + report.first_unreadable + ")"));
  if (teacher.stats().keyframes_raw == 0)
    throw InputError("teach: no frame of " + run.path().string() + " could become a keyframe");
  Map map = teacher.finish();
  if (map.stats().points == 0)
    throw InputError(
        "teach: the map of " + run.path().string() + " has no 3D points (" +
        (run.has_right()
             ? "no stereo match between the images of " + (run.path() / "left").string() + " and " +
                   (run.path() / "right").string() + "): check camera.fx, camera.baseline in " +
                   (run.path() / "calibration.json").string() + " and the images"
             : "the depth images of " + (run.path() / "depth").string() +
                   " hold no valid depth): check that they are 16-bit millimetres "
                   "of the left images' size"));
  report.stats = teacher.stats();
  report.clustering = teacher.cluster_report();
  report.edges = teacher.edge_report();
  return map;
}

}  // namespace retrace
