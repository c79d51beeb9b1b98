// `retrace repeat RUN_DIR --map MAP --out DIR`: open-loop repeat over a recording. Every frame is
// localised against the map (with the full Repeater and its planner when the run has a laser);
// nothing is driven, so this measures localisation on real data against its ground truth.
#include "cli/commands.hpp"
#include "cli/defaults.hpp"
#include "cli/progress.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/input_file.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/output_path.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/config/yaml.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/repeat/repeater.hpp"
#include "retrace/viz/canvas.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <sstream>

namespace retrace::cli {
namespace {
namespace fs = std::filesystem;

struct RepeatArgs {
  std::string run_dir, map, out, vocab, config;
  bool force = false;
};

struct FrameResult {
  int index = 0;
  double time_s = 0;
  std::optional<Localization> loc;
  double step_ms = 0;
  double localize_ms = 0;  ///< the Localizer's share of the step (place recognition and PnP)
  std::optional<double> err_m, err_deg;              ///< against ground truth, when known
  std::optional<std::pair<double, double>> command;  ///< v, w from the planner
  std::string status;
};

/// Localisation error of T_k_c in the robot plane: the true planar pose of the frame's robot in
/// the keyframe's robot (from both ground truths) against the estimate mapped through
/// T_robot_camera. Height, roll and pitch are not in planar ground truth, so not compared.
void planar_error(const Map& map, const FrameRecord& rec, FrameResult& r) {
  if (!r.loc || !rec.ground_truth) return;
  const auto& kgt = map.at(r.loc->keyframe).teach_ground_truth;
  if (!kgt) return;
  const SE3& T_r_c = map.T_robot_camera();
  const Pose2 truth = Pose2::from_se3(kgt->to_se3().inverse() * rec.ground_truth->to_se3());
  const Pose2 est = Pose2::from_se3(T_r_c * r.loc->T_k_c * T_r_c.inverse());
  r.err_m = std::hypot(est.x - truth.x, est.y - truth.y);
  r.err_deg = std::abs(wrap_angle(est.yaw - truth.yaw)) * 180 / M_PI;
}

/// Without a laser: the RouteLocalizer alone (predicted as the Repeater's is), starting anew
/// after a frame without odometry.
std::vector<FrameResult> localize_only(const RunDir& run, const Map& map, const Vocabulary& voc,
                                       const RepeatConfig& cfg, ProgressBar& bar) {
  RouteLocalizer route(map, voc, cfg.localizer);
  const Frontend frontend(cfg.frontend);
  const SE3& T_r_c = map.T_robot_camera();
  std::vector<FrameResult> out;
  LimitedWarnings warnings("unreadable images");
  const auto& frames = run.frames();
  std::vector<size_t> unconfirmed;  // frames matched without prediction, awaiting confirmation
  for (size_t i = 0; i < frames.size(); ++i) {
    FrameResult r;
    r.index = frames[i].index, r.time_s = frames[i].time_s;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      const FrameFeatures f = frontend.extract(run.left(static_cast<int>(i)));
      if (!frames[i].odom.finite()) {
        route.forget();  // the next prediction would compose unknown odometry
        r.status = "no odometry";
      } else {
        const auto tl = std::chrono::steady_clock::now();
        r.loc = route.localize(f, frames[i].odom.to_se3() * T_r_c);
        r.localize_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tl)
                .count();
        r.status = r.loc ? "localised" : "lost";
        // The frames a match confirmed were localised too (offline, nothing waits for them).
        const auto& earlier = route.confirmed_earlier();
        for (size_t j = 0; j < earlier.size() && j < unconfirmed.size(); ++j) {
          const size_t k = unconfirmed[unconfirmed.size() - earlier.size() + j];
          out[k].loc = earlier[j], out[k].status = "localised";
          planar_error(map, frames[k], out[k]);
        }
        if (route.confirming())
          unconfirmed.push_back(i);
        else
          unconfirmed.clear();
      }
    } catch (const ImageSizeError&) {
      throw;
    } catch (const InputError& e) {
      warnings.warn(e.what());
      r.status = "no image";
    }
    r.step_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    planar_error(map, frames[i], r);
    out.push_back(std::move(r));
    bar.update(static_cast<double>(i + 1) / frames.size());
  }
  warnings.summary();
  return out;
}

