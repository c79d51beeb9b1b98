#pragma once
// The node's safety layer, free of ROS types so that it is tested without a master:
// - SensorLiveness: when a sensor's messages *arrived*, on the node's own clock (never their
//   header stamps, which a driver may set to anything), with the rate measured from arrivals;
// - ClockMonitor: under simulated time, a ROS clock that is zero or stands still is a fault;
// - CommandGate: the one way to cmd_vel. A hold (a sensor fault) makes every command zero until
//   it is lifted; shutdown publishes zero several times and nothing ever leaves the gate after.
// Valid C++17 (the ROS units include it).
#include <deque>
#include <functional>
#include <mutex>
#include <string>

namespace retrace::ros1 {

/// Arrivals of one sensor's messages on one clock (seconds): the steady clock on a robot, the
/// ROS clock under simulated time (a simulation that waits for the node must not age them).
class SensorLiveness {
 public:
  /// Timeout: `periods` measured periods, never below `floor_s`.
  SensorLiveness(std::string name, double floor_s, double periods);
  void arrived(double now_s);
  bool seen() const { return seen_; }
  /// Seconds since the newest arrival; infinite before the first one, and when the clock went
  /// back past it (a restarted simulation or bag: the old arrival tells nothing).
  double age(double now_s) const;
  /// Median of the last arrival intervals; 0 until two messages arrived.
  double period_s() const;
  double rate_hz() const;
  double timeout_s() const;
  bool stale(double now_s) const { return age(now_s) > timeout_s(); }
  const std::string& name() const { return name_; }
  void reset();

 private:
  std::string name_;
  double floor_s_, periods_;
  bool seen_ = false;
  double last_s_ = 0;
  std::deque<double> intervals_;
};

/// The ROS clock under simulated time, watched on the steady clock. The time the node spends
/// inside its own frames does not count: a lock-step simulation holds its clock while it waits
/// for the node's answer, and that is no fault.
class ClockMonitor {
 public:
  explicit ClockMonitor(double timeout_s) : timeout_s_(timeout_s) {}
  void observe(double wall_s, double ros_s);
  /// The node was inside a frame from `start_s` to `end_s` (steady seconds).
  void busy(double start_s, double end_s);
  /// Counts the clock's standing still from now (a repeat starts: before it, a simulation that
  /// waits for the node's service answer rightly holds its clock).
  void restart(double wall_s);
  /// Empty while healthy; else why the clock cannot be trusted. `processing_since_s`: when the
  /// frame the node is inside now started (negative: none).
  std::string fault(double wall_s, double processing_since_s = -1) const;

 private:
  double timeout_s_;
  bool started_ = false;
  double last_ros_ = 0, last_change_wall_ = 0, busy_s_ = 0;
  bool zero_ = true;
};

/// Everything that reaches cmd_vel passes here (thread-safe).
class CommandGate {
 public:
  using Publish = std::function<void(double v, double w)>;
  CommandGate(Publish publish, double max_linear, double max_angular);

  /// A decision's command: published clamped to the limits, or as zero when `why_zero` is set,
  /// the command is not finite, or a hold is on. Nothing after shutdown. Returns whether a
  /// non-zero command went out.
  bool command(double v, double w, const std::string& why_zero = "");
  /// Zero now, and every command zero until release(). Returns true when the hold is new.
  bool hold(const std::string& reason);
  /// Lifts the hold; returns the reason it had (empty when none).
  std::string release();
  std::string held() const;
  /// Publishes zero `times` times, `interval_s` apart; no command leaves the gate after the
  /// first of them. Idempotent.
  void shutdown(int times = 5, double interval_s = 0.02);
  bool is_shut_down() const;
  int published() const;  ///< messages published so far

 private:
  void publish_locked(double v, double w);
  Publish publish_;
  double max_linear_, max_angular_;
  mutable std::mutex mutex_;
  std::string hold_;
  bool shut_ = false;
  int published_ = 0;
};

}  // namespace retrace::ros1
