#pragma once
// The node's safety layer, free of ROS types so that it is tested without a master:
// - SensorLiveness: when a sensor's messages *arrived*, on the node's own clock (never their
//   header stamps, which a driver may set to anything), with the rate measured from arrivals;
// - stamp_problem: a zero stamp, or one far ahead of the ROS clock, refuses a message;
// - ClockMonitor: under simulated time, a ROS clock that is zero, stands still or goes back is a
//   fault;
// - OdomHistory and odom_jump: the pose at an image's stamp, and odometry that jumped;
// - StallMonitor: odometry that stands while the node commands motion (stalled wheels, motors
//   off, a frozen odometry driver);
// - RepeatedContent: a driver that republishes its last scan or image with fresh stamps;
// - CommandGate: the one way to cmd_vel. A hold (a sensor fault) makes every command zero until
//   it is lifted; shutdown publishes zero several times and nothing ever leaves the gate after.
// - guarded and run_for_at_most: exceptions never leave a callback; a best-effort last command.
// Valid C++17 (the ROS units include it).
#include "retrace/geometry/se3.hpp"

#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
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

/// Why a message of `sensor` stamped `stamp_s` is refused when the ROS clock reads `now_s`: a
/// zero stamp (its driver sets none, so nothing can be placed in time), or one more than
/// `tolerance_s` ahead of the clock. Empty when it is sane. `now_s` 0: the clock is unknown (sim
/// time without /clock, a fault of its own), so only the zero stamp is refused.
std::string stamp_problem(const char* sensor, double stamp_s, double now_s, double tolerance_s);

/// The ROS clock under simulated time, watched on the steady clock. The time the node spends
/// inside its own frames does not count: a lock-step simulation holds its clock while it waits
/// for the node's answer, and that is no fault.
class ClockMonitor {
 public:
  explicit ClockMonitor(double timeout_s) : timeout_s_(timeout_s) {}
  /// Returns true when the clock has just gone back (a bag looped, a simulation restarted): a
  /// fault from then on until clear_backwards(), as the odometry-frame goals of a repeat belong
  /// to the old timeline.
  bool observe(double wall_s, double ros_s);
  /// Forgets a clock that went back (a new repeat starts from what the sensors say now).
  void clear_backwards() { backwards_.clear(); }
  bool went_backwards() const { return !backwards_.empty(); }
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
  std::string backwards_;  ///< why the clock is not trusted since it went back; empty: it is
};

/// Odometry poses by stamp (seconds), for the pose at an image's or a scan's instant.
class OdomHistory {
 public:
  explicit OdomHistory(size_t capacity = 400) : capacity_(capacity) {}
  /// Stores a pose; a stamp before the newest one starts afresh (the old poses are another
  /// timeline's).
  void add(double stamp_s, const Pose2& pose);
  bool empty() const { return poses_.empty(); }
  double oldest_s() const { return poses_.front().first; }
  double newest_s() const { return poses_.back().first; }
  /// Why there is no pose at `stamp_s` (empty when there is one): no odometry yet, a stamp before
  /// the oldest pose kept, more than `max_lag_s` behind the newest or more than `max_ahead_s`
  /// after it. The oldest pose is never handed out for an older stamp: it is seconds off.
  std::string no_pose(double stamp_s, double max_lag_s, double max_ahead_s) const;
  /// The pose at `stamp_s`, interpolated; nothing when no_pose() says why.
  std::optional<Pose2> at(double stamp_s, double max_lag_s, double max_ahead_s) const;

 private:
  size_t capacity_;
  std::deque<std::pair<double, Pose2>> poses_;
};

/// The fastest a robot can plausibly move: faster odometry has jumped (a reset, a relocalised
/// pose, a driver bug). Small steps within the floors are jitter, never a jump.
struct MotionLimits {
  double max_speed = 3, max_yaw_rate = 6;  ///< m/s, rad/s
  double floor_m = 0.05, floor_rad = 0.1;
  /// Stamps a little out of order (two driver threads) are jitter, not a reset: within this the
  /// message is judged as if no time had passed.
  double stamp_jitter_s = 0.05;
  /// Five times the node's command limits, never below 3 m/s and 6 rad/s.
  static MotionLimits for_commands(double max_linear, double max_angular);
};

/// Why odometry going from `a` (stamped `a_s`) to `b` (stamped `b_s`) is no motion of the robot:
/// its stamp went back, or it moved or turned further than `lim` allow in the time between. Empty
/// when plausible, or when either pose is not finite (the repeater stops on those by itself).
std::string odom_jump(double a_s, const Pose2& a, double b_s, const Pose2& b,
                      const MotionLimits& lim);

