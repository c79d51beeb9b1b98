// `retrace import kitti SRC --out RUN_DIR`: a KITTI-odometry-style recording as a run directory.
#include "cli/commands.hpp"
#include "retrace/common/config.hpp"
#include "retrace/io/kitti_import.hpp"
#include "retrace/io/tum_import.hpp"

#include <memory>
#include <sstream>

namespace retrace::cli {
namespace {

struct ImportArgs {
  std::string src, out, T_robot_camera, odometry = "drift";
  KittiImportOptions opt;
};

SE3 parse_transform(const std::string& s) {
  std::stringstream ss(s);
  std::vector<double> v;
  double x;
  while (ss >> x) {
    v.push_back(x);
    if (ss.peek() == ',') ss.ignore();
  }
  if (v.size() != 16 && v.size() != 12)
    throw InputError("--T-robot-camera: expected 12 or 16 numbers (row-major), got " +
                     std::to_string(v.size()));
  SE3 T = SE3::Identity();
  for (size_t k = 0; k < 12; ++k) T.matrix()(k / 4, k % 4) = v[k];
  const Mat3 R = T.linear();
  if (!is_finite(T) || (R.transpose() * R - Mat3::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw InputError("--T-robot-camera: the 3x3 part is not a rotation");
  return T;
}

int run_import(ImportArgs& a) {
  if (!a.T_robot_camera.empty()) a.opt.T_robot_camera = parse_transform(a.T_robot_camera);
  using Odometry = KittiImportOptions::Odometry;
  if (a.odometry == "gt")
    a.opt.odometry = Odometry::GroundTruth;
  else if (a.odometry == "drift")
    a.opt.odometry = Odometry::Drift;
  else if (a.odometry == "vo")
    a.opt.odometry = Odometry::Vision;
  else
    throw InputError("--odometry must be 'gt', 'drift' or 'vo', not '" + a.odometry + "'");
  const auto rep = import_kitti(a.src, a.out, a.opt);
  const char* what = a.opt.odometry == Odometry::GroundTruth ? "= ground truth"
                     : a.opt.odometry == Odometry::Drift     ? "with injected drift"
                                                             : "from stereo visual odometry";
  std::printf("run directory %s: %d frames, %.1f m, odometry %s (end-point drift %.2f %%",
              a.out.c_str(), rep.frames, rep.distance_m, what, rep.odometry_drift_percent);
  if (a.opt.odometry == Odometry::Vision) std::printf(", %d frames untracked", rep.vo_failures);
  std::printf(")\n");
  return 0;
}

struct TumArgs {
  std::string src, out, T_robot_camera, odometry = "drift";
  TumImportOptions opt;
};

int run_import_tum(TumArgs& a) {
  if (!a.T_robot_camera.empty()) a.opt.T_robot_camera = parse_transform(a.T_robot_camera);
  if (a.odometry != "gt" && a.odometry != "drift")
    throw InputError("--odometry must be 'gt' or 'drift', not '" + a.odometry + "'");
  a.opt.exact_odometry = a.odometry == "gt";
  const auto rep = import_tum(a.src, a.out, a.opt);
  std::printf("run directory %s: %d frames, %.1f m, odometry %s (end-point drift %.2f %%)\n",
              a.out.c_str(), rep.frames, rep.distance_m,
              a.opt.exact_odometry ? "= ground truth" : "with injected drift",
              rep.odometry_drift_percent);
  return 0;
}

void add_drift_options(CLI::App* app, OdometryDrift& d) {
  app->add_option("--drift-scale-bias", d.scale_bias)->capture_default_str();
  app->add_option("--drift-scale-noise", d.scale_noise)->capture_default_str();
  app->add_option("--drift-yaw-bias", d.yaw_bias_deg_per_m, "degrees per metre")
      ->capture_default_str();
  app->add_option("--drift-yaw-noise", d.yaw_noise_deg, "degrees per sqrt(metre)")
      ->capture_default_str();
  app->add_option("--seed", d.seed, "Seed of the drift model")->capture_default_str();
}

void register_import_tum(CLI::App* imp) {
  auto* tum = imp->add_subcommand(
      "tum", "TUM RGB-D layout: rgb.txt, depth.txt, groundtruth.txt, rgb/ and depth/ images");
  auto a = std::make_shared<TumArgs>();
  tum->add_option("src", a->src, "Source folder")->required();
  tum->add_option("--out", a->out, "Run directory to write")->required();
  tum->add_option("--fx", a->opt.camera.fx, "Intrinsics of undistorted images (default: freiburg3)")
      ->capture_default_str();
  tum->add_option("--fy", a->opt.camera.fy)->capture_default_str();
  tum->add_option("--cx", a->opt.camera.cx)->capture_default_str();
  tum->add_option("--cy", a->opt.camera.cy)->capture_default_str();
  tum->add_option("--depth-scale", a->opt.depth_per_metre, "Depth PNG units per metre")
      ->capture_default_str();
  tum->add_option("--T-robot-camera", a->T_robot_camera,
                  "Camera in the robot frame, 12 or 16 row-major numbers (default: camera z "
                  "forward = robot x, 1.65 m up)");
  tum->add_option("--odometry", a->odometry, "gt (exact) or drift (ground truth + drift model)")
      ->capture_default_str();
  add_drift_options(tum, a->opt.drift);
  tum->add_option("--stride", a->opt.stride, "Import every N-th frame")->capture_default_str();
  tum->add_option("--offset", a->opt.offset, "First frame imported")->capture_default_str();
  commands().push_back({tum, [a] { return run_import_tum(*a); }});
}

}  // namespace

void register_import(CLI::App& app) {
  auto* imp = app.add_subcommand("import", "Convert a recording into a run directory");
  imp->require_subcommand(1);
  auto* kitti = imp->add_subcommand("kitti",
                                    "KITTI odometry layout: image_0/image_1 (or image_l/image_r), "
                                    "calib.txt, poses.txt, times.txt (optional)");
  auto a = std::make_shared<ImportArgs>();
  kitti->add_option("src", a->src, "Source folder")->required();
  kitti->add_option("--out", a->out, "Run directory to write")->required();
  kitti->add_option("--T-robot-camera", a->T_robot_camera,
                    "Left camera in the robot frame, 12 or 16 row-major numbers (default: camera "
                    "z forward = robot x, 1.65 m up, the KITTI car)");
  kitti
      ->add_option("--odometry", a->odometry,
                   "gt (exact), drift (ground truth + drift model) or vo (stereo visual odometry)")
      ->capture_default_str();
  add_drift_options(kitti, a->opt.drift);
  kitti->add_option("--stride", a->opt.stride, "Import every N-th frame")->capture_default_str();
  kitti->add_option("--offset", a->opt.offset, "First frame imported")->capture_default_str();
  kitti->add_option("--rate", a->opt.rate_hz, "Frame rate when times.txt is absent (Hz)")
      ->capture_default_str();
  commands().push_back({kitti, [a] { return run_import(*a); }});
  register_import_tum(imp);
}

}  // namespace retrace::cli
