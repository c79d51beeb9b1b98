// The node's safety layer without a master: liveness by arrival, stamps, the clock monitor, the
// odometry history and its jumps, the gate and the guards of callbacks.
#include "safety.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <memory>
#include <stdexcept>
#include <thread>
#include <vector>

using namespace retrace::ros1;

TEST(SensorLiveness, TimeoutIsMeasuredPeriodsAboveTheFloor) {
  SensorLiveness scan("scan", 0.3, 3);
  EXPECT_TRUE(std::isinf(scan.age(5.0)));  // never received: stale
  EXPECT_TRUE(scan.stale(5.0));
  // A healthy 10 Hz laser: 0.1 s periods, timeout 3 x 0.1 = 0.3 s (the floor).
  for (int k = 0; k <= 20; ++k) scan.arrived(10.0 + 0.1 * k);
  EXPECT_NEAR(scan.rate_hz(), 10, 1e-6);
  EXPECT_NEAR(scan.timeout_s(), 0.3, 1e-9);
  EXPECT_FALSE(scan.stale(12.0 + 0.29));
  EXPECT_TRUE(scan.stale(12.0 + 0.31));
  // A 2 Hz sensor: 3 periods = 1.5 s, above the floor.
  SensorLiveness slow("slow", 0.3, 3);
  for (int k = 0; k <= 10; ++k) slow.arrived(0.5 * k);
  EXPECT_NEAR(slow.timeout_s(), 1.5, 1e-9);
  EXPECT_FALSE(slow.stale(5.0 + 1.4));
  EXPECT_TRUE(slow.stale(5.0 + 1.6));
}

TEST(SensorLiveness, JitterAndOneLateMessageDoNotMoveTheMedianPeriod) {
  SensorLiveness s("scan", 0.3, 3);
  double t = 0;
  for (int k = 0; k < 20; ++k) s.arrived(t += (k % 2 ? 0.09 : 0.11));
  s.arrived(t += 0.25);  // one late scan
  EXPECT_NEAR(s.period_s(), 0.11, 1e-9);
  EXPECT_NEAR(s.timeout_s(), 0.33, 1e-9);
}

TEST(SensorLiveness, AClockGoingBackMakesTheOldArrivalWorthless) {
  SensorLiveness s("odom", 0.3, 3);
  s.arrived(100);
  EXPECT_FALSE(s.stale(100.1));
  EXPECT_TRUE(std::isinf(s.age(50)));  // a restarted simulation: stale until a new message
  s.arrived(50);
  EXPECT_FALSE(s.stale(50.1));
  EXPECT_EQ(s.period_s(), 0);  // intervals across the jump are not periods
}

TEST(ClockMonitor, ZeroOrStandingClockIsAFaultNotCountingTheNodesOwnFrames) {
  ClockMonitor c(0.5);
  EXPECT_EQ(c.fault(0), "");  // not observed yet
  c.observe(0.0, 0.0);
  EXPECT_NE(c.fault(0.0).find("nothing publishes /clock"), std::string::npos);
  // Advancing clock: fine.
  for (int k = 1; k <= 10; ++k) c.observe(0.1 * k, 100 + 0.1 * k);
  EXPECT_EQ(c.fault(1.0), "");
  // Standing still for 0.6 s of wall time: a fault.
  for (int k = 11; k <= 16; ++k) c.observe(0.1 * k, 101.0);
  EXPECT_EQ(c.fault(1.4), "");
  EXPECT_NE(c.fault(1.6).find("has not advanced"), std::string::npos);
  // It advances again: healthy at once.
  c.observe(1.7, 101.1);
  EXPECT_EQ(c.fault(1.7), "");
  // A lock-step simulation waits while the node processes a frame: that time does not count,
  // whether the frame is over (busy) or still going on (processing_since).
  c.busy(1.75, 2.45);
  EXPECT_EQ(c.fault(2.5), "");
  EXPECT_EQ(c.fault(3.0, 2.5), "");
  EXPECT_NE(c.fault(3.0), "");  // 0.6 s standing outside any frame
  // Frames of a few milliseconds while the clock stands (a free-running robot whose /clock
  // died) excuse only those milliseconds.
  c.restart(10.0);
  for (int k = 0; k < 10; ++k) c.busy(10.0 + 0.1 * k, 10.0 + 0.1 * k + 0.003);
  EXPECT_NE(c.fault(10.6), "");
  // A frame that began before the clock last moved is excused only from that moment on.
  c.restart(20.0);
  c.busy(19.0, 20.1);
  EXPECT_NE(c.fault(20.65), "");
}

