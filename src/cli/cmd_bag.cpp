// `retrace bag import BAG --out RUN_DIR`: a ROS 1 bag as a run directory (built when rosbag is
// found; see ros/).
#ifdef RETRACE_WITH_ROSBAG
#include "bag.hpp"
#include "cli/commands.hpp"
#include "retrace/common/output_path.hpp"

#include <memory>

namespace retrace::cli {
namespace {

struct ImportArgs {
  std::string bag, out;
  ros1::BagTopics topics;
  bool force = false;
};

int run_import(const ImportArgs& a) {
  // Into a temporary run directory, moved into place when complete (never a half-written run).
  PendingOutput out(a.out, OutputKind::RunDirectory, "output run directory", {{a.bag, "input bag"}},
                    a.force);
  const ros1::BagImportSummary s = ros1::import_bag(a.bag, out.temp(), a.topics);
  if (s.frames == 0)
    throw InputError("bag " + a.bag +
                     ": no frame to import (left images with their right or "
                     "depth image and odometry); nothing written");
  out.commit();
  std::printf("imported %s into %s: %d frames (%d skipped), %s%s%s\n", a.bag.c_str(), a.out.c_str(),
              s.frames, s.skipped, s.right ? "stereo" : "depth", s.laser ? ", laser" : ", no laser",
              s.ground_truth ? ", ground truth" : "");
  return 0;
}

}  // namespace

void register_bag(CLI::App& app) {
  auto* bag = app.add_subcommand("bag", "ROS 1 bags");
  bag->require_subcommand(1);
  auto* imp = bag->add_subcommand("import", "Read a bag into a run directory (for teach)");
  auto a = std::make_shared<ImportArgs>();
  imp->add_option("bag", a->bag, "Bag file")->required()->check(CLI::ExistingFile);
  imp->add_option("--out", a->out, "Output run directory")->required();
  imp->add_flag("--force", a->force, "Replace an existing non-empty run directory");
  auto& t = a->topics;
  imp->add_option("--left", t.left, "Left image topic")->capture_default_str();
  imp->add_option("--right", t.right, "Right image topic")->capture_default_str();
  imp->add_option("--depth", t.depth, "Depth image topic (when no right images)")
      ->capture_default_str();
  imp->add_option("--left-info", t.left_info, "Left camera info topic")->capture_default_str();
  imp->add_option("--right-info", t.right_info, "Right camera info topic")->capture_default_str();
  imp->add_option("--odom", t.odom, "Odometry topic")->capture_default_str();
  imp->add_option("--scan", t.scan, "Laser scan topic")->capture_default_str();
  imp->add_option("--ground-truth", t.ground_truth, "Ground-truth odometry topic (optional)")
      ->capture_default_str();
  imp->add_option("--base-frame", t.base_frame, "Robot base frame of /tf_static")
      ->capture_default_str();
  commands().push_back({imp, [a] { return run_import(*a); }});
}

}  // namespace retrace::cli
#endif  // RETRACE_WITH_ROSBAG
