#include "sim/closed_loop.hpp"

#include "methods/registry.hpp"
#include "retrace/common/binary_io.hpp"
#include "retrace/common/log.hpp"
#include "retrace/common/stats.hpp"
#include "retrace/method/mission_method.hpp"
#include "retrace/network/junctions.hpp"
#include "retrace/network/mission.hpp"
#include "retrace/viz/canvas.hpp"
#include "sim/metrics.hpp"
#include "sim/sim_teach_drive.hpp"

#include <algorithm>
#include <functional>
#include <sstream>

namespace retrace::sim {
namespace {

struct TeachOutcome {
  Map map;
  std::vector<Vec2> path;
  Pose2 end;
  int keyframes_raw = 0;
  double drift_percent = 0;
};

/// The simulator's teach drive, also giving the method the frames it keeps (a baseline's own
/// keyframes) from the same drive: a frame either keeps is rendered once.
class MethodRecordingDrive : public TeachDrive {
 public:
  MethodRecordingDrive(SimTeachDrive& inner, TeachRepeatMethod& method)
      : inner_(inner), method_(method) {}
  std::optional<DriveFrame> next() override {
    std::optional<DriveFrame> d = inner_.next();
    cached_ = false;
    if (d && d->odom.finite() && method_.wants_teach_frame(d->odom, d->last)) {
      frame_ = TeachFrame{};
      inner_.images(frame_);
      cached_ = true;
      method_.teach_frame(frame_.left, d->odom, d->last);
    }
    return d;
  }
  void images(TeachFrame& f) override {
    if (!cached_) return inner_.images(f);
    f.left = frame_.left;
    f.right = frame_.right;
  }
  double progress() const override { return inner_.progress(); }

