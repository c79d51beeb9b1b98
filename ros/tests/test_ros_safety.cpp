// The node's safety layer without a master: liveness by arrival, stamps, the clock monitor, the
// odometry history and its jumps, the gate and the guards of callbacks, odometry that does not
// follow the commands and sensors that repeat old content.
#include "safety.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <memory>
#include <stdexcept>
#include <thread>
#include <tuple>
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

namespace {
/// A base that follows commands ramped as the repeater's (0.5 m/s^2) after `latency_s`, its
/// odometry published every `odom_period_s`; commands at 10 Hz. `frozen_from_s`: from then on
/// odometry repeats its last pose (fresh arrivals). Returns the first time the monitor faulted
/// (-1: never) within `until_s`.
double first_stall(StallMonitor& m, double v_target, double w_target, double latency_s,
                   double odom_period_s, double frozen_from_s, double until_s) {
  std::vector<std::tuple<double, double, double>> sent;  // (time, v, w)
  double v = 0, w = 0, next_odom = 0;
  Pose2 pose{0, 0, 0}, last_published = pose;
  const double dt = 0.01;
  for (double t = 0; t < until_s; t += dt) {
    if (std::fmod(t + 1e-9, 0.1) < dt) {  // a command every 0.1 s, ramped
      v = std::min(v_target, v + 0.05), w = std::min(w_target, w + 0.2);
      m.commanded(t, v, w);
      sent.emplace_back(t, v, w);
    }
    // The base drives the command of latency_s ago.
    double bv = 0, bw = 0;
    for (const auto& [ts, cv, cw] : sent)
      if (ts <= t - latency_s) bv = cv, bw = cw;
    pose = Pose2{pose.x + bv * dt * std::cos(pose.yaw), pose.y + bv * dt * std::sin(pose.yaw),
                 pose.yaw + bw * dt};
    if (t >= next_odom) {
      if (frozen_from_s < 0 || t < frozen_from_s) last_published = pose;
      m.odometry(t, last_published);
      next_odom += odom_period_s;
      if (!m.fault().empty()) return t;
    }
  }
  return -1;
}
}  // namespace

TEST(StallMonitor, AHealthyBaseNeverStallsALaggingOrSlowOneNeitherFrozenOdometryDoes) {
  // Healthy bases: 0.5 s of latency, odometry at 50 Hz or at 2 Hz, driving or turning in place.
  for (const double latency : {0.0, 0.3, 0.5})
    for (const double period : {0.02, 0.5}) {
      StallMonitor drive, turn;
      EXPECT_LT(first_stall(drive, 0.35, 0, latency, period, -1, 20), 0) << latency << period;
      EXPECT_LT(first_stall(turn, 0, 0.9, latency, period, -1, 20), 0) << latency << period;
    }
  // Odometry frozen 5 s into the drive at 0.35 m/s: a fault once 0.2 m were commanded without
  // motion (0.57 s), and not before (at 50 Hz odometry, within its period of that).
  StallMonitor frozen;
  const double t = first_stall(frozen, 0.35, 0, 0.1, 0.02, 5.0, 20);
  EXPECT_GT(t, 5.0 + 0.2 / 0.35 - 0.05);
  EXPECT_LT(t, 5.0 + 0.2 / 0.35 + 0.05);
  EXPECT_NE(frozen.fault().find("0.20 m of travel commanded while it moved 0.0"), std::string::npos)
      << frozen.fault();
  // Turning in place on frozen odometry: a fault once 0.4 rad were commanded.
  StallMonitor turn;
  const double tt = first_stall(turn, 0, 0.9, 0.1, 0.02, 5.0, 20);
  EXPECT_GT(tt, 5.0 + 0.4 / 0.9 - 0.05);
  EXPECT_LT(tt, 5.0 + 0.4 / 0.9 + 0.05);
  EXPECT_NE(turn.fault().find("rad of turning commanded"), std::string::npos) << turn.fault();
  turn.reset();
  EXPECT_EQ(turn.fault(), "");
  // The check off: never.
  StallLimits off;
  off.commanded_m = off.commanded_rad = 0;
  StallMonitor unchecked(off);
  EXPECT_LT(first_stall(unchecked, 0.35, 0.9, 0.1, 0.02, 5.0, 20), 0);
}

