#include "safety.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <memory>
#include <string_view>
#include <thread>
#include <vector>

namespace retrace::ros1 {

namespace {
constexpr size_t kIntervals = 20;  ///< arrival intervals the period is the median of

/// How far apart two poses are: the distance and the turn (the shorter way round).
struct Motion {
  double moved, turned;
};
Motion motion_between(const Pose2& a, const Pose2& b) {
  return {std::hypot(b.x - a.x, b.y - a.y), std::abs(std::remainder(b.yaw - a.yaw, 2 * M_PI))};
}
}  // namespace

SensorLiveness::SensorLiveness(std::string name, double floor_s, double periods)
    : name_(std::move(name)), floor_s_(floor_s), periods_(periods) {}

void SensorLiveness::arrived(double now_s) {
  if (seen_ && now_s >= last_s_) {
    intervals_.push_back(now_s - last_s_);
    if (intervals_.size() > kIntervals) intervals_.pop_front();
  } else if (seen_) {
    intervals_.clear();  // the clock went back: earlier intervals belong to another run
  }
  seen_ = true;
  last_s_ = now_s;
}

double SensorLiveness::age(double now_s) const {
  if (!seen_ || now_s < last_s_) return std::numeric_limits<double>::infinity();
  return now_s - last_s_;
}

double SensorLiveness::period_s() const {
  if (intervals_.empty()) return 0;
  std::vector<double> v(intervals_.begin(), intervals_.end());
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double SensorLiveness::rate_hz() const {
  const double p = period_s();
  return p > 0 ? 1.0 / p : 0;
}

double SensorLiveness::timeout_s() const {
  return std::max(floor_s_, periods_ * period_s());
}

void SensorLiveness::reset() {
  seen_ = false;
  last_s_ = 0;
  intervals_.clear();
}

std::string stamp_problem(const char* sensor, double stamp_s, double now_s, double tolerance_s) {
  if (stamp_s == 0) return fmt::format("{} stamped zero (its driver sets no header stamp)", sensor);
  if (now_s == 0) return {};
  const double ahead = stamp_s - now_s;
  if (ahead <= tolerance_s) return {};
  return fmt::format(
      "{} stamped {:.2f} s in the future (more than future_stamp_tolerance_s {:.2f} s "
      "ahead of the ROS clock): clocks out of sync",
      sensor, ahead, tolerance_s);
}

bool ClockMonitor::observe(double wall_s, double ros_s) {
  // Zero is no time at all (nothing on /clock), its own fault; going back is from a real time.
  const bool back = started_ && ros_s > 0 && ros_s < last_ros_;
  if (back)
    backwards_ = fmt::format(
        "the ROS clock went back {:.2f} s ({:.2f} -> {:.2f} s: a bag looped or a simulation "
        "restarted; call repeat/stop and repeat/start)",
        last_ros_ - ros_s, last_ros_, ros_s);
  zero_ = ros_s == 0;
  if (!started_ || ros_s != last_ros_) restart(wall_s);
  started_ = true;
  last_ros_ = ros_s;
  return back;
}

void ClockMonitor::busy(double start_s, double end_s) {
  busy_s_ += std::max(0.0, end_s - std::max(start_s, last_change_wall_));
}

void ClockMonitor::restart(double wall_s) {
  last_change_wall_ = wall_s;
  busy_s_ = 0;
}

std::string ClockMonitor::fault(double wall_s, double processing_since_s) const {
  if (!started_) return {};
  if (!backwards_.empty()) return backwards_;
  if (zero_) return "the ROS clock is zero: /use_sim_time is true but nothing publishes /clock";
  double still = wall_s - last_change_wall_ - busy_s_;
  if (processing_since_s >= 0) still -= wall_s - std::max(processing_since_s, last_change_wall_);
  if (still > timeout_s_) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the ROS clock has not advanced for %.2f s (/clock stopped)",
                  wall_s - last_change_wall_);
    return buf;
  }
  return {};
}

void OdomHistory::add(double stamp_s, const Pose2& pose) {
  if (!poses_.empty() && stamp_s < poses_.back().first) poses_.clear();
  poses_.emplace_back(stamp_s, pose);
  while (poses_.size() > capacity_) poses_.pop_front();
}

std::string OdomHistory::no_pose(double stamp_s, double max_lag_s, double max_ahead_s) const {
  if (poses_.empty()) return "no odometry received";
  if (stamp_s - newest_s() > max_ahead_s)
    return fmt::format("stamped {:.3f} s after the newest odometry (more than {:.2f} s)",
                       stamp_s - newest_s(), max_ahead_s);
  if (newest_s() - stamp_s > max_lag_s)
    return fmt::format(
        "stamped {:.3f} s behind the newest odometry (more than max_stamp_lag_s {:.2f} s)",
        newest_s() - stamp_s, max_lag_s);
  if (stamp_s < oldest_s())
    return fmt::format("stamped {:.3f} s before the oldest odometry kept", oldest_s() - stamp_s);
  return {};
}