 private:
  SimTeachDrive& inner_;
  TeachRepeatMethod& method_;
  TeachFrame frame_;
  bool cached_ = false;
};

TeachOutcome teach_in_sim(const Scenario& s, const Vocabulary& voc, const ClosedLoopOptions& opt,
                          TeachRepeatMethod& method) {
  Simulator sim(s, Phase::Teach, opt.sim, opt.seed);
  const Calibration calib = sim.calibration();
  Teacher teacher(voc, calib.stereo, calib.T_robot_camera, method.teach_config());
  const double timeout = 3.0 * s.route_length() / s.teach_speed + 30;
  SimTeachDrive sim_drive(sim, s.teach_route, s.teach_speed, 1.0 / opt.sim.camera_rate_hz, timeout);
  MethodRecordingDrive drive(sim_drive, method);
  drive_teach(teacher, drive, [&](double f, const std::string&) {
    if (opt.progress) opt.progress(0.3 * f, "teach");
  });
  if (!sim_drive.reached_end())
    throw InputError("scenario '" + s.name +
                     "': the scripted teach operator did not reach the route's end in time");
  TeachOutcome t;
  t.path = sim_drive.path();
  t.end = sim.ground_truth();
  const SE3 T_w_o = sim.start_pose().to_se3();
  const Vec2 odom_end = (T_w_o * sim.odometry().to_se3()).translation().head<2>();
  t.drift_percent =
      100 * (odom_end - Vec2(t.end.x, t.end.y)).norm() / std::max(1e-6, sim.distance());
  t.keyframes_raw = teacher.stats().keyframes_raw;
  t.map = teacher.finish();
  return t;
}

void plot(const ClosedLoopReport& r, const Scenario& s, const std::vector<Vec2>& taught,
          const std::vector<Vec2>& repeat, const std::vector<Vec2>& matched,
          const std::vector<Vec2>& expanded, const std::filesystem::path& file) {
  auto pts = world_outline_points(s);
  pts.insert(pts.end(), repeat.begin(), repeat.end());
  auto [lo, hi] = TopDownCanvas::bounds(pts, 0.5);
  TopDownCanvas c(lo, hi, 40);
  c.grid_and_scale_bar();
  draw_world(c, s, true);
  c.polyline(taught, cv::Scalar(0, 170, 0), 3);
  c.polyline(repeat, cv::Scalar(200, 80, 0), 2);
  for (const auto& p : matched) c.dot(p, cv::Scalar(150, 0, 150), 2);
  for (const auto& p : expanded) c.dot(p, cv::Scalar(0, 140, 255), 4, false);
  if (!taught.empty()) c.dot(taught.back(), cv::Scalar(0, 120, 0), 6, false);
  if (!repeat.empty()) c.start_end(repeat.front(), repeat.back());
  c.title(fmt::format("{} / {} / seed {}: {} (end error {:.3f} m)", r.scenario, r.method, r.seed,
                      r.success ? "SUCCESS" : "FAILURE", r.endpoint_error_m));
  c.legend("taught path", cv::Scalar(0, 170, 0));
  c.legend("repeat path", cv::Scalar(200, 80, 0));
  c.legend("localised against the map", cv::Scalar(150, 0, 150));
  c.legend("expanded frames", cv::Scalar(0, 140, 255));
  c.legend("obstacles", cv::Scalar(0, 200, 255));
  c.save(file);
}

/// The taught and the repeat path as `phase,x,y` rows: the bench overlays all methods' repeats.
void write_paths(const std::filesystem::path& file, const std::vector<Vec2>& taught,
                 const std::vector<Vec2>& repeat) {
  std::ostringstream csv;
  csv << "phase,x,y\n";
  for (const auto& p : taught) csv << "teach," << p.x() << ',' << p.y() << '\n';
  for (const auto& p : repeat) csv << "repeat," << p.x() << ',' << p.y() << '\n';
  write_text_file(file, csv.str());
}

/// The report's outcome fields, the same for every method: how the run ended against what the
/// scenario expects, where the robot stopped, and how closely it followed the taught path.
void fill_outcome(ClosedLoopReport& r, const Simulator& sim, const Scenario& s,
                  const TeachOutcome& taught, RepeatStatus status, bool timeout,
                  const std::string& message, double met_obstacle_s,
                  const std::vector<Vec2>& path) {
  const Pose2 end = sim.ground_truth();
  r.arrived = status == RepeatStatus::Arrived;
  r.timeout = timeout;
  r.repeat_status = to_string(status);
  r.message = message;
  r.status = r.timeout ? "timeout" : r.repeat_status;
  r.contacts = sim.contacts();
  if (!r.contacts.empty()) r.status = "collided";
  r.expected = s.repeat.expect_blocked ? "blocked" : "arrive";
  r.endpoint_error_m = std::hypot(end.x - taught.end.x, end.y - taught.end.y);
  r.stopped_x = end.x, r.stopped_y = end.y;
  r.collisions = sim.collisions();
  r.duration_s = sim.time();
  if (status == RepeatStatus::Blocked && met_obstacle_s >= 0)
    r.blocked_after_s = sim.time() - met_obstacle_s;
  r.success = run_succeeded(r.arrived, status == RepeatStatus::Blocked, r.endpoint_error_m,
                            r.collisions, s.repeat.expect_blocked);
  r.path_rms_m = path_rms(path, taught.path);
  r.repeat_distance_m = sim.distance();
  const Vec2 odom_end =
      (sim.start_pose().to_se3() * sim.odometry().to_se3()).translation().head<2>();
  r.repeat_odometry_drift_percent =
      100 * (odom_end - Vec2(end.x, end.y)).norm() / std::max(1e-6, sim.distance());
}

/// At trace level: how far a match puts the camera from where it truly is (the keyframe's
/// teach-time ground truth against the robot's now), along the camera's axis and beside it.
void trace_match_error(const Map& map, const Localization& loc, const Pose2& gt, double now) {
  const auto& kf_truth = map.at(loc.keyframe).teach_ground_truth;
  if (!kf_truth || !log().should_log(spdlog::level::trace)) return;
  const SE3& T_r_c = map.T_robot_camera();
  const SE3 T_k_c_true = (kf_truth->to_se3() * T_r_c).inverse() * gt.to_se3() * T_r_c;
  const Vec3 e = (T_k_c_true.inverse() * loc.T_k_c).translation();
  log().trace(
      "sim t={:.1f}s: the match to keyframe {} is {:.2f} m ahead of the truth, {:.2f} m "
      "beside it",
      now, loc.keyframe.value, e.z(), e.x());
}

}  // namespace

nlohmann::json contacts_json(const std::vector<Contact>& contacts) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& c : contacts)
    j.push_back({{"time_s", c.time_s},
                 {"kind", c.kind},
                 {"name", c.name},
                 {"robot_speed", c.robot_speed},
                 {"robot_moving_towards", c.robot_moving_towards}});
  return j;
}