/// How much commanded motion odometry must show (StallMonitor).
struct StallLimits {
  /// The node commanded this much travel (m), or this much turning (rad), since odometry last
  /// moved `still_m` (turned `still_rad`): odometry does not follow. 0 = that check off. A base
  /// that answers a command ramped at 0.5 m/s^2 within 0.6 s has moved 2 cm by the time 0.2 m
  /// were commanded.
  double commanded_m = 0.2, commanded_rad = 0.4;
  double still_m = 0.02, still_rad = 0.02;
};

/// Odometry that does not follow the node's own commands: wheels stalled against something, the
/// motors off (an emergency stop the node cannot see), or an odometry driver that goes on
/// publishing its last pose with fresh stamps. The node then drives blind on a pose that stands,
/// towards goals that never come nearer. Commands hold until the next one (integrated as
/// published, the zeros of a hold included); times on one clock (the liveness clock).
/// Thread-safe: commands come from the gate, odometry and queries from the sensor threads.
class StallMonitor {
 public:
  explicit StallMonitor(StallLimits limits = {}) : lim_(limits) {}
  /// A command published at `now_s`.
  void commanded(double now_s, double v, double w);
  /// Odometry arrived at `now_s`. Only commands up to the newest odometry are judged: a slow
  /// odometry driver has not yet had its chance to show the newer ones.
  void odometry(double now_s, const Pose2& pose);
  /// Why odometry does not follow the commands; empty while it does.
  std::string fault() const;
  /// Forgets everything (a new repeat).
  void reset();

 private:
  /// Adds the command in force from the last event to `now_s`.
  void integrate_locked(double now_s);
  StallLimits lim_;
  mutable std::mutex mutex_;
  double last_s_ = 0, v_ = 0, w_ = 0;
  bool started_ = false;
  std::optional<Pose2> last_pose_;
  double commanded_m_ = 0, commanded_rad_ = 0;  ///< since odometry last moved (turned)
  double moved_m_ = 0, turned_rad_ = 0;         ///< odometry's path since then, below the floors
  double judged_m_ = 0, judged_rad_ = 0;        ///< the commanded ones at the newest odometry
};

/// A 64-bit hash of `n` bytes (RepeatedContent's content).
uint64_t content_hash(const void* data, size_t n);

/// A driver that republishes its last measurement with fresh stamps (a capture thread stalled
/// behind a publishing timer) keeps its sensor alive by arrival. A laser's ranges and a camera's
/// pixels carry noise: they are never the same twice once the robot has moved. The same content
/// as when the robot stood `min_m` (`min_rad`) away is old.
class RepeatedContent {
 public:
  RepeatedContent(std::string what, double min_m = 0.1, double min_rad = 0.1)
      : what_(std::move(what)), min_m_(min_m), min_rad_(min_rad) {}
  /// `min_m` or `min_rad` 0: that motion never makes content old.
  /// A message of content `hash` arrived at `now_s`, odometry then at `pose` (nothing: unknown,
  /// no judgement). Returns why it is old; empty when it is new or the robot has not moved far
  /// enough since that content first came.
  std::string observe(uint64_t hash, const std::optional<Pose2>& pose, double now_s);
  void reset() { seen_ = false; }

 private:
  std::string what_;
  double min_m_, min_rad_;
  bool seen_ = false;
  uint64_t hash_ = 0;
  double first_s_ = 0;
  std::optional<Pose2> first_pose_;  ///< odometry when this content first came
  int repeats_ = 0;
};

/// Runs `body`; an exception never leaves it: `on_error` gets "NAME: WHAT" instead (and its own
/// exceptions are swallowed). Returns false when `body` threw.
bool guarded(const char* name, const std::function<void()>& body,
             const std::function<void(const std::string&)>& on_error) noexcept;

/// Runs `f` on a thread of its own and waits at most `timeout_s` for it; returns whether it
/// finished. For the last command of a dying process: a lock held by the failing thread may
/// block `f` for good, and the process must end anyway.
bool run_for_at_most(std::function<void()> f, double timeout_s) noexcept;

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
  /// Lifts the hold only when its reason starts with `prefix`, in one step: a hold of another
  /// reason put on meanwhile (a fatal error) stays. Returns whether it lifted one.
  bool release_if(const std::string& prefix);
  /// The watchdog's holds start with this: they are lifted by release_if when the sensors are
  /// back, and give way to any other hold (hold() replaces their reason, never the other way).
  static constexpr const char* kWatchdog = "watchdog: ";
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