std::optional<Pose2> OdomHistory::at(double stamp_s, double max_lag_s, double max_ahead_s) const {
  if (!no_pose(stamp_s, max_lag_s, max_ahead_s).empty()) return std::nullopt;
  if (stamp_s >= newest_s()) return poses_.back().second;
  const auto after = std::lower_bound(poses_.begin(), poses_.end(), stamp_s,
                                      [](const auto& p, double t) { return p.first < t; });
  if (after == poses_.begin()) return after->second;  // exactly the oldest stamp
  const auto before = std::prev(after);
  const double span = after->first - before->first;
  const double f = span > 0 ? (stamp_s - before->first) / span : 1.0;
  const Pose2 &a = before->second, &b = after->second;
  const double dyaw = std::remainder(b.yaw - a.yaw, 2 * M_PI);
  return Pose2{a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.yaw + f * dyaw};
}

MotionLimits MotionLimits::for_commands(double max_linear, double max_angular) {
  MotionLimits m;
  m.max_speed = std::max(3.0, 5 * max_linear);
  m.max_yaw_rate = std::max(6.0, 5 * max_angular);
  return m;
}

std::string odom_jump(double a_s, const Pose2& a, double b_s, const Pose2& b,
                      const MotionLimits& lim) {
  if (b_s < a_s - lim.stamp_jitter_s)
    return fmt::format("odometry stamps went back {:.3f} s ({:.3f} -> {:.3f} s)", a_s - b_s, a_s,
                       b_s);
  if (!a.finite() || !b.finite()) return {};
  const double dt = std::max(0.0, b_s - a_s);
  const auto [moved, turned] = motion_between(a, b);
  if (moved > lim.floor_m + lim.max_speed * dt)
    return fmt::format("odometry jumped {:.2f} m in {:.3f} s (faster than {:.1f} m/s)", moved, dt,
                       lim.max_speed);
  if (turned > lim.floor_rad + lim.max_yaw_rate * dt)
    return fmt::format("odometry turned {:.2f} rad in {:.3f} s (faster than {:.1f} rad/s)", turned,
                       dt, lim.max_yaw_rate);
  return {};
}

void StallMonitor::integrate_locked(double now_s) {
  if (started_ && now_s > last_s_) {
    const double dt = now_s - last_s_;
    commanded_m_ += std::abs(v_) * dt;
    commanded_rad_ += std::abs(w_) * dt;
  }
  if (!started_ || now_s > last_s_) last_s_ = now_s;
  started_ = true;
}

void StallMonitor::commanded(double now_s, double v, double w) {
  std::lock_guard lock(mutex_);
  integrate_locked(now_s);
  v_ = std::isfinite(v) ? v : 0;
  w_ = std::isfinite(w) ? w : 0;
}

void StallMonitor::odometry(double now_s, const Pose2& pose) {
  std::lock_guard lock(mutex_);
  integrate_locked(now_s);
  if (!pose.finite()) return;
  if (!last_pose_) commanded_m_ = commanded_rad_ = 0;  // before any odometry: nothing to judge
  if (last_pose_) {
    // Path, not displacement: a robot rocking back and forth moves, though it gets nowhere.
    const Motion m = motion_between(*last_pose_, pose);
    moved_m_ += m.moved, turned_rad_ += m.turned;
  }
  last_pose_ = pose;
  if (moved_m_ > lim_.still_m) moved_m_ = 0, commanded_m_ = 0;
  if (turned_rad_ > lim_.still_rad) turned_rad_ = 0, commanded_rad_ = 0;
  judged_m_ = commanded_m_, judged_rad_ = commanded_rad_;
}

std::string StallMonitor::fault() const {
  std::lock_guard lock(mutex_);
  const char* why =
      "the wheels stalled, the motors are off (an emergency stop?) or odometry is frozen";
  if (lim_.commanded_m > 0 && judged_m_ >= lim_.commanded_m)
    return fmt::format(
        "odometry does not follow the commands: {:.2f} m of travel commanded while it moved "
        "{:.3f} m ({})",
        judged_m_, moved_m_, why);
  if (lim_.commanded_rad > 0 && judged_rad_ >= lim_.commanded_rad)
    return fmt::format(
        "odometry does not follow the commands: {:.2f} rad of turning commanded while it turned "
        "{:.3f} rad ({})",
        judged_rad_, turned_rad_, why);
  return {};
}