/// With a laser: the full Repeater, so the planner's command is recorded too.
std::vector<FrameResult> repeat_with_laser(const RunDir& run, Map& map, const Vocabulary& voc,
                                           const RepeatConfig& cfg, ProgressBar& bar) {
  Repeater repeater(map, voc, run.calibration().stereo, run.calibration().laser, cfg);
  std::vector<FrameResult> out;
  LimitedWarnings warnings("unreadable images");
  const auto& frames = run.frames();
  for (size_t i = 0; i < frames.size(); ++i) {
    FrameResult r;
    r.index = frames[i].index, r.time_s = frames[i].time_s;
    if (!frames[i].odom.finite()) {
      r.status = "no odometry";  // skipped: the repeater needs odometry every step
      out.push_back(std::move(r));
      continue;
    }
    RepeatInput in;
    try {
      in.left = run.left(static_cast<int>(i));
    } catch (const ImageSizeError&) {
      throw;
    } catch (const InputError& e) {
      warnings.warn(e.what());  // the repeater sees a missing camera frame
    }
    // The second image gives the frames the repeat keeps to expand the map their 3D points.
    try {
      if (run.has_right())
        in.right = run.right(static_cast<int>(i));
      else if (run.has_depth())
        in.depth = run.depth(static_cast<int>(i));
    } catch (const ImageSizeError&) {
      throw;
    } catch (const InputError& e) {
      warnings.warn(e.what());  // this frame, if unmatched, is not kept
    }
    in.odom = frames[i].odom;
    in.scan = &run.laser(static_cast<int>(i));
    in.time_s = frames[i].time_s;
    const RepeatOutput o = repeater.step(in);
    r.loc = o.localization;
    r.step_ms = o.timings.total_ms;
    r.localize_ms = o.timings.localize_ms;
    r.command = std::make_pair(o.v, o.w);
    r.status = to_string(o.status);
    planar_error(map, frames[i], r);
    out.push_back(std::move(r));
    bar.update(static_cast<double>(i + 1) / frames.size());
  }
  warnings.summary();
  return out;
}

void write_csv(const fs::path& file, const std::vector<FrameResult>& rs, const Map& map) {
  std::ostringstream f;
  f.precision(9);
  f << "index,time_s,status,keyframe,keyframe_position,expanded,inliers,matches,"
       "tx,ty,tz,rx,ry,rz,err_m,err_deg,step_ms,v,w,localize_ms\n";
  for (const auto& r : rs) {
    f << r.index << ',' << r.time_s << ',' << r.status << ',';
    if (r.loc) {
      const Eigen::AngleAxisd aa(r.loc->T_k_c.linear());
      const Vec3 rv = aa.angle() * aa.axis();
      const Vec3 t = r.loc->T_k_c.translation();
      f << r.loc->keyframe.value << ',' << map.position(r.loc->keyframe) << ','
        << (r.loc->expanded ? std::to_string(r.loc->expanded->value) : "") << ',' << r.loc->inliers
        << ',' << r.loc->matches << ',' << t.x() << ',' << t.y() << ',' << t.z() << ',' << rv.x()
        << ',' << rv.y() << ',' << rv.z() << ',';
    } else {
      f << ",,,,,,,,,,,";
    }
    f << (r.err_m ? std::to_string(*r.err_m) : "") << ','
      << (r.err_deg ? std::to_string(*r.err_deg) : "") << ',' << r.step_ms << ',';
    if (r.command)
      f << r.command->first << ',' << r.command->second;
    else
      f << ',';
    f << ',' << r.localize_ms << '\n';
  }
  write_text_file(file, f.str());
}