/// Distance from p to the nearest repeat-time obstacle's footprint (boxes as rectangles).
double distance_to_obstacles(const Scenario& s, const Vec2& p) {
  double best = 1e18;
  for (const Box& b : s.repeat.obstacles) {
    const double c = std::cos(b.yaw), sn = std::sin(b.yaw);
    const Vec2 d = p - b.center;
    const Vec2 local(c * d.x() + sn * d.y(), -sn * d.x() + c * d.y());
    const Vec2 out(std::max(0.0, std::abs(local.x()) - b.size.x() / 2),
                   std::max(0.0, std::abs(local.y()) - b.size.y() / 2));
    best = std::min(best, out.norm());
  }
  return best;
}

namespace {

/// The repeat drive, one loop for every method: render what the method needs, step it, send its
/// command, until it ends or the time is up; then the outcome and the files.
/// Called once a run is scored, before its files are written: a mission knows its taught path
/// (the one it planned) only then, and says what became of the mission.
using ScoreHook = std::function<void(ClosedLoopReport&, std::vector<Vec2>& taught_path,
                                     const std::vector<Vec2>& path)>;

void repeat_in_sim(const Scenario& s, const ClosedLoopOptions& opt, const TeachOutcome& taught_in,
                   TeachRepeatMethod& method, ClosedLoopReport& r, const ScoreHook& hook = {},
                   double route_length_m = -1) {
  TeachOutcome taught = taught_in;
  const double route_m = route_length_m >= 0 ? route_length_m : s.route_length();
  Simulator sim(s, Phase::Repeat, opt.sim, opt.seed * 7919 + 17);
  const Calibration calib = sim.calibration();
  method.start_repeat({.stereo = calib.stereo,
                       .laser = calib.laser,
                       .footprint_length = sim.robot().footprint_length(),
                       .footprint_width = sim.robot().footprint_width()});
  const double period = 1.0 / opt.sim.camera_rate_hz;
  const double timeout = opt.timeout_factor * route_m / s.teach_speed + 60;
  std::vector<Vec2> path, matched, pending, expanded;
  std::vector<double> step_ms, fe_ms, loc_ms, plan_ms;
  RepeatStatus status = RepeatStatus::Localising;
  std::string message;
  int last_expanded = 0;
  double met_obstacle_s = -1;
  Vec2 still_at(sim.ground_truth().x, sim.ground_truth().y);
  double still_since = 0;
  bool pushing = false;
  while (sim.time() < timeout) {
    const Pose2 gt = sim.ground_truth();
    const Vec2 p(gt.x, gt.y);
    path.push_back(p);
    if (met_obstacle_s < 0 && distance_to_obstacles(s, p) < 1.5) met_obstacle_s = sim.time();
    const bool want_right = method.wants_right_image();
    const StereoImages img = sim.render(want_right);
    std::optional<LaserScan> scan;
    if (method.uses_laser()) scan = sim.laser();
    RepeatInput in;
    in.left = img.left;
    in.right = img.right;
    in.odom = sim.odometry();
    in.scan = scan ? &*scan : nullptr;
    in.time_s = sim.time();
    const MethodStep step = method.repeat_step(in);
    const RepeatOutput& out = step.out;
    status = out.status;
    message = out.message;
    step_ms.push_back(out.timings.total_ms);
    fe_ms.push_back(out.timings.frontend_ms);
    loc_ms.push_back(out.timings.localize_ms);
    plan_ms.push_back(out.timings.plan_ms);
    if (step.localised) {
      matched.push_back(p);
      if (out.localization && method.map())
        trace_match_error(*method.map(), *out.localization, gt, sim.time());
    }
    if (want_right && !step.localised) pending.push_back(p);
    const int expanded_now = method.repeat_stats().expanded_frames;
    if (expanded_now > last_expanded) {
      expanded.insert(
          expanded.end(),
          pending.end() - std::min<size_t>(pending.size(), expanded_now - last_expanded),
          pending.end());
      last_expanded = expanded_now;
      pending.clear();
    } else if (step.localised) {
      pending.clear();
    }
    if (is_final(status)) break;
    if (method.blind()) {
      // Without a laser the method pushes against what it meets: 15 s of contact without
      // progress ends the run.
      if ((p - still_at).norm() > 0.1) still_at = p, still_since = sim.time();
      if (!sim.contacts().empty() && sim.time() - still_since > 15) {
        pushing = true;
        message = "in contact and not moving for 15 s: run ended";
        break;
      }
    }
    sim.set_command(out.v, out.w);
    sim.step(period);
    if (opt.progress && path.size() % 20 == 0)
      opt.progress(0.3 + 0.7 * std::min(1.0, sim.time() / (route_m / s.teach_speed * 1.3)),
                   fmt::format("repeat, {} goals, {}", out.goals, to_string(status)));
  }
  fill_outcome(r, sim, s, taught, status, !is_final(status) && !pushing, message, met_obstacle_s,
               path);
  const RepeatStats st = method.repeat_stats();
  r.route_driven_fraction = method.route_progress();
  r.detours = st.detours;
  r.waits = st.waits;
  r.localizations = st.localizations;
  r.frames = st.frames;
  r.expanded_frames = st.expanded_frames;
  r.hidden_frames = st.hidden_frames;
  r.blank_frames = st.blank_frames;
  r.longest_unmatched_m = st.longest_unmatched_m;
  r.step_ms_median = stats::median(step_ms, 0);
  r.frontend_ms_median = stats::median(fe_ms, 0);
  r.localize_ms_median = stats::median(loc_ms, 0);
  r.plan_ms_median = stats::median(plan_ms, 0);
  r.step_ms_p99 = stats::quantile(step_ms, 0.99, 0);
  r.frontend_ms_p99 = stats::quantile(fe_ms, 0.99, 0);
  r.localize_ms_p99 = stats::quantile(loc_ms, 0.99, 0);
  r.plan_ms_p99 = stats::quantile(plan_ms, 0.99, 0);
  if (hook) hook(r, taught.path, path);
  if (!opt.out.empty()) {
    write_text_file(opt.out / "report.json", r.to_json().dump(2) + "\n");
    plot(r, s, taught.path, path, matched, expanded, opt.out / "plot.png");
    write_paths(opt.out / "path.csv", taught.path, path);
    if (opt.save_expanded && method.map()) {
      Map& map = *method.map();
      if (!r.arrived && !opt.learn_unfinished && map.current_experience())
        if (const size_t n = map.forget_experience(*map.current_experience()))
          log().info(
              "the repeat ended {}: its {} expanded frames are not kept in the saved map "
              "(--learn-unfinished keeps them)",
              r.status, n);
      if (opt.repeat.expansion_cap_per_keyframe > 0)
        map.prune_expanded(static_cast<size_t>(opt.repeat.expansion_cap_per_keyframe));
      map.save(opt.out / "map-expanded.rmap");
    }
  }
}

}  // namespace