TEST(ClockMonitor, AClockGoingBackIsAFaultUntilClearedByANewRepeat) {
  ClockMonitor c(0.5);
  for (int k = 0; k <= 10; ++k) EXPECT_FALSE(c.observe(0.1 * k, 100 + 0.1 * k));
  EXPECT_EQ(c.fault(1.0), "");
  // A bag looped (or a simulation restarted): 101 -> 20.
  EXPECT_TRUE(c.observe(1.1, 20.0));
  const std::string why = c.fault(1.1);
  EXPECT_NE(why.find("went back 81.00 s"), std::string::npos) << why;
  EXPECT_TRUE(c.went_backwards());
  // The new timeline advancing, a resumed repeat (restart): still a fault.
  for (int k = 12; k <= 20; ++k) EXPECT_FALSE(c.observe(0.1 * k, 20 + 0.1 * k));
  c.restart(2.0);
  EXPECT_EQ(c.fault(2.0), why);
  // repeat/stop and repeat/start: forgotten.
  c.clear_backwards();
  EXPECT_EQ(c.fault(2.0), "");
  // Nothing on /clock any more reads zero: that fault, not a jump back.
  EXPECT_FALSE(c.observe(2.1, 0.0));
  EXPECT_FALSE(c.went_backwards());
  EXPECT_NE(c.fault(2.1).find("nothing publishes /clock"), std::string::npos);
}

TEST(StampProblem, ZeroAndFutureStampsAreRefused) {
  EXPECT_EQ(stamp_problem("odometry", 100.0, 100.2, 0.5), "");
  EXPECT_EQ(stamp_problem("odometry", 100.4, 100.0, 0.5), "");  // within the tolerance
  EXPECT_NE(stamp_problem("odometry", 101.0, 100.0, 0.5).find("in the future"), std::string::npos);
  // A zero stamp places a message nowhere in time, whatever the clock reads (even zero).
  for (double now : {100.0, 0.0}) {
    const std::string why = stamp_problem("camera image", 0.0, now, 0.5);
    EXPECT_NE(why.find("camera image stamped zero"), std::string::npos) << why;
  }
  EXPECT_EQ(stamp_problem("laser scan", 5.0, 0.0, 0.5), "");  // no clock yet: its own fault
}

TEST(OdomHistory, PosesAreInterpolatedAndNeverTakenFromOutsideTheHistory) {
  OdomHistory h(5);
  EXPECT_FALSE(h.at(10.0, 1.0, 0.3));
  EXPECT_EQ(h.no_pose(10.0, 1.0, 0.3), "no odometry received");
  for (int k = 0; k < 5; ++k) h.add(10.0 + 0.1 * k, Pose2{0.1 * k, 0, 0.2 * k});
  const auto mid = h.at(10.15, 1.0, 0.3);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->x, 0.15, 1e-9);
  EXPECT_NEAR(mid->yaw, 0.3, 1e-9);
  EXPECT_NEAR(h.at(10.0, 1.0, 0.3)->x, 0.0, 1e-12);  // the oldest stamp itself
  EXPECT_NEAR(h.at(10.6, 1.0, 0.3)->x, 0.4, 1e-12);  // a little after the newest: the newest
  // Older than the oldest pose kept: no pose (the oldest is the robot seconds earlier).
  EXPECT_FALSE(h.at(9.95, 1.0, 0.3));
  EXPECT_NE(h.no_pose(9.95, 1.0, 0.3).find("before the oldest"), std::string::npos);
  // Too far after the newest, or too far behind it.
  EXPECT_FALSE(h.at(10.8, 1.0, 0.3));
  EXPECT_NE(h.no_pose(10.8, 1.0, 0.3).find("after the newest"), std::string::npos);
  EXPECT_FALSE(h.at(10.05, 0.2, 0.3));
  EXPECT_NE(h.no_pose(10.05, 0.2, 0.3).find("behind the newest"), std::string::npos);
  // Capacity: the first pose is gone.
  h.add(10.5, Pose2{0.5, 0, 0});
  EXPECT_EQ(h.oldest_s(), 10.1);
  EXPECT_FALSE(h.at(10.05, 1.0, 0.3));
  // A stamp going back starts afresh.
  h.add(3.0, Pose2{7, 0, 0});
  EXPECT_EQ(h.oldest_s(), 3.0);
  EXPECT_NEAR(h.at(3.0, 1.0, 0.3)->x, 7.0, 1e-12);
}

