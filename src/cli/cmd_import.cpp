// `retrace import kitti|tum|euroc SRC --out RUN_DIR`: a recorded data set as a run directory.
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "retrace/common/config.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/datasets/euroc_import.hpp"
#include "retrace/datasets/kitti_import.hpp"
#include "retrace/datasets/tum_import.hpp"

#include <memory>
#include <sstream>

namespace retrace::cli {
namespace {

SE3 parse_transform(const std::string& s, const char* option) {
  std::stringstream ss(s);
  std::vector<double> v;
  double x;
  while (ss >> x) {
    v.push_back(x);
    if (ss.peek() == ',') ss.ignore();
  }
  if (v.size() != 16 && v.size() != 12)
    throw InputError(std::string(option) + ": expected 12 or 16 numbers (row-major), got " +
                     std::to_string(v.size()));
  SE3 T = SE3::Identity();
  for (size_t k = 0; k < 12; ++k) T.matrix()(k / 4, k % 4) = v[k];
  const Mat3 R = T.linear();
  if (!is_finite(T) || (R.transpose() * R - Mat3::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw InputError(std::string(option) + ": the 3x3 part is not a rotation");
  return T;
}

void print_report(const std::string& out, const ImportReport& rep, ImportOdometry odometry) {
  const char* what = odometry == ImportOdometry::GroundTruth ? "= ground truth"
                     : odometry == ImportOdometry::Drift     ? "with injected drift"
                                                             : "from stereo visual odometry";
  std::printf("run directory %s: %d frames, %.1f m, odometry %s (end-point drift %.2f %%",
              out.c_str(), rep.frames, rep.distance_m, what, rep.odometry_drift_percent);
  if (odometry == ImportOdometry::Vision)
    std::printf(", %d frames untracked, %.1f ms per frame", rep.vo_failures, rep.vo_ms_per_frame);
  std::printf(")");
  if (rep.dropped_frames > 0) std::printf("; %d source frames dropped", rep.dropped_frames);
  std::printf("\n");
}

/// Arguments every importer has.
struct CommonArgs {
  std::string src, out, odometry = "drift";
  bool force = false;
};

/// Runs `import(folder)` into a temporary run directory and moves it into place when complete:
/// a failed import leaves nothing, and the run that was there before as it was.
template <class Import>
ImportReport import_into(const CommonArgs& a, const Import& import) {
  PendingOutput out(a.out, OutputKind::RunDirectory, "output run directory",
                    {{a.src, "input folder"}}, a.force);
  const ImportReport rep = import(out.temp());
  out.commit();
  return rep;
}

void add_common(CLI::App* app, CommonArgs& a, OdometryDrift& d, int& stride, int& offset,
                const char* odometry_help) {
  app->add_option("src", a.src, "Source folder")->required();
  app->add_option("--out", a.out, "Run directory to write")->required();
  app->add_flag("--force", a.force, "Replace an existing non-empty run directory");
  app->add_option("--odometry", a.odometry, odometry_help)->capture_default_str();
  app->add_option("--drift-scale-bias", d.scale_bias)->capture_default_str();
  app->add_option("--drift-scale-noise", d.scale_noise)->capture_default_str();
  app->add_option("--drift-yaw-bias", d.yaw_bias_deg_per_m, "degrees per metre")
      ->capture_default_str();
  app->add_option("--drift-yaw-noise", d.yaw_noise_deg, "degrees per sqrt(metre)")
      ->capture_default_str();
  app->add_option("--seed", d.seed, "Seed of the drift model")
      ->capture_default_str()
      ->check(int_range(0, 4294967295LL));
  app->add_option("--stride", stride, "Import every N-th frame")
      ->capture_default_str()
      ->check(int_range(1, 1000000));
  app->add_option("--offset", offset, "First frame imported")
      ->capture_default_str()
      ->check(int_range(0, 100000000));
}

constexpr const char* kStereoOdometryHelp =
    "gt (exact), drift (ground truth + drift model) or vo (stereo visual odometry)";

struct KittiArgs : CommonArgs {
  std::string T_robot_camera;
  KittiImportOptions opt;
};

void register_import_kitti(CLI::App* imp) {
  auto* kitti = imp->add_subcommand("kitti",
                                    "KITTI odometry layout: image_0/image_1 (or image_l/image_r), "
                                    "calib.txt, poses.txt, times.txt (optional)");
  auto a = std::make_shared<KittiArgs>();
  add_common(kitti, *a, a->opt.drift, a->opt.stride, a->opt.offset, kStereoOdometryHelp);
  kitti->add_option("--T-robot-camera", a->T_robot_camera,
                    "Left camera in the robot frame, 12 or 16 row-major numbers (default: camera "
                    "z forward = robot x, 1.65 m up, the KITTI car)");
  kitti->add_option("--rate", a->opt.rate_hz, "Frame rate when times.txt is absent (Hz)")
      ->capture_default_str();
  commands().push_back(
      {kitti, [a] {
         if (!a->T_robot_camera.empty())
           a->opt.T_robot_camera = parse_transform(a->T_robot_camera, "--T-robot-camera");
         a->opt.odometry = parse_import_odometry(a->odometry);
         print_report(
             a->out,
             import_into(*a, [&](const auto& out) { return import_kitti(a->src, out, a->opt); }),
             a->opt.odometry);
         return 0;
       }});
}

struct TumArgs : CommonArgs {
  std::string T_robot_camera;
  TumImportOptions opt;
};

void register_import_tum(CLI::App* imp) {
  auto* tum = imp->add_subcommand(
      "tum", "TUM RGB-D layout: rgb.txt, depth.txt, groundtruth.txt, rgb/ and depth/ images");
  auto a = std::make_shared<TumArgs>();
  add_common(tum, *a, a->opt.drift, a->opt.stride, a->opt.offset,
             "gt (exact) or drift (ground truth + drift model)");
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
  commands().push_back(
      {tum, [a] {
         if (!a->T_robot_camera.empty())
           a->opt.T_robot_camera = parse_transform(a->T_robot_camera, "--T-robot-camera");
         if (a->odometry != "gt" && a->odometry != "drift")
           throw InputError(
               "--odometry must be 'gt' or 'drift' (TUM RGB-D has "
               "no stereo), not '" +
               a->odometry + "'");
         a->opt.odometry = parse_import_odometry(a->odometry);
         print_report(
             a->out,
             import_into(*a, [&](const auto& out) { return import_tum(a->src, out, a->opt); }),
             a->opt.odometry);
         return 0;
       }});
}

struct EurocArgs : CommonArgs {
  std::string T_robot_body;
  EurocImportOptions opt;
};

void register_import_euroc(CLI::App* imp) {
  auto* euroc = imp->add_subcommand(
      "euroc",
      "EuRoC MAV layout: mav0/cam0, mav0/cam1 (data.csv, data/, sensor.yaml), "
      "mav0/state_groundtruth_estimate0/data.csv; the stereo pair is rectified");
  auto a = std::make_shared<EurocArgs>();
  add_common(euroc, *a, a->opt.drift, a->opt.stride, a->opt.offset, kStereoOdometryHelp);
  euroc->add_option("--T-robot-body", a->T_robot_body,
                    "Body (IMU) frame in the robot frame, 12 or 16 row-major numbers; the camera "
                    "follows from sensor.yaml's T_BS (default: robot x = body z, robot y = "
                    "-body y, robot z = body x, the EuRoC VI-sensor)");
  euroc
      ->add_option("--alpha", a->opt.alpha,
                   "Rectification scaling: 0 keeps only valid pixels, 1 keeps all source pixels")
      ->capture_default_str();
  commands().push_back(
      {euroc, [a] {
         if (!a->T_robot_body.empty())
           a->opt.T_robot_body = parse_transform(a->T_robot_body, "--T-robot-body");
         a->opt.odometry = parse_import_odometry(a->odometry);
         print_report(
             a->out,
             import_into(*a, [&](const auto& out) { return import_euroc(a->src, out, a->opt); }),
             a->opt.odometry);
         return 0;
       }});
}

}  // namespace

void register_import(CLI::App& app) {
  auto* imp = app.add_subcommand("import", "Convert a recording into a run directory");
  imp->require_subcommand(1);
  register_import_kitti(imp);
  register_import_tum(imp);
  register_import_euroc(imp);
}

}  // namespace retrace::cli