std::optional<Pose2> mission_start_pose(const Scenario& s, const std::string& from) {
  if (from.rfind("pose:", 0) == 0) {
    double x = 0, y = 0, yaw = 0;
    char tail = 0;
    if (std::sscanf(from.c_str() + 5, "%lf,%lf,%lf%c", &x, &y, &yaw, &tail) != 3 ||
        !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(yaw))
      throw InputError("start " + from + ": expected pose:X,Y,YAW_DEG");
    return Pose2{x, y, yaw * M_PI / 180};
  }
  const auto at = from.find('@');
  if (at == std::string::npos) {
    if (!from.empty() && s.start_place != from && s.end_place != from &&
        std::none_of(s.more_routes.begin(), s.more_routes.end(), [&](const TeachRoute& t) {
          return t.start_place == from || t.end_place == from;
        }))
      throw InputError("start " + from +
                       ": no route end of the scenario is named so (or give "
                       "ROUTE@METRES[,LEFT_M,YAW_DEG] or pose:X,Y,YAW_DEG)");
    return std::nullopt;
  }
  const std::string name = from.substr(0, at);
  const std::vector<Vec2>* line = name == s.route_name ? &s.teach_route : nullptr;
  for (const TeachRoute& t : s.more_routes)
    if (t.name == name) line = &t.waypoints;
  double along = 0, left = 0, yaw_deg = 0;
  char tail = 0;
  const int n = std::sscanf(from.c_str() + at + 1, "%lf,%lf,%lf%c", &along, &left, &yaw_deg, &tail);
  if (!line) throw InputError("start " + from + ": the scenario has no route " + name);
  if ((n != 1 && n != 3) || !(along >= 0) || !std::isfinite(left) || !std::isfinite(yaw_deg))
    throw InputError("start " + from + ": expected ROUTE@METRES or ROUTE@METRES,LEFT_M,YAW_DEG");
  for (size_t i = 0; i + 1 < line->size(); ++i) {
    const Vec2 d = (*line)[i + 1] - (*line)[i];
    if (along <= d.norm() || i + 2 == line->size()) {
      const Vec2 u = d.normalized(), p = (*line)[i] + std::min(along, d.norm()) * u;
      const Vec2 q = p + left * Vec2(-u.y(), u.x());
      return Pose2{q.x(), q.y(), std::atan2(u.y(), u.x()) + yaw_deg * M_PI / 180};
    }
    along -= d.norm();
  }
  throw InputError("start " + from + ": route " + name + " has no length");
}

