#include "engine.hpp"
#include "retrace/config/yaml.hpp"

#include "params.hpp"
#include "retrace/common/log.hpp"
#include "retrace/map/map_file.hpp"
#include "retrace/network/junctions.hpp"
#include "retrace/network/mission.hpp"
#include "retrace/network/mission_runner.hpp"
#include "retrace/repeat/repeater.hpp"
#include "retrace/teach/teacher.hpp"

#include <fmt/format.h>

#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <functional>
#include <optional>

namespace retrace::ros1 {

/// The whole parameter tree: the node's settings at the top, the library's configs in sections.
/// (Not in the anonymous namespace: Engine::Impl holds one.)
struct FullConfig {
  NodeSettings node;
  TeachConfig teach;
  RepeatConfig repeat;
  template <class V>
  void visit(V& v) {
    node.visit(v);
    v.section("teach", teach), v.section("repeat", repeat);
  }
  void validate(const ConfigCheck& c) const { node.validate(c); }
};

namespace {

std::filesystem::path absolute_in(const std::string& dir, const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute()) return p;
  return std::filesystem::absolute(dir.empty() ? p : std::filesystem::path(dir) / p);
}

std::filesystem::path vocabulary_path(const std::string& configured, const std::string& dir) {
  if (!configured.empty()) return absolute_in(dir, configured);
  if (const char* env = std::getenv("RETRACE_VOCAB")) return env;
  return std::filesystem::path(RETRACE_SOURCE_DIR) / "data/vocab/default.rvoc";
}

/// Keyframe cameras of `m` in its first keyframe's camera, along the chain.
std::vector<SE3> camera_chain(const Map& m) {
  std::vector<SE3> chain;
  SE3 T = SE3::Identity();
  for (size_t i = 0; i < m.size(); ++i)
    chain.push_back(T = i ? T * m.keyframes()[i].T_prev_this : T);
  return chain;
}

MapGeometry geometry_of(const Map& map, const std::vector<SE3>& chain) {
  // Keyframe robot bases in the first one's: T_r0_ri = T_r_c T_c0_ci T_c_r.
  const SE3 T_r_c = map.T_robot_camera(), T_c_r = T_r_c.inverse();
  MapGeometry g;
  for (const SE3& P : chain) g.keyframes.push_back((T_r_c * P * T_c_r).translation());
  for (size_t i = 0; i < map.size(); ++i) {
    const auto& loop = map.keyframes()[i].loop;
    if (loop && map.contains(loop->target)) g.loops.emplace_back(i, map.position(loop->target));
  }
  return g;
}

}  // namespace

void NodeSettings::validate(const ConfigCheck& c) const {
  // Floors under 0.3 s stop-and-go healthy 10 Hz drivers (jitter, scans stamped at their start).
  c.in_range("scan_timeout_s", scan_timeout_s, 0.3, 10);
  c.in_range("odom_timeout_s", odom_timeout_s, 0.3, 10);
  c.in_range("image_timeout_s", image_timeout_s, 0.3, 10);
  c.in_range("timeout_periods", timeout_periods, 1.5, 20);
  c.in_range("future_stamp_tolerance_s", future_stamp_tolerance_s, 0.01, 60);
  c.in_range("clock_timeout_s", clock_timeout_s, 0.1, 60);
  c.in_range("scan_min_valid_fraction", scan_min_valid_fraction, 0, 1);
  for (const auto& [key, frame] :
       {std::pair<const char*, const std::string&>{"base_frame", base_frame},
        {"odom_frame", odom_frame},
        {"map_frame", map_frame}})
    if (frame.empty()) throw InputError(std::string("parameter '") + key + "' is empty");
  if (map_frame == odom_frame || map_frame == base_frame)
    throw InputError("parameter 'map_frame' ('" + map_frame +
                     "') must differ from odom_frame and base_frame: the node publishes it as a "
                     "child of odom_frame");
  c.in_range("watchdog_rate_hz", watchdog_rate_hz, 1, 10000);
  c.in_range("sync_slop_s", sync_slop_s, 0, 10);
  c.in_range("sensor_wait_s", sensor_wait_s, 0, 10);
  c.in_range("max_stamp_lag_s", max_stamp_lag_s, 0.1, 60);
  // Below these, a healthy base's lag or a laser's quantised noise would read as a fault.
  auto off_or_at_least = [&](const char* key, double value, double least, double most) {
    if (value != 0) c.in_range(key, value, least, most);
  };
  off_or_at_least("stall_commanded_m", stall_commanded_m, 0.1, 10);
  off_or_at_least("stall_commanded_rad", stall_commanded_rad, 0.2, 20);
  off_or_at_least("repeated_content_m", repeated_content_m, 0.05, 10);
  off_or_at_least("repeated_content_rad", repeated_content_rad, 0.05, 10);
  c.in_range("max_linear", max_linear, 0.01, 10);
  c.in_range("max_angular", max_angular, 0.01, 20);
}

