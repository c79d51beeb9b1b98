// The node's safety layer without a master: liveness by arrival, the clock monitor, the gate.
#include "safety.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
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