namespace {

/// Teaches every route of the scenario, one after another (the robot put at each one's start),
/// and links each to those before it by junctions. The taught paths come back per route.
RouteNetwork teach_network(const Scenario& s, const Vocabulary& voc, const ClosedLoopOptions& opt,
                           ClosedLoopReport& r) {
  std::vector<TeachRoute> routes{{s.route_name, s.teach_route, s.start_place, s.end_place}};
  routes.insert(routes.end(), s.more_routes.begin(), s.more_routes.end());
  RouteNetwork net;
  for (const TeachRoute& tr : routes) {
    Scenario sk = s;
    sk.teach_route = tr.waypoints;
    const std::unique_ptr<TeachRepeatMethod> teacher = make_method(
        "ours", MethodOptions{.vocabulary = &voc, .teach = opt.teach, .repeat = opt.repeat});
    TeachOutcome t = teach_in_sim(sk, voc, opt, *teacher);
    r.keyframes_raw += t.keyframes_raw;
    r.keyframes_clustered += static_cast<int>(t.map.size());
    std::vector<Junction> junctions;
    const uint32_t k = add_taught_route(net, tr.name, std::move(t.map), voc, &junctions);
    if (!tr.start_place.empty()) net.add_place(tr.start_place, net.route_start(k));
    if (!tr.end_place.empty()) net.add_place(tr.end_place, net.route_end(k));
    log().info("network: route {} taught, {} keyframes, {} junctions to the routes before it",
               tr.name, net.route(k).map.size(), junctions.size());
  }
  return net;
}

/// The robot's taught pose at a network keyframe (world frame).
Pose2 taught_pose(const RouteNetwork& net, const NodeRef& n) {
  const auto& g = net.keyframe(n).teach_ground_truth;
  if (!g) throw InputError("keyframe " + net.describe(n) + " has no taught ground truth");
  return *g;
}

/// How far from the truth a fix puts the robot (world frame, metres).
double fix_error_m(const RouteNetwork& net, const NetworkFix& fix, const Pose2& truth,
                   const SE3& T_robot_camera) {
  const SE3 T_w_r = taught_pose(net, fix.node).to_se3() * T_robot_camera * fix.match.T_k_c *
                    T_robot_camera.inverse();
  return (T_w_r.translation().head<2>() - Vec2(truth.x, truth.y)).norm();
}

/// A mission over the scenario's route network: teach its routes, localise the robot on the
/// network where it stands, plan to the goal place, and repeat along the path as one chain.
ClosedLoopReport run_mission(const Scenario& s, const Vocabulary& voc, ClosedLoopOptions opt) {
  if (opt.method != "ours")
    throw InputError("method '" + opt.method + "' has no route network: missions are ours");
  ClosedLoopReport r;
  r.scenario = s.name, r.method = opt.method, r.seed = opt.seed;
  r.mission = ClosedLoopReport::Mission{};
  ClosedLoopReport::Mission& m = *r.mission;
  m.from = opt.from.empty() ? s.repeat.from : opt.from;
  m.to = opt.to.empty() ? s.repeat.to : opt.to;
  if (m.to.empty()) throw InputError("a mission needs a place to go to (--to PLACE)");
  // A given network needs no teach: its keyframes keep their taught ground truth.
  RouteNetwork net =
      opt.map_in.empty() ? teach_network(s, voc, opt, r) : RouteNetwork::load(opt.map_in);
  if (!opt.map_in.empty()) {
    r.keyframes_clustered = static_cast<int>(net.keyframes());
    for (const Route& route : net.routes())
      r.keyframes_raw += static_cast<int>(route.map.raw_keyframes);
  }
  const NodeRef goal = net.resolve(m.to);
  if (!opt.out.empty()) {
    std::filesystem::create_directories(opt.out);
    net.save(opt.out / "map.rmap");
  }
  // A place starts at its taught pose (then the scenario's start offset); a point along a
  // route or a pose as given.
  const std::optional<Pose2> given = mission_start_pose(s, m.from);
  const Pose2 start = given            ? *given
                      : m.from.empty() ? s.start_pose()
                                       : taught_pose(net, net.resolve(m.from));
  Scenario ms = s;
  const Vec2 at(start.x, start.y), ahead(std::cos(start.yaw), std::sin(start.yaw));
  ms.teach_route = {at, at + 0.05 * ahead};
  if (given) ms.repeat.start_offset = {};  // given whole: no offset on top
  MissionRunnerConfig mcfg;
  mcfg.locate_timeout_s = opt.locate_timeout_s;
  MissionMethod method(MethodOptions{.vocabulary = &voc, .teach = opt.teach, .repeat = opt.repeat},
                       net, goal, mcfg);
  const TeachOutcome taught{Map(), {}, taught_pose(net, goal), 0, 0};
  double longest = 0;  // the timeout's route: no path is longer than every route together
  for (const Route& route : net.routes()) longest += route.map.stats().route_length_m;
  const double period = 1.0 / opt.sim.camera_rate_hz;
  auto score = [&](ClosedLoopReport& rep, std::vector<Vec2>& taught_path,
                   const std::vector<Vec2>& path) {
    const MissionRunner& run = *method.runner();
    m.refusal = run.refusal();
    if (run.refused()) rep.status = rep.repeat_status = "refused";
    m.relocalizations = run.relocalizations_used();
    if (run.fix()) {
      m.located_after_s = run.first_fix_s();
      // The truth when the fix came: the cycle's ground truth (one position per cycle).
      const size_t i =
          std::min(path.size() - 1, static_cast<size_t>(std::lround(run.fix_s() / period)));
      m.located_error_m = fix_error_m(net, *run.fix(), Pose2{path[i].x(), path[i].y(), 0},
                                      net.route(0).map.T_robot_camera());
    }
    rep.path_rms_m = 0;  // no path planned: none to be off
    if (run.path()) {
      m.path = run.path()->describe(net);
      m.length_m = run.path()->length_m;
      m.junctions = run.path()->junctions;
      taught_path.clear();
      for (const MissionStep& st : run.path()->steps) {
        const Pose2 p = taught_pose(net, st.node);
        taught_path.emplace_back(p.x, p.y);
      }
      rep.path_rms_m = path_rms(path, taught_path);
    }
  };
  repeat_in_sim(ms, opt, taught, method, r, score, longest);
  if (opt.save_expanded && !opt.out.empty()) {
    if (r.arrived || opt.learn_unfinished)
      log().info("mission: {} expanded frames back into the network",
                 method.runner()->merge_expanded());
    else
      log().info(
          "mission ended {}: its expanded frames are not kept (--learn-unfinished "
          "keeps them)",
          r.status);
    net.save(opt.out / "map-expanded.rmap");
  }
  return r;
}

}  // namespace

