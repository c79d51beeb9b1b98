#include "safety.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>
#include <vector>

namespace retrace::ros1 {

namespace {
constexpr size_t kIntervals = 20;  ///< arrival intervals the period is the median of
}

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

void ClockMonitor::observe(double wall_s, double ros_s) {
  zero_ = ros_s == 0;
  if (!started_ || ros_s != last_ros_) restart(wall_s);
  started_ = true;
  last_ros_ = ros_s;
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
  hold_ = reason.empty() ? "stopped" : reason;
  if (!shut_) publish_locked(0, 0);
  return fresh;
}

std::string CommandGate::release() {
  std::lock_guard lock(mutex_);
  std::string was;
  was.swap(hold_);
  return was;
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