TEST(OdomJump, ResetsJumpsAndStampsGoingBackAreCaughtJitterIsNot) {
  const MotionLimits lim = MotionLimits::for_commands(1.0, 2.0);  // 5 m/s, 10 rad/s
  EXPECT_DOUBLE_EQ(lim.max_speed, 5.0);
  EXPECT_DOUBLE_EQ(lim.max_yaw_rate, 10.0);
  EXPECT_DOUBLE_EQ(MotionLimits::for_commands(0.3, 0.5).max_speed, 3.0);  // the floor
  const Pose2 a{4.0, 2.0, 1.0};
  // Driving at 1 m/s and 1 rad/s at 50 Hz; a duplicate stamp with a millimetre of jitter.
  EXPECT_EQ(odom_jump(10.0, a, 10.02, Pose2{4.02, 2.0, 1.02}, lim), "");
  EXPECT_EQ(odom_jump(10.0, a, 10.0, Pose2{4.001, 2.0, 1.001}, lim), "");
  // Odometry reset to the origin: a jump.
  EXPECT_NE(odom_jump(10.0, a, 10.02, Pose2{0, 0, 0}, lim).find("jumped"), std::string::npos);
  // Turned half a turn in 20 ms.
  EXPECT_NE(odom_jump(10.0, a, 10.02, Pose2{4.0, 2.0, 1.0 + M_PI}, lim).find("turned"),
            std::string::npos);
  // Across +-pi is a small turn.
  EXPECT_EQ(odom_jump(10.0, Pose2{0, 0, 3.13}, 10.02, Pose2{0, 0, -3.13}, lim), "");
  // Its stamp went back.
  EXPECT_NE(odom_jump(10.0, a, 9.5, a, lim).find("went back"), std::string::npos);
  // ... but not by a few milliseconds (two driver threads), unless it also moved too far.
  EXPECT_EQ(odom_jump(10.0, a, 9.99, Pose2{4.01, 2.0, 1.0}, lim), "");
  EXPECT_NE(odom_jump(10.0, a, 9.99, Pose2{5.0, 2.0, 1.0}, lim).find("jumped"), std::string::npos);
  // After two seconds of silence, a metre is plausible.
  EXPECT_EQ(odom_jump(10.0, a, 12.0, Pose2{5.0, 2.0, 1.0}, lim), "");
  // Non-finite poses are the repeater's to stop on.
  EXPECT_EQ(odom_jump(10.0, a, 10.02, Pose2{NAN, 0, 0}, lim), "");
}

namespace {
struct Wire {
  std::vector<std::pair<double, double>> sent;
  CommandGate gate{[this](double v, double w) { sent.emplace_back(v, w); }, 1.0, 2.0};
};
}  // namespace

TEST(CommandGate, HoldsMakeEveryCommandZeroUntilReleased) {
  Wire wire;
  EXPECT_TRUE(wire.gate.command(0.3, 0.1));
  EXPECT_TRUE(wire.gate.hold("laser scan stale"));
  EXPECT_FALSE(wire.gate.hold("laser scan stale"));  // not new
  EXPECT_FALSE(wire.gate.command(0.3, 0.1));
  EXPECT_EQ(wire.gate.held(), "laser scan stale");
  EXPECT_EQ(wire.gate.release(), "laser scan stale");
  EXPECT_TRUE(wire.gate.command(5.0, -9.0));  // clamped to the limits
  const std::vector<std::pair<double, double>> expected = {
      {0.3, 0.1}, {0, 0}, {0, 0}, {0, 0}, {1.0, -2.0}};
  EXPECT_EQ(wire.sent, expected);
}

TEST(CommandGate, AWatchdogReleaseNeverLiftsAHoldOfAnotherReason) {
  // The watchdog lifts its own hold when the sensors are back; a fatal error's hold, put on
  // between its check and its release, must stay.
  Wire wire;
  wire.gate.hold("watchdog: laser scan stale");
  wire.gate.hold("frame processing failed: out of memory");
  EXPECT_FALSE(wire.gate.release_if("watchdog: "));
  EXPECT_FALSE(wire.gate.command(0.3, 0.1));
  EXPECT_EQ(wire.gate.held(), "frame processing failed: out of memory");
  // Nor does a watchdog hold that comes after it replace it.
  wire.gate.hold("watchdog: odometry stale");
  EXPECT_FALSE(wire.gate.release_if("watchdog: "));
  EXPECT_EQ(wire.gate.held(), "frame processing failed: out of memory");
  wire.gate.release();
  wire.gate.hold("watchdog: odometry stale");
  EXPECT_TRUE(wire.gate.release_if("watchdog: "));
  EXPECT_TRUE(wire.gate.command(0.3, 0.1));
}

