#pragma once
// Teach from a recorded run directory: the input is checked first (see check_run_for_teach), so
// a bad recording is refused with an InputError naming the file, frame and field before anything
// is built; frames with NaN odometry or unreadable images are skipped and counted.
#include "retrace/io/run_dir.hpp"
#include "retrace/teach/teacher.hpp"

#include <functional>
#include <string>

namespace retrace {

struct RunTeachReport {
  TeachStats stats;
  ClusterReport clustering;
  EdgeCheckReport edges;
  int non_finite_odometry = 0;   ///< frames skipped for NaN odometry
  int unreadable_images = 0;     ///< frames skipped for an unreadable image
  std::string first_unreadable;  ///< the first of them: the file and why
};

/// `progress(fraction, status)` is called now and then (may be empty).
Map teach_run(const RunDir& run, const Vocabulary& voc, const TeachConfig& cfg,
              RunTeachReport& report,
              const std::function<void(double, const std::string&)>& progress = {});

}  // namespace retrace
