#include "sim/simulator.hpp"

#include "retrace/common/log.hpp"
#include "sim/mujoco_messages.hpp"
#include "sim/renderer.hpp"

#include <mujoco/mujoco.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>

namespace retrace::sim {

void SimConfig::validate(const ConfigCheck& c) const {
  c.in_range("width", width, 16, kMaxImageSide);
  c.in_range("height", height, 16, kMaxImageSide);
  c.in_range("camera_rate_hz", camera_rate_hz, 0.1, 1000);
  c.in_range("laser_noise_m", laser_noise_m, 0, 1);
  c.in_range("laser_fov_deg", laser_fov_deg, 1, 360);
  c.in_range("laser_resolution_deg", laser_resolution_deg, 0.01, 45);
  c.in_range("laser_range_max", laser_range_max, 0.1, 1000);
  for (const auto& [key, sigma] : {std::pair{"odom_scale_sigma", odom_scale_sigma},
                                   {"odom_diff_sigma", odom_diff_sigma},
                                   {"odom_white_sigma", odom_white_sigma},
                                   {"odom_baseline_sigma", odom_baseline_sigma}})
    c.in_range(key, sigma, 0, 0.5);
  c.in_range("max_accel", max_accel, 0.01, 100);
  c.in_range("max_angular_accel", max_angular_accel, 0.01, 1000);
  c.positive("max_route_m", max_route_m);
  c.positive("max_duration_s", max_duration_s);
}

void Simulator::check_drive_bounds(const Scenario& scenario, const SimConfig& cfg) {
  const double length = scenario.route_length();
  if (!(length <= cfg.max_route_m))
    throw InputError(
        fmt::format("scenario {}: the teach route is {:.6g} m long, beyond max_route_m ({:.6g} m)",
                    scenario.name, length, cfg.max_route_m));
  const double duration = length / scenario.teach_speed;
  if (!(duration <= cfg.max_duration_s))
    throw InputError(
        fmt::format("scenario {}: the teach drive takes {:.6g} s at {:.6g} m/s, beyond "
                    "max_duration_s ({:.6g} s)",
                    scenario.name, duration, scenario.teach_speed, cfg.max_duration_s));
}

Simulator::Simulator(const Scenario& scenario, Phase phase, const SimConfig& cfg, uint64_t seed)
    : scenario_(scenario),
      phase_(phase),
      cfg_(cfg),
      camera_model_(scenario.camera,
                    seed ^ 0xca3e7a5eedULL),  // its own stream: laser noise as before
      rng_(seed) {
  // Checked here, before any world is built, so that no drive can run without end.
  validate_config(cfg, "simulator config");
  check_drive_bounds(scenario, cfg);
  route_mujoco_messages();
  robot_.fovy_deg = 55;
  start_ = scenario.start_pose();
  if (phase == Phase::Repeat) {
    const SE3 T = start_.to_se3() * scenario.repeat.start_offset.to_se3();
    start_ = Pose2::from_se3(T);
  }
  WorldOptions wo;
  wo.image_width = cfg.width;
  wo.image_height = cfg.height;
  const WorldModel world = build_world(scenario, phase, robot_, wo, start_);

  mjVFS vfs;
  mj_defaultVFS(&vfs);
  auto add_file = [&](const std::string& name, const void* data, size_t size) {
    if (mj_makeEmptyFileVFS(&vfs, name.c_str(), static_cast<int>(size)) != 0)
      throw InputError("simulator: cannot add " + name + " to the virtual file system");
    const int i = mj_findFileVFS(&vfs, name.c_str());
    std::memcpy(vfs.filedata[i], data, size);
  };
  add_file("world.xml", world.xml.data(), world.xml.size());
  for (const auto& [name, bytes] : world.files) add_file(name, bytes.data(), bytes.size());
  char error[1024] = {0};
  model_ = mj_loadXML("world.xml", &vfs, error, sizeof error);
  mj_deleteVFS(&vfs);
  if (!model_) throw InputError(std::string("simulator: cannot build the world: ") + error);
  data_ = mj_makeData(model_);
  // A directional light's shadow map spans the model's extent times shadowclip: the world.
  if (world.shadow_half_extent_m > 0 && model_->stat.extent > 0)
    model_->vis.map.shadowclip =
        static_cast<float>(world.shadow_half_extent_m / model_->stat.extent);
  log().debug("simulator: world of {} geoms, {} textures", model_->ngeom, model_->ntex);

  robot_body_ = mj_name2id(model_, mjOBJ_BODY, "robot");
  laser_site_ = mj_name2id(model_, mjOBJ_SITE, "laser");
  cam_left_ = mj_name2id(model_, mjOBJ_CAMERA, "cam_left");
  cam_right_ = mj_name2id(model_, mjOBJ_CAMERA, "cam_right");
  floor_geom_ = mj_name2id(model_, mjOBJ_GEOM, "floor");
  qvel_left_ = model_->jnt_dofadr[mj_name2id(model_, mjOBJ_JOINT, "wheel_left")];
  qvel_right_ = model_->jnt_dofadr[mj_name2id(model_, mjOBJ_JOINT, "wheel_right")];
  if (phase == Phase::Repeat)
    for (const auto& m : scenario.repeat.movers) {
      mover_mocap_.push_back(
          model_->body_mocapid[mj_name2id(model_, mjOBJ_BODY, ("mover_" + m.name).c_str())]);
      mover_clock_.push_back(m.phase_s);
    }

  // Per-run odometry errors: a real robot's wheels are never exactly the nominal size.
  const double k = phase == Phase::Repeat ? scenario.repeat.odometry_noise : 1.0;
  std::normal_distribution<double> n01(0, 1);
  const double common = 1 + k * cfg.odom_scale_sigma * n01(rng_);
  const double diff = k * cfg.odom_diff_sigma * n01(rng_);
  scale_left_ = common * (1 - diff / 2);
  scale_right_ = common * (1 + diff / 2);
  baseline_scale_ = 1 + k * cfg.odom_baseline_sigma * n01(rng_);
  white_ = k * cfg.odom_white_sigma;

  mj_forward(model_, data_);
  last_gt_ = ground_truth();
}

Simulator::~Simulator() {
  renderer_.reset();
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

void Simulator::set_command(double v, double omega) {
  cmd_v_ = std::isfinite(v) ? v : 0.0;
  cmd_w_ = std::isfinite(omega) ? omega : 0.0;
}

double Simulator::time() const {
  return data_->time;
}

Pose2 Simulator::ground_truth() const {
  const double* p = data_->xpos + 3 * robot_body_;
  const double* R = data_->xmat + 9 * robot_body_;
  return {p[0], p[1], std::atan2(R[3], R[0])};
}

void Simulator::step(double seconds) {
  const int n = std::max(1, static_cast<int>(std::lround(seconds / model_->opt.timestep)));
  for (int i = 0; i < n; ++i) physics_step();
}

void Simulator::physics_step() {
  const double dt = model_->opt.timestep;
  // Rate limits: the drive cannot change speed instantly (and wheels would slip if it did).
  applied_v_ += std::clamp(cmd_v_ - applied_v_, -cfg_.max_accel * dt, cfg_.max_accel * dt);
  applied_w_ +=
      std::clamp(cmd_w_ - applied_w_, -cfg_.max_angular_accel * dt, cfg_.max_angular_accel * dt);
  const double r = robot_.wheel_radius, b = robot_.wheel_separation;
  data_->ctrl[act_left_] = (applied_v_ - applied_w_ * b / 2) / r;
  data_->ctrl[act_right_] = (applied_v_ + applied_w_ * b / 2) / r;
  update_movers();
  mj_step(model_, data_);
  integrate_odometry(dt);
  update_contacts();
  const Pose2 gt = ground_truth();
  distance_ += std::hypot(gt.x - last_gt_.x, gt.y - last_gt_.y);
  last_gt_ = gt;
}

void Simulator::integrate_odometry(double dt) {
  std::normal_distribution<double> n01(0, 1);
  const double wl = data_->qvel[qvel_left_] * scale_left_ * (1 + white_ * n01(rng_));
  const double wr = data_->qvel[qvel_right_] * scale_right_ * (1 + white_ * n01(rng_));
  // Calibrated odometry model: the soft wheel contact rolls on a slightly smaller effective radius
  // and turns about a slightly wider effective track than the nominal geometry, as measured on
  // this model (straight 3 m and 360 deg in place), the way a real robot's odometry is calibrated.
  constexpr double kRadiusCalibration = 1.0 / 1.0075, kTrackCalibration = 1.0149;
  const double r = robot_.wheel_radius * kRadiusCalibration;
  const double b = robot_.wheel_separation * kTrackCalibration * baseline_scale_;
  const double v = r * (wl + wr) / 2, w = r * (wr - wl) / b;
  const double mid = odom_.yaw + 0.5 * w * dt;
  odom_.x += v * dt * std::cos(mid);
  odom_.y += v * dt * std::sin(mid);
  odom_.yaw = wrap_angle(odom_.yaw + w * dt);
}

std::string contact_kind(const std::string& g) {
  auto starts = [&](const char* p) { return g.rfind(p, 0) == 0; };
  if (starts("wall")) return "wall";
  if (starts("obstacle_")) return "obstacle";
  if (starts("mover_")) return "person";
  return "furniture";  // boxes, pillars, posters, doors
}

void Simulator::update_contacts() {
  bool touching = false;
  for (int i = 0; i < data_->ncon; ++i) {
    const mjContact& c = data_->contact[i];
    const int b1 = model_->body_rootid[model_->geom_bodyid[c.geom1]];
    const int b2 = model_->body_rootid[model_->geom_bodyid[c.geom2]];
    const bool r1 = b1 == robot_body_, r2 = b2 == robot_body_;
    if (r1 == r2) continue;
    const int other = r1 ? c.geom2 : c.geom1;
    if (other == floor_geom_) continue;
    if (!in_contact_ && !touching) {
      // The onset of a touch: what was hit, how fast the robot went, and whether towards it.
      const char* a = mj_id2name(model_, mjOBJ_GEOM, r1 ? c.geom1 : c.geom2);
      const char* b = mj_id2name(model_, mjOBJ_GEOM, other);
      Contact k;
      k.time_s = data_->time;
      k.name = b ? b : "?";
      k.kind = contact_kind(k.name);
      const double* vel = data_->cvel + 6 * robot_body_;  // rotational then linear (com frame)
      const Pose2 gt = ground_truth();
      const Vec2 v(vel[3], vel[4]);
      k.robot_speed = v.norm();
      const Vec2 to(c.pos[0] - gt.x, c.pos[1] - gt.y);
      k.robot_moving_towards = k.robot_speed > 0.02 && v.dot(to) > 0;
      log().debug("sim t={:.2f}s: contact {} - {} ({}, {:.2f} m/s{})", data_->time, a ? a : "?",
                  k.name, k.kind, k.robot_speed, k.robot_moving_towards ? ", towards it" : "");
      contacts_.push_back(std::move(k));
    }
    touching = true;
  }
  in_contact_ = touching;
}

namespace {
/// Where a mover is at time t of its cycle: back and forth, standing `pause_s` at each end.
Vec2 mover_position(const Mover& m, double t) {
  const double len = (m.to - m.from).norm();
  const double leg = len / m.speed, cycle = 2 * (leg + m.pause_s);
  t = std::fmod(t, cycle);
  double u;
  if (t < leg)
    u = t / leg;
  else if (t < leg + m.pause_s)
    u = 1;
  else if (t < 2 * leg + m.pause_s)
    u = 1 - (t - leg - m.pause_s) / leg;
  else
    u = 0;
  return m.from + (m.to - m.from) * u;
}

/// Gap between a mover (the circle through its box's corners, so a corner never reaches the
/// robot unseen) and the robot's footprint rectangle.
double gap_to_robot(const Vec2& p, const Mover& m, const Pose2& robot, const RobotGeometry& g) {
  const Vec2 d(p.x() - robot.x, p.y() - robot.y);
  const double c = std::cos(robot.yaw), s = std::sin(robot.yaw);
  const double x = std::abs(c * d.x() + s * d.y()), y = std::abs(-s * d.x() + c * d.y());
  const double dx = std::max(0.0, x - g.footprint_length() / 2);
  const double dy = std::max(0.0, y - g.footprint_width() / 2);
  return std::hypot(dx, dy) - std::hypot(m.size.x(), m.size.y()) / 2;
}
}  // namespace

void Simulator::update_movers() {
  // An attentive mover looks `kLookahead` ahead: a step that would bring it that close to the
  // robot, and closer than it is, is not taken; nor is a step that passes the robot closer
  // than `kPersonalSpace` (a person walking by a robot's corner does not brush it). It stands
  // until the robot is out of its way.
  constexpr double kLookahead = 0.25, kPersonalSpace = 0.05;
  const double dt = model_->opt.timestep;
  const Pose2 robot = ground_truth();
  for (size_t i = 0; i < mover_mocap_.size(); ++i) {
    const Mover& m = scenario_.repeat.movers[i];
    if ((m.to - m.from).norm() < 1e-6 || mover_mocap_[i] < 0) continue;
    const Vec2 now = mover_position(m, mover_clock_[i]);
    const Vec2 next = mover_position(m, mover_clock_[i] + dt);
    bool held = false;
    if (m.attentive && (next - now).norm() > 1e-9) {
      const Vec2 ahead = next + (next - now).normalized() * kLookahead;
      const double gap_now = gap_to_robot(now, m, robot, robot_);
      const double gap_ahead = gap_to_robot(ahead, m, robot, robot_);
      const double gap_next = gap_to_robot(next, m, robot, robot_);
      held = (gap_ahead < 0 && gap_ahead < gap_now) ||
             (gap_next < kPersonalSpace && gap_next < gap_now);
    }
    if (!held) mover_clock_[i] += dt;
    const Vec2 p = held ? now : next;
    data_->mocap_pos[3 * mover_mocap_[i] + 0] = p.x();
    data_->mocap_pos[3 * mover_mocap_[i] + 1] = p.y();
  }
}

StereoImages Simulator::render(bool right, bool depth) {
  if (!renderer_) renderer_ = std::make_unique<Renderer>(model_, cfg_.width, cfg_.height);
  StereoImages out;
  out.left_colour = renderer_->render(model_, data_, cam_left_, depth ? &out.depth : nullptr);
  cv::cvtColor(out.left_colour, out.left, cv::COLOR_BGR2GRAY);
  if (right) {
    cv::Mat rc = renderer_->render(model_, data_, cam_right_);
    cv::cvtColor(rc, out.right, cv::COLOR_BGR2GRAY);
  }
  if (scenario_.camera.enabled())
    camera_model_.expose(out.left, right ? &out.right : nullptr, data_->time, applied_w_,
                         calibration().stereo.left.fx);
  const auto& from = scenario_.repeat.camera_covered_from_s;
  const auto& lasting = scenario_.repeat.camera_covered_for_s;
  const bool covered = phase_ == Phase::Repeat && from && data_->time >= *from &&
                       (!lasting || data_->time < *from + *lasting);
  if (covered) {
    cover(out.left);
    if (right) cover(out.right);
    out.left_colour.setTo(cv::Scalar::all(0));
  }
  return out;
}

void Simulator::cover(cv::Mat& grey) {
  // A covered lens: the dark level and the read noise of a few grey levels, nothing else.
  cv::Mat noise(grey.size(), CV_32F);
  cv::RNG rng(rng_());  // seeded from the simulator's own: the same run gives the same images
  rng.fill(noise, cv::RNG::NORMAL, 4.0, 2.0);
  noise.convertTo(grey, CV_8U);
}

LaserScan Simulator::laser() {
  LaserScan scan;
  scan.time_s = data_->time;
  const Calibration c = calibration();
  const double* p = data_->site_xpos + 3 * laser_site_;
  const double yaw = ground_truth().yaw;
  std::normal_distribution<double> noise(0, cfg_.laser_noise_m);
  scan.ranges.resize(c.laser.count);
  for (int i = 0; i < c.laser.count; ++i) {
    const double a = yaw + c.laser.angle_min + i * c.laser.angle_increment;
    const mjtNum dir[3] = {std::cos(a), std::sin(a), 0};
    int geom = -1;
    const mjtNum d = mj_ray(model_, data_, p, dir, nullptr, 1, robot_body_, &geom);
    float r = 0;  // no return
    if (d >= c.laser.range_min && d <= c.laser.range_max)
      r = static_cast<float>(std::max(c.laser.range_min, d + noise(rng_)));
    else if (d >= 0 && d < c.laser.range_min)
      r = -std::numeric_limits<float>::infinity();  // too close to measure, as lasers report it
    scan.ranges[i] = r;
  }
  return scan;
}

Calibration Simulator::calibration() const {
  Calibration c;
  auto& cam = c.stereo.left;
  cam.width = cfg_.width;
  cam.height = cfg_.height;
  cam.fy = cfg_.height / 2.0 / std::tan(robot_.fovy_deg * M_PI / 360.0);
  cam.fx = cam.fy;
  // OpenGL's principal point is the image centre; OpenCV puts pixel centres on integers.
  cam.cx = cfg_.width / 2.0 - 0.5;
  cam.cy = cfg_.height / 2.0 - 0.5;
  c.stereo.baseline = robot_.baseline;
  // Camera axes in the robot frame: x_c = -y_r, y_c = -z_r, z_c = x_r.
  Mat3 R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  c.T_robot_camera.linear() = R;
  c.T_robot_camera.translation() = Vec3(robot_.camera_x, robot_.baseline / 2, robot_.camera_z);
  c.laser.count = static_cast<int>(std::lround(cfg_.laser_fov_deg / cfg_.laser_resolution_deg)) + 1;
  c.laser.angle_increment = cfg_.laser_resolution_deg * M_PI / 180;
  c.laser.angle_min = -cfg_.laser_fov_deg * M_PI / 360;
  c.laser.range_max = cfg_.laser_range_max;
  c.laser.T_robot_laser = {robot_.laser_x, 0, 0};
  return c;
}

}  // namespace retrace::sim