TEST(CommandGate, NonFiniteCommandsAndReasonsToStopGiveZero) {
  Wire wire;
  EXPECT_FALSE(wire.gate.command(NAN, 0.1));
  EXPECT_FALSE(wire.gate.command(0.2, INFINITY));
  EXPECT_FALSE(wire.gate.command(0.2, 0.1, "paused"));
  for (const auto& c : wire.sent) EXPECT_EQ(c, std::make_pair(0.0, 0.0));
  EXPECT_EQ(wire.sent.size(), 3u);
}

TEST(CommandGate, NothingLeavesAfterTheFirstZeroOfShutdown) {
  // A decision thread keeps commanding motion while another shuts down: after the first zero of
  // the shutdown, every message on the wire is zero, and there are the shutdown's five zeros.
  std::mutex m;
  std::vector<std::pair<double, double>> sent;
  CommandGate gate(
      [&](double v, double w) {
        std::lock_guard lock(m);
        sent.emplace_back(v, w);
      },
      1.0, 2.0);
  std::atomic<bool> go{true};
  std::thread decisions([&] {
    while (go) gate.command(0.35, 0.2);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const int before = gate.published();
  gate.shutdown(5, 0.005);
  go = false;
  decisions.join();
  EXPECT_TRUE(gate.is_shut_down());
  std::lock_guard lock(m);
  ASSERT_GE(sent.size(), static_cast<size_t>(before) + 5);
  size_t first_zero = sent.size();
  for (size_t i = static_cast<size_t>(before); i < sent.size(); ++i)
    if (sent[i] == std::make_pair(0.0, 0.0)) {
      first_zero = i;
      break;
    }
  ASSERT_LT(first_zero, sent.size());
  EXPECT_EQ(sent.size() - first_zero, 5u);  // the five zeros, nothing else after the first
  for (size_t i = first_zero; i < sent.size(); ++i) EXPECT_EQ(sent[i], std::make_pair(0.0, 0.0));
  EXPECT_FALSE(gate.command(0.3, 0));
  EXPECT_EQ(gate.published(), static_cast<int>(sent.size()));
}

TEST(Guarded, AnExceptionInACallbackHoldsTheRobotAndNeverLeavesIt) {
  Wire wire;
  std::vector<std::string> errors;
  auto hold = [&](const std::string& what) {
    errors.push_back(what);
    wire.gate.hold(what);
  };
  EXPECT_TRUE(guarded(
      "odometry callback", [&] { wire.gate.command(0.3, 0); }, hold));
  EXPECT_FALSE(guarded(
      "odometry callback", [] { throw std::runtime_error("bad pose"); }, hold));
  EXPECT_FALSE(guarded(
      "watchdog", [] { throw 42; }, hold));
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_EQ(errors[0], "odometry callback: bad pose");
  EXPECT_NE(errors[1].find("watchdog: "), std::string::npos);
  EXPECT_EQ(wire.sent.back(), std::make_pair(0.0, 0.0));  // zero went out
  EXPECT_FALSE(wire.gate.command(0.3, 0));                // and holds
  // A failing error handler does not escape either.
  EXPECT_FALSE(guarded(
      "scan callback", [] { throw std::runtime_error("x"); },
      [](const std::string&) { throw std::logic_error("handler"); }));
}

TEST(RunForAtMost, ALastCommandThatBlocksDoesNotHoldTheProcess) {
  std::atomic<bool> ran{false};
  EXPECT_TRUE(run_for_at_most([&] { ran = true; }, 1.0));
  EXPECT_TRUE(ran);
  // A publisher whose lock the failing thread holds: given up after the timeout.
  auto release = std::make_shared<std::promise<void>>();
  std::shared_future<void> released = release->get_future().share();
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(run_for_at_most([released] { released.wait(); }, 0.05));
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waited, 0.05);
  EXPECT_LT(waited, 1.0);
  release->set_value();  // lets the detached thread end
  EXPECT_TRUE(run_for_at_most([] { throw std::runtime_error("publish failed"); }, 1.0));
}