/// Distance driven by wheel odometry over the run's frames (frames without odometry skipped).
double odometry_distance(const std::vector<FrameRecord>& frames) {
  double d = 0;
  const FrameRecord* prev = nullptr;
  for (const auto& f : frames) {
    if (!f.odom.finite()) continue;
    if (prev) d += std::hypot(f.odom.x - prev->odom.x, f.odom.y - prev->odom.y);
    prev = &f;
  }
  return d;
}

nlohmann::json summarise(const std::vector<FrameResult>& rs, bool laser, double distance_m) {
  std::vector<double> em, ed, ms, inliers, loc_ms;
  int localised = 0;
  for (const auto& r : rs) {
    localised += r.loc.has_value();
    if (r.loc) inliers.push_back(r.loc->inliers);
    ms.push_back(r.step_ms);
    loc_ms.push_back(r.localize_ms);
    if (r.err_m) em.push_back(*r.err_m), ed.push_back(*r.err_deg);
  }
  nlohmann::json j{{"frames", rs.size()},
                   {"localised", localised},
                   {"localisation_rate", rs.empty() ? 0.0 : double(localised) / rs.size()},
                   {"distance_m", distance_m},
                   {"localisations_per_m", distance_m > 0 ? localised / distance_m : 0.0},
                   {"inliers_median", stats::median(inliers)},
                   {"inliers_p10", stats::quantile(inliers, 0.1)},
                   {"with_planner", laser},
                   {"step_ms_median", stats::median(ms)},
                   {"step_ms_p90", stats::quantile(ms, 0.9)},
                   {"localize_ms_median", stats::median(loc_ms)}};
  if (!em.empty())
    j["error"] = {{"frames", em.size()},
                  {"translation_m_median", stats::median(em)},
                  {"translation_m_p90", stats::quantile(em, 0.9)},
                  {"translation_m_max", stats::quantile(em, 1.0)},
                  {"yaw_deg_median", stats::median(ed)},
                  {"yaw_deg_p90", stats::quantile(ed, 0.9)},
                  {"yaw_deg_max", stats::quantile(ed, 1.0)}};
  return j;
}

/// Top-down plot in ground truth (odometry when there is none): keyframes, repeat frames
/// (green localised, red lost), a line from each frame to its matched keyframe, start and end
/// marks of the repeat, a grid and a scale bar.
void plot(const fs::path& file, const RunDir& run, const Map& map,
          const std::vector<FrameResult>& rs) {
  auto robot_pos = [](const std::optional<Pose2>& gt, const Pose2& odom) {
    const Pose2& p = gt ? *gt : odom;
    return Vec2(p.x, p.y);
  };
  std::vector<Vec2> all;
  for (const auto& k : map.keyframes())
    all.push_back(robot_pos(k.teach_ground_truth, k.teach_odom));
  for (const auto& f : run.frames()) all.push_back(robot_pos(f.ground_truth, f.odom));
  const auto [lo, hi] = TopDownCanvas::bounds(all, 2.0);
  const double span = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  TopDownCanvas c(lo, hi, std::clamp(900.0 / std::max(span, 1.0), 5.0, 80.0));
  c.grid_and_scale_bar();
  const bool truth = !run.frames().empty() && run.frames().front().ground_truth.has_value();
  c.title("repeat: " + run.path().filename().string() +
          (truth ? " (positions: ground truth)" : " (positions: odometry, no ground truth)"));
  c.legend("keyframes (teach)", {200, 80, 0});
  c.legend("frame localised", {0, 160, 0});
  c.legend("frame lost", {0, 0, 220});
  std::vector<Vec2> path;
  for (size_t i = 0; i < rs.size(); ++i) {
    const Vec2 p = robot_pos(run.frames()[i].ground_truth, run.frames()[i].odom);
    path.push_back(p);
    if (rs[i].loc) {
      const auto& k = map.at(rs[i].loc->keyframe);
      c.line(p, robot_pos(k.teach_ground_truth, k.teach_odom), {160, 160, 160});
    }
  }
  for (const auto& k : map.keyframes())
    c.dot(robot_pos(k.teach_ground_truth, k.teach_odom), {200, 80, 0}, 4, false);
  if (!path.empty()) c.start_end(path.front(), path.back());
  for (size_t i = 0; i < rs.size(); ++i)
    c.dot(path[i], rs[i].loc ? cv::Scalar(0, 160, 0) : cv::Scalar(0, 0, 220), 2);
  c.save(file);
}