struct Engine::Impl {
  FullConfig cfg;
  std::filesystem::path vocabulary_file;
  std::unique_ptr<Vocabulary> voc;
  std::unique_ptr<Teacher> teacher;
  std::unique_ptr<Map> map;
  std::unique_ptr<Repeater> repeater;
  std::vector<SE3> chain;  ///< keyframe cameras in the first keyframe's camera, along the chain
  /// A mission over a route network (network/mission_runner.hpp): locating, then the path as
  /// a chain; `chain` follows the chain it drives.
  std::unique_ptr<RouteNetwork> net;
  std::unique_ptr<MissionRunner> runner;
  const Map* chain_of = nullptr;  ///< the map `chain` was composed from
  void compose_chain(const Map& m) {
    chain = camera_chain(m);
    chain_of = &m;
  }
};

Engine::Engine(const YAML::Node& params, const std::string& ns) : impl_(std::make_unique<Impl>()) {
  load_params(params, impl_->cfg, ns);
  impl_->vocabulary_file = vocabulary_path(impl_->cfg.node.vocabulary, impl_->cfg.node.working_dir);
  impl_->voc = std::make_unique<Vocabulary>(Vocabulary::load(impl_->vocabulary_file));
}

Engine::~Engine() = default;

const NodeSettings& Engine::settings() const {
  return impl_->cfg.node;
}

std::string Engine::resolve(const std::string& path) const {
  return absolute_in(impl_->cfg.node.working_dir, path).string();
}

std::string Engine::config_yaml() const {
  return to_yaml_string(impl_->cfg);
}

std::string Engine::vocabulary_info() const {
  return fmt::format("vocabulary {} ({} words)", impl_->vocabulary_file.string(),
                     impl_->voc->size());
}

void Engine::teach_start(const StereoCamera& camera, const SE3& T_robot_camera) {
  impl_->teacher = std::make_unique<Teacher>(*impl_->voc, camera, T_robot_camera, impl_->cfg.teach);
}

bool Engine::teach_add(const EngineFrame& f, bool final) {
  TeachFrame t;
  t.left = f.left;
  t.right = f.right;
  t.depth = f.depth;
  t.odom = f.odom;
  t.time_s = f.time_s;
  return final ? impl_->teacher->add_final_frame(t) : impl_->teacher->add_frame(t);
}

int Engine::teach_frames() const {
  return impl_->teacher ? impl_->teacher->stats().frames : 0;
}

int Engine::teach_keyframes() const {
  return impl_->teacher ? impl_->teacher->stats().keyframes_raw : 0;
}

bool Engine::teaching() const {
  return impl_->teacher != nullptr;
}

namespace {

/// Where a drive goes when it cannot go where asked, in order: $ROS_HOME, ~/.ros, the temp folder.
std::vector<std::filesystem::path> rescue_folders() {
  namespace fs = std::filesystem;
  std::vector<fs::path> out;
  if (const char* v = std::getenv("ROS_HOME"); v && *v) out.emplace_back(v);
  if (const char* v = std::getenv("HOME"); v && *v) out.push_back(fs::path(v) / ".ros");
  std::error_code ec;
  if (const fs::path t = fs::temp_directory_path(ec); !ec) out.push_back(t);
  return out;
}

/// Writes with `write` into the first rescue folder that takes it, under a name no file has;
/// returns that name, or throws naming every folder tried.
std::filesystem::path rescue(const std::function<void(const std::filesystem::path&)>& write) {
  namespace fs = std::filesystem;
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", std::localtime(&now));
  std::string tried;
  for (const fs::path& dir : rescue_folders()) {
    try {
      fs::create_directories(dir);
      const fs::path file = free_map_name(dir / fmt::format("retrace-unsaved-{}.rmap", stamp));
      write(file);
      return file;
    } catch (const std::exception& e) {
      tried += fmt::format("; {}: {}", dir.string(), e.what());
    }
  }
  throw InputError("no folder took it" + tried);
}

/// Adds the drive to the route network in `file` (a new one unless teach_into), with its
/// places; what the reply says of it. Throws when the file cannot be read or the route cannot
/// join it.
std::string add_to_network(std::optional<RouteNetwork>& net, const std::filesystem::path& file,
                           const TeachSave& save, const Map& map, const Vocabulary& voc) {
  net.emplace();
  if (save.into && std::filesystem::exists(file)) net = RouteNetwork::load(file);
  // A name taken already (parameters outlive a node on the master) must not lose the drive:
  // the route is saved under a free name, the place left out, and both said.
  std::string name = save.route_name.empty() ? "route" : save.route_name;
  auto taken = [&](const std::string& n) { return net->find_route(n).has_value(); };
  if (save.route_name.empty() || taken(name)) {
    const std::string base = name;
    for (size_t k = net->routes().size(); taken(name = base + "-" + std::to_string(k));) ++k;
    if (!save.route_name.empty())
      log().warn("the map has a route named {} already: this one is {}", base, name);
  }
  std::vector<Junction> junctions;
  const uint32_t r = add_taught_route(*net, name, map, voc, &junctions);
  for (const auto& [place, at] : {std::pair{save.start_place, net->route_start(r)},
                                  std::pair{save.end_place, net->route_end(r)}}) {
    if (place.empty()) continue;
    if (const Place* p = net->place(place))
      log().warn("place {} names {} already: not given to route {}", place, net->describe(p->at),
                 name);
    else
      net->add_place(place, at);
  }
  if (r > 0 && junctions.empty())
    log().warn("route {} meets no taught route: no mission can reach it or leave it", name);
  return fmt::format("; route {} of {}, {} junctions to the routes before it", name,
                     net->routes().size(), junctions.size());
}

}  // namespace

