#include "sim/operator.hpp"

#include <gtest/gtest.h>

using namespace retrace;

namespace {
/// Drives the operator kinematically; returns the distance driven and whether it finished.
std::pair<double, bool> drive(const std::vector<Vec2>& route, double speed) {
  sim::PurePursuit op(route, speed);
  const Vec2 d = route[1] - route[0];
  Pose2 p{route[0].x(), route[0].y(), std::atan2(d.y(), d.x())};
  double driven = 0;
  for (int k = 0; k < 20000 && !op.done(); ++k) {
    const auto [v, w] = op.command(p);
    const double dt = 0.05;
    p.x += v * dt * std::cos(p.yaw);
    p.y += v * dt * std::sin(p.yaw);
    p.yaw = wrap_angle(p.yaw + w * dt);
    driven += std::abs(v) * dt;
  }
  return {driven, op.done()};
}

double length(const std::vector<Vec2>& r) {
  double s = 0;
  for (size_t i = 1; i < r.size(); ++i) s += (r[i] - r[i - 1]).norm();
  return s;
}
}  // namespace

TEST(SimOperator, DrivesBothLapsOfARouteThatComesBackToItsStart) {
  // Two laps of a 6 x 4 m rectangle; the fifth waypoint lies 0.1 m from the start.
  const std::vector<Vec2> route{{0, 0},   {6, 0},   {6, 4},   {0, 4},  {0, 0.1},
                                {6, 0.1}, {6, 4.1}, {0, 4.1}, {0, 0.2}};
  const auto [driven, done] = drive(route, 0.3);
  EXPECT_TRUE(done);
  EXPECT_NEAR(driven, length(route), 0.05 * length(route));
}

TEST(SimOperator, FigureEightIsDrivenInOrder) {
  const std::vector<Vec2> route{{0, 0},  {3, 3},  {6, 0},   {3, -3},     {0, 0},
                                {-3, 3}, {-6, 0}, {-3, -3}, {-0.2, -0.2}};
  const auto [driven, done] = drive(route, 0.3);
  EXPECT_TRUE(done);
  EXPECT_NEAR(driven, length(route), 0.05 * length(route));
}