int run_repeat(const RepeatArgs& a) {
  const auto vocab_path = a.vocab.empty() ? default_vocabulary() : fs::path(a.vocab);
  // Written as a whole: a failed repeat leaves no new CSV beside an old plot.
  PendingOutput pending(a.out, OutputKind::Folder, "output folder",
                        {{a.run_dir, "input run directory"},
                         {a.map, "input map"},
                         {vocab_path, "input vocabulary"},
                         {a.config, "input config"}},
                        a.force);
  const RunDir run(a.run_dir);
  check_run_for_repeat(run);
  Map map = Map::load(a.map);
  const Vocabulary voc = Vocabulary::load(vocab_path);
  const RepeatConfig cfg = load_config_file<RepeatConfig>(a.config);
  const auto& cam = run.calibration().stereo.left;
  if (cam.width != map.camera().width || cam.height != map.camera().height)
    throw InputError("repeat: " + (fs::path(a.run_dir) / "calibration.json").string() +
                     " camera is " + std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                     ", the map's " + std::to_string(map.camera().width) + "x" +
                     std::to_string(map.camera().height));
  if (const std::string d = camera_mount_difference(map, run.calibration().T_robot_camera,
                                                    cfg.mount_tolerance_m, cfg.mount_tolerance_deg);
      !d.empty())
    throw InputError("repeat: " + (fs::path(a.run_dir) / "calibration.json").string() + ": " + d +
                     " (repeat.mount_tolerance_m, mount_tolerance_deg)");
  log().info("repeat config:\n{}", to_yaml_string(cfg));
  ProgressBar bar("repeat");
  const bool laser = run.has_laser();
  const auto rs =
      laser ? repeat_with_laser(run, map, voc, cfg, bar) : localize_only(run, map, voc, cfg, bar);
  bar.finish();
  const fs::path out = pending.temp();
  write_csv(out / "frames.csv", rs, map);
  const nlohmann::json j = summarise(rs, laser, odometry_distance(run.frames()));
  write_text_file(out / "summary.json", j.dump(2) + "\n");
  plot(out / "plot.png", run, map, rs);
  pending.commit();
  std::printf("repeat %s: %d of %zu frames localised (%.1f %%), step %.1f ms median",
              a.run_dir.c_str(), j["localised"].get<int>(), rs.size(),
              100 * j["localisation_rate"].get<double>(), j["step_ms_median"].get<double>());
  if (j.contains("error"))
    std::printf("; error median %.3f m, %.3f deg (p90 %.3f m, %.3f deg)",
                j["error"]["translation_m_median"].get<double>(),
                j["error"]["yaw_deg_median"].get<double>(),
                j["error"]["translation_m_p90"].get<double>(),
                j["error"]["yaw_deg_p90"].get<double>());
  std::printf("\n");
  return 0;
}

}  // namespace

void register_repeat(CLI::App& app) {
  auto* rep = app.add_subcommand(
      "repeat", "Open-loop repeat over a recorded run: localise every frame against a map");
  auto a = std::make_shared<RepeatArgs>();
  rep->add_option("run_dir", a->run_dir, "Run directory (docs/run-directory.md)")->required();
  rep->add_option("--map", a->map, "Map file from `retrace teach`")->required();
  rep->add_option("--out", a->out, "Output folder: frames.csv, summary.json, plot.png")->required();
  rep->add_option("--vocab", a->vocab, "Vocabulary file (default: data/vocab/default.rvoc)");
  rep->add_option("--config", a->config, "Repeat config YAML (fields of RepeatConfig)");
  rep->add_flag("--force", a->force, "Replace an existing non-empty output folder");
  commands().push_back({rep, [a] { return run_repeat(*a); }});
}

}  // namespace retrace::cli