std::string Engine::teach_finish(const std::string& path, MapGeometry& geometry,
                                 const TeachSave& save) {
  const int raw = impl_->teacher->stats().keyframes_raw;
  const Map map = impl_->teacher->finish();
  impl_->teacher.reset();
  if (map.empty()) throw InputError("teach produced no keyframe: nothing saved");
  geometry = geometry_of(map, camera_chain(map));
  // From here on the drive exists only in memory: it is saved somewhere, and what was at `path`
  // is kept, whatever `path` holds. Each departure from the plain save is said.
  std::vector<std::string> notes;
  std::filesystem::path target = path;
  if (const std::string why = why_not_replaceable_by_a_map(target); !why.empty()) {
    target = free_map_name(target);
    notes.push_back(why + "; the drive is saved as " + target.string());
  }
  std::string added;
  std::function<void(const std::filesystem::path&)> write = [&](const std::filesystem::path& f) {
    map.save(f);  // to a temporary file, then renamed
  };
  std::optional<RouteNetwork> net;
  if (save.into || !save.start_place.empty() || !save.end_place.empty()) {
    try {
      added = add_to_network(net, target, save, map, *impl_->voc);
      write = [&](const std::filesystem::path& f) { net->save(f); };
    } catch (const std::exception& e) {
      // A damaged map, or one the route cannot join (another camera, another vocabulary): left
      // as it is, the drive saved alone beside it.
      const std::filesystem::path was = target;
      target = free_map_name(target);
      notes.push_back(fmt::format("cannot add the route to {}: {}; the drive is saved alone as {}",
                                  was.string(), e.what(), target.string()));
    }
  }
  // A map replaced by a new teach (not one the route was added to) is kept beside it.
  if (!save.into && std::filesystem::exists(target)) {
    try {
      notes.push_back("the previous map is kept as " + keep_previous_map(target).string());
    } catch (const std::exception& e) {
      target = free_map_name(target);
      notes.push_back(fmt::format("{}; the drive is saved as {}", e.what(), target.string()));
    }
  }
  try {
    write(target);
  } catch (const std::exception& e) {  // a full disk, a folder that cannot be written
    std::filesystem::path saved;
    try {
      saved = rescue(write);
    } catch (const std::exception& e2) {
      throw InputError(
          fmt::format("cannot save the drive as {} ({}), nor elsewhere ({}): it is lost",
                      target.string(), e.what(), e2.what()));
    }
    notes.push_back(fmt::format("cannot save {}: {}; the drive is saved as {}", target.string(),
                                e.what(), saved.string()));
    target = saved;
  }
  for (const std::string& n : notes) log().warn("{}", n);
  std::string said;
  for (const std::string& n : notes) said += "; " + n;
  return fmt::format("map {}: {} keyframes ({} raw), {} loop edges{}{}", target.string(),
                     map.size(), raw, geometry.loops.size(), added, said);
}