std::vector<std::string> closed_loop_methods() {
  return method_names();
}

nlohmann::json ClosedLoopReport::to_json() const {
  return {{"scenario", scenario},
          {"method", method},
          {"seed", seed},
          {"success", success},
          {"arrived", arrived},
          {"timeout", timeout},
          {"status", status},
          {"repeat_status", repeat_status},
          {"message", message},
          {"expected", expected},
          {"contacts", contacts_json(contacts)},
          {"stopped_at", {stopped_x, stopped_y}},
          {"blocked_after_s", blocked_after_s},
          {"route_driven_fraction", route_driven_fraction},
          {"detours", detours},
          {"waits", waits},
          {"endpoint_error_m", endpoint_error_m},
          {"collisions", collisions},
          {"duration_s", duration_s},
          {"path_rms_m", path_rms_m},
          {"repeat_distance_m", repeat_distance_m},
          {"localizations", localizations},
          {"frames", frames},
          {"step_ms_median", step_ms_median},
          {"step_breakdown_ms_median",
           {{"frontend", frontend_ms_median},
            {"localize", localize_ms_median},
            {"plan", plan_ms_median}}},
          {"step_ms_p99", step_ms_p99},
          {"step_breakdown_ms_p99",
           {{"frontend", frontend_ms_p99}, {"localize", localize_ms_p99}, {"plan", plan_ms_p99}}},
          {"keyframes_raw", keyframes_raw},
          {"keyframes_clustered", keyframes_clustered},
          {"expanded_frames", expanded_frames},
          {"hidden_frames", hidden_frames},
          {"blank_frames", blank_frames},
          {"longest_unmatched_m", longest_unmatched_m},
          {"teach_odometry_drift_percent", teach_odometry_drift_percent},
          {"repeat_odometry_drift_percent", repeat_odometry_drift_percent},
          {"mission", mission ? nlohmann::json{{"from", mission->from},
                                               {"to", mission->to},
                                               {"path", mission->path},
                                               {"refusal", mission->refusal},
                                               {"length_m", mission->length_m},
                                               {"junctions", mission->junctions},
                                               {"located_after_s", mission->located_after_s},
                                               {"located_error_m", mission->located_error_m},
                                               {"relocalizations", mission->relocalizations}}
                              : nlohmann::json()}};
}

