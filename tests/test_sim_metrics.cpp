#include "sim/metrics.hpp"

#include <gtest/gtest.h>

using namespace retrace;
using namespace retrace::sim;

TEST(SimMetrics, PathRmsIsTheDistanceFromTheTaughtPath) {
  const std::vector<Vec2> taught{{0, 0}, {5, 0}, {5, 5}};
  std::vector<Vec2> on, beside;
  // Beside the first segment, short of the corner (where the second segment is as near).
  for (double x = 0; x <= 4.5; x += 0.5) on.emplace_back(x, 0), beside.emplace_back(x, 0.1);
  EXPECT_NEAR(path_rms(on, taught), 0.0, 1e-12);
  EXPECT_NEAR(path_rms(beside, taught), 0.1, 1e-9);
  // Past the corner the nearest segment is the second one.
  EXPECT_NEAR(path_rms({{5.2, 3}}, taught), 0.2, 1e-9);
  EXPECT_EQ(path_rms({}, taught), 0.0);
}

TEST(SimMetrics, SuccessNeedsNoContactAndTheEndOrTheExpectedBlock) {
  EXPECT_TRUE(run_succeeded(true, false, 0.1, 0, false));
  EXPECT_FALSE(run_succeeded(true, false, 0.1, 1, false));  // a contact fails any run
  EXPECT_FALSE(run_succeeded(true, false, kSuccessEndErrorM + 0.01, 0, false));
  EXPECT_FALSE(run_succeeded(false, true, 0.1, 0, false));  // blocked where it should arrive
  EXPECT_TRUE(run_succeeded(false, true, 5.0, 0, true));    // blocked where the route is
  EXPECT_FALSE(run_succeeded(true, false, 0.0, 0, true));   // through a route said blocked
}