std::string Engine::repeat_start(const std::string& map_path, const StereoCamera& camera,
                                 const SE3& T_robot_camera, const LaserGeometry& laser,
                                 MapGeometry& geometry, const std::string& goal) {
  RouteNetwork net = RouteNetwork::load(map_path);
  const auto& mc = net.route(0).map.camera();
  if (mc.width != camera.left.width || mc.height != camera.left.height)
    throw InputError(fmt::format("map {} was taught with {}x{} images, the camera gives {}x{}",
                                 map_path, mc.width, mc.height, camera.left.width,
                                 camera.left.height));
  // Every route of a network has the same mount (RouteNetwork checks it).
  const RepeatConfig& rc = impl_->cfg.repeat;
  if (const std::string d = camera_mount_difference(net.route(0).map, T_robot_camera,
                                                    rc.mount_tolerance_m, rc.mount_tolerance_deg);
      !d.empty())
    throw InputError(
        fmt::format("map {}: {} (repeat.mount_tolerance_m, mount_tolerance_deg)", map_path, d));
  impl_->runner.reset();
  impl_->repeater.reset();
  impl_->map.reset();
  impl_->chain_of = nullptr;  // a new map may come where the old one was
  if (goal.empty()) {
    if (net.routes().size() > 1)
      throw InputError(fmt::format(
          "map {} is a route network of {} routes: set the goal parameter to a place to go to",
          map_path, net.routes().size()));
    impl_->map = std::make_unique<Map>(std::move(net.route(0).map));
    impl_->repeater =
        std::make_unique<Repeater>(*impl_->map, *impl_->voc, camera, laser, impl_->cfg.repeat);
    impl_->compose_chain(*impl_->map);
    geometry = geometry_of(*impl_->map, impl_->chain);
    return fmt::format("repeating on {} ({} keyframes)", map_path, impl_->map->size());
  }
  const NodeRef to = net.resolve(goal);  // throws, naming the places there are
  impl_->net = std::make_unique<RouteNetwork>(std::move(net));
  impl_->runner = std::make_unique<MissionRunner>(*impl_->net, to, *impl_->voc, camera, laser,
                                                  impl_->cfg.repeat);
  const Map& first = impl_->net->route(0).map;  // drawn; the path's chain is composed once planned
  geometry = geometry_of(first, camera_chain(first));
  return fmt::format("mission to {} on {} ({} routes): localising before moving", goal, map_path,
                     impl_->net->routes().size());
}

EngineOutput Engine::repeat_step(const EngineFrame& f) {
  RepeatInput in;
  in.left = f.left;
  in.right = f.right;
  in.depth = f.depth;  // RGB-D robots expand their maps too
  in.odom = f.odom;
  in.scan = f.scan;
  in.scan_odom = f.scan_odom;
  in.time_s = f.time_s;
  MissionRunner* run = impl_->runner.get();
  const RepeatOutput r = run ? run->step(in) : impl_->repeater->step(in);
  const Repeater* repeater = run ? run->repeater() : impl_->repeater.get();
  const Map* map_now = run ? run->chain() : impl_->map.get();
  if (map_now && map_now != impl_->chain_of) impl_->compose_chain(*map_now);
  EngineOutput out;
  out.v = r.v, out.w = r.w;
  out.status = run && run->refused() ? "refused" : to_string(r.status);
  out.arrived = r.status == RepeatStatus::Arrived;
  out.failed = is_final(r.status) && !out.arrived;  // blocked or lost
  out.finished = out.arrived || out.failed;
  out.message = r.message;
  out.goals = r.goals;
  out.step_ms = r.timings.total_ms;
  if (repeater)
    for (const Goal& g : repeater->goal_list().goals())
      out.goal_positions_o.push_back(g.position_o);
  if (!map_now) return out;
  const Map& map = *map_now;
  if (r.localization && f.odom.finite() && map.contains(r.localization->keyframe)) {
    out.matched_keyframe = r.localization->keyframe.value;
    out.inliers = r.localization->inliers;
    const SE3 T_r_c = map.T_robot_camera(), T_c_r = T_r_c.inverse();
    const SE3 T_o_k = f.odom.to_se3() * T_r_c * r.localization->T_k_c.inverse();
    const SE3 T_o_c0 = T_o_k * impl_->chain[map.position(r.localization->keyframe)].inverse();
    for (const SE3& P : impl_->chain) out.route_o.push_back(T_o_c0 * P * T_c_r);
    out.matched_o = T_o_k * T_c_r;
    out.T_o_map = T_o_c0 * T_c_r;
  }
  return out;
}

void Engine::repeat_stop() {
  impl_->repeater.reset();
  impl_->map.reset();
  impl_->runner.reset();
  impl_->net.reset();
  impl_->chain_of = nullptr;
}

bool Engine::repeating() const {
  return impl_->repeater != nullptr || impl_->runner != nullptr;
}

}  // namespace retrace::ros1