ClosedLoopReport run_closed_loop(const Scenario& s, const Vocabulary& voc, ClosedLoopOptions opt) {
  if (s.is_network() || !opt.to.empty()) return run_mission(s, voc, std::move(opt));
  const std::unique_ptr<TeachRepeatMethod> method = make_method(
      opt.method, MethodOptions{.vocabulary = &voc, .teach = opt.teach, .repeat = opt.repeat});
  if (!method->repeats_on_our_map() && !opt.map_in.empty())
    throw InputError("method '" + opt.method + "' repeats on its own teach images; --map is ours");
  ClosedLoopReport r;
  r.scenario = s.name;
  r.method = opt.method;
  r.seed = opt.seed;

  // Teach (always driven, so that the taught path and end are known), or load a given map.
  TeachOutcome taught = teach_in_sim(s, voc, opt, *method);
  Map ours_taught = std::move(taught.map);
  if (!opt.map_in.empty()) ours_taught = Map::load(opt.map_in);
  method->finish_teach(std::move(ours_taught), taught.keyframes_raw);
  r.keyframes_raw = method->teach_stats().keyframes_raw;
  r.keyframes_clustered = method->teach_stats().keyframes;
  r.teach_odometry_drift_percent = taught.drift_percent;
  if (!opt.out.empty()) {
    std::filesystem::create_directories(opt.out);
    if (Map* map = method->map()) map->save(opt.out / "map.rmap");
  }
  if (Map* map = method->map())
    map->begin_experience(opt.experience_label.empty()
                              ? fmt::format("sim {} seed {}", s.name, opt.seed)
                              : opt.experience_label,
                          !opt.experience_when.empty() ? opt.experience_when
                          : s.repeat.hour              ? fmt::format("{:05.2f} h", *s.repeat.hour)
                          : s.hour                     ? fmt::format("{:05.2f} h", *s.hour)
                                                       : std::string());
  repeat_in_sim(s, opt, taught, *method, r);
  return r;
}

}  // namespace retrace::sim