void StallMonitor::reset() {
  std::lock_guard lock(mutex_);
  started_ = false;
  v_ = w_ = 0;
  last_pose_.reset();
  commanded_m_ = commanded_rad_ = moved_m_ = turned_rad_ = judged_m_ = judged_rad_ = 0;
}

uint64_t content_hash(const void* data, size_t n) {
  return std::hash<std::string_view>{}(std::string_view(static_cast<const char*>(data), n));
}

std::string RepeatedContent::observe(uint64_t hash, const std::optional<Pose2>& pose,
                                     double now_s) {
  if (!seen_ || hash != hash_ || !first_pose_ || !pose || !pose->finite()) {
    seen_ = true, hash_ = hash, first_s_ = now_s, first_pose_ = pose, repeats_ = 0;
    if (first_pose_ && !first_pose_->finite()) first_pose_.reset();
    return {};
  }
  ++repeats_;
  const auto [moved, turned] = motion_between(*first_pose_, *pose);
  const bool far = (min_m_ > 0 && moved >= min_m_) || (min_rad_ > 0 && turned >= min_rad_);
  if (!far) return {};
  return fmt::format(
      "the same {} {} times over {:.2f} s while odometry moved {:.2f} m and turned {:.2f} rad: "
      "its driver repeats an old one",
      what_, repeats_ + 1, now_s - first_s_, moved, turned);
}

bool guarded(const char* name, const std::function<void()>& body,
             const std::function<void(const std::string&)>& on_error) noexcept {
  try {
    try {
      body();
      return true;
    } catch (const std::exception& e) {
      on_error(std::string(name) + ": " + e.what());
    } catch (...) {
      on_error(std::string(name) + ": an exception of unknown type");
    }
  } catch (...) {  // on_error's own, or no memory for the text: the body has failed either way
  }
  return false;
}

bool run_for_at_most(std::function<void()> f, double timeout_s) noexcept {
  try {
    auto done = std::make_shared<std::promise<void>>();
    std::future<void> finished = done->get_future();
    // Detached: when `f` blocks, the caller goes on (and the process ends) without it.
    std::thread([f = std::move(f), done] {
      try {
        f();
      } catch (...) {
      }
      done->set_value();
    }).detach();
    return finished.wait_for(std::chrono::duration<double>(timeout_s)) == std::future_status::ready;
  } catch (...) {
    return false;
  }
}

CommandGate::CommandGate(Publish publish, double max_linear, double max_angular)
    : publish_(std::move(publish)), max_linear_(max_linear), max_angular_(max_angular) {}

void CommandGate::publish_locked(double v, double w) {
  publish_(v, w);
  ++published_;
}

bool CommandGate::command(double v, double w, const std::string& why_zero) {
  std::lock_guard lock(mutex_);
  if (shut_) return false;
  const bool go = std::isfinite(v) && std::isfinite(w) && why_zero.empty() && hold_.empty();
  if (!go) v = w = 0;
  v = std::clamp(v, -max_linear_, max_linear_);
  w = std::clamp(w, -max_angular_, max_angular_);
  publish_locked(v, w);
  return v != 0 || w != 0;
}

bool CommandGate::hold(const std::string& reason) {
  std::lock_guard lock(mutex_);
  const bool fresh = hold_.empty();
  // Another reason never gives way to the watchdog's, which the watchdog lifts by itself.
  if (fresh || hold_.rfind(kWatchdog, 0) == 0) hold_ = reason.empty() ? "stopped" : reason;
  if (!shut_) publish_locked(0, 0);
  return fresh;
}

std::string CommandGate::release() {
  std::lock_guard lock(mutex_);
  std::string was;
  was.swap(hold_);
  return was;
}

bool CommandGate::release_if(const std::string& prefix) {
  std::lock_guard lock(mutex_);
  if (hold_.empty() || hold_.rfind(prefix, 0) != 0) return false;
  hold_.clear();
  return true;
}

std::string CommandGate::held() const {
  std::lock_guard lock(mutex_);
  return hold_;
}

void CommandGate::shutdown(int times, double interval_s) {
  {
    std::lock_guard lock(mutex_);
    if (shut_) return;
    shut_ = true;
    hold_ = "shutting down";
    publish_locked(0, 0);
  }
  for (int i = 1; i < times; ++i) {
    std::this_thread::sleep_for(std::chrono::duration<double>(interval_s));
    std::lock_guard lock(mutex_);
    publish_locked(0, 0);
  }
}

bool CommandGate::is_shut_down() const {
  std::lock_guard lock(mutex_);
  return shut_;
}

int CommandGate::published() const {
  std::lock_guard lock(mutex_);
  return published_;
}

}  // namespace retrace::ros1
