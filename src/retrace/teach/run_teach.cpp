#include "retrace/teach/run_teach.hpp"

#include "retrace/common/log.hpp"

namespace retrace {

namespace {

/// Loads the images a keyframe needs; unreadable ones are counted (the teacher skips the frame),
/// a readable image of the wrong size is refused.
void load_images(const RunDir& run, int i, TeachFrame& f, RunTeachReport& report) {
  try {
    f.left = run.left(i);
    if (run.has_right())
      f.right = run.right(i);
    else
      f.depth = run.depth(i);
  } catch (const InputError& e) {
    log().warn("{}", e.what());
    ++report.unreadable_images;
    f.left = cv::Mat(), f.right = cv::Mat(), f.depth = cv::Mat();
    return;
  }
  check_image_size(f.left, run, i, run.left_path(i));
  if (!f.right.empty()) check_image_size(f.right, run, i, run.right_path(i));
}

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
  const auto& frames = run.frames();
  int loaded = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    TeachFrame f;
    f.odom = frames[i].odom;
    f.time_s = frames[i].time_s;
    f.ground_truth = frames[i].ground_truth;
    const bool last = i + 1 == frames.size();
    if (f.odom.finite() && (last || teacher.wants_keyframe(f.odom))) {
      load_images(run, static_cast<int>(i), f, report);
      loaded += !f.left.empty();
    }
    if (last)
      teacher.add_final_frame(f);
    else
      teacher.add_frame(f);
    if (progress && (i % 10 == 0 || last))
      progress(static_cast<double>(i + 1) / frames.size(),
               std::to_string(teacher.stats().keyframes_raw) + " keyframes");
  }
  if (loaded == 0)
    throw InputError("teach: no readable image in " + (run.path() / "left").string() + " (" +
                     std::to_string(report.unreadable_images) + " tried)");
  if (teacher.stats().keyframes_raw == 0)
    throw InputError("teach: no frame of " + run.path().string() + " could become a keyframe");
  Map map = teacher.finish();
  report.stats = teacher.stats();
  report.clustering = teacher.cluster_report();
  report.edges = teacher.edge_report();
  return map;
}

}  // namespace retrace