TEST(StallMonitor, StandingRockingAndCommandsBeforeOdometryAreNoStall) {
  StallMonitor m;
  // Commands before any odometry: the liveness check's business, not a stall.
  m.commanded(0, 0.3, 0);
  EXPECT_EQ(m.fault(), "");
  // Zero commands for a minute on still odometry.
  for (double t = 1; t < 60; t += 0.1) m.commanded(t, 0, 0), m.odometry(t, Pose2{1, 2, 3});
  EXPECT_EQ(m.fault(), "");
  // Rocking 5 mm back and forth at 0.05 m/s for 20 s: it moves, though it gets nowhere.
  for (double t = 60; t < 80; t += 0.1) {
    const bool fwd = std::fmod(t, 0.2) < 0.1;
    m.commanded(t, fwd ? 0.05 : -0.05, 0);
    m.odometry(t, Pose2{1 + (fwd ? 0.005 : 0.0), 2, 3});
  }
  EXPECT_EQ(m.fault(), "");
  // Commanded, and odometry has not arrived since: not judged until it does.
  m.commanded(80, 0.35, 0);
  m.commanded(82, 0.35, 0);
  EXPECT_EQ(m.fault(), "");
  m.odometry(82, Pose2{1, 2, 3});
  EXPECT_NE(m.fault().find("does not follow"), std::string::npos);
}

TEST(RepeatedContent, TheSameContentIsOldOnlyOnceTheRobotMoved) {
  const std::vector<float> a(361, 2.5f);
  std::vector<float> b = a;
  b[180] = std::nextafter(2.5f, 3.0f);  // one beam one float step apart
  const uint64_t ha = content_hash(a.data(), a.size() * sizeof(float));
  EXPECT_EQ(ha, content_hash(a.data(), a.size() * sizeof(float)));
  EXPECT_NE(ha, content_hash(b.data(), b.size() * sizeof(float)));

  // A noiseless simulated laser on a robot standing: the same scan for a minute is no fault.
  RepeatedContent standing("scan", 0.1, 0.1);
  for (double t = 0; t < 60; t += 0.1) EXPECT_EQ(standing.observe(ha, Pose2{1, 1, 0}, t), "");
  // The same content while the robot drives at 0.35 m/s: old once it is 0.1 m from where it came.
  RepeatedContent driving("scan", 0.1, 0.1);
  std::string why;
  double t = 0;
  for (; t < 5 && why.empty(); t += 0.1) why = driving.observe(ha, Pose2{0.35 * t, 0, 0}, t);
  EXPECT_NEAR(t, 0.3 + 0.1, 1e-6);  // 0.07 m at 0.2 s was not yet, 0.105 m at 0.3 s is
  EXPECT_NE(why.find("the same scan 4 times over 0.30 s while odometry moved 0.1"),
            std::string::npos)
      << why;
  // ... and stays old while it repeats, the robot held there; new content is fresh at once.
  EXPECT_NE(driving.observe(ha, Pose2{0.14, 0, 0}, 6), "");
  EXPECT_EQ(driving.observe(content_hash(b.data(), b.size() * 4), Pose2{0.14, 0, 0}, 6.1), "");
  // Turning in place on the same content.
  RepeatedContent turning("image", 0.1, 0.1);
  EXPECT_EQ(turning.observe(ha, Pose2{0, 0, 0}, 0), "");
  EXPECT_EQ(turning.observe(ha, Pose2{0, 0, 0.09}, 0.1), "");
  EXPECT_NE(turning.observe(ha, Pose2{0, 0, 0.11}, 0.2).find("the same image"), std::string::npos);
  // Fresh content every message: never old.
  RepeatedContent fresh("scan", 0.1, 0.1);
  for (int i = 0; i < 50; ++i) {
    b[0] = static_cast<float>(i);
    EXPECT_EQ(fresh.observe(content_hash(b.data(), b.size() * 4), Pose2{0.1 * i, 0, 0}, i), "");
  }
  // Without odometry nothing is judged; with both limits 0 never.
  RepeatedContent blind("scan", 0.1, 0.1), off("scan", 0, 0);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(blind.observe(ha, std::nullopt, i), "");
    EXPECT_EQ(off.observe(ha, Pose2{1.0 * i, 0, 1.0 * i}, i), "");
  }
}
