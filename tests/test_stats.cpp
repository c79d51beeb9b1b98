#include "retrace/common/stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

using namespace retrace;

TEST(Stats, MedianOfAnOddCountIsTheMiddleValue) {
  EXPECT_EQ(stats::median({7.0, 1.0, 4.0}), 4.0);
  EXPECT_EQ(stats::median({5.0}), 5.0);
}

TEST(Stats, MedianOfAnEvenCountIsTheMeanOfTheMiddleTwo) {
  EXPECT_EQ(stats::median({1.0, 2.0, 4.0, 10.0}), 3.0);
  EXPECT_EQ(stats::median({8.0, 2.0}), 5.0);
}

TEST(Stats, QuantileZeroIsTheMinimumAndOneTheMaximum) {
  const std::vector<double> v{3.0, -2.0, 9.5, 0.0, 4.0};
  EXPECT_EQ(stats::quantile(v, 0.0), -2.0);
  EXPECT_EQ(stats::quantile(v, 1.0), 9.5);
}

TEST(Stats, QuantileInterpolatesLinearlyBetweenTheClosestRanks) {
  // numpy.quantile([10, 20, 30, 40, 50], 0.9) == 46: rank 0.9 * 4 = 3.6, 40 + 0.6 * 10.
  EXPECT_NEAR(stats::quantile({10, 20, 30, 40, 50}, 0.9), 46.0, 1e-12);
  // numpy.quantile([1, 2, 3, 4], 0.25) == 1.75: rank 0.75, 1 + 0.75 * 1.
  EXPECT_NEAR(stats::quantile({1, 2, 3, 4}, 0.25), 1.75, 1e-12);
  // On a rank exactly: no interpolation. Rank 0.5 * 4 = 2 of five values.
  EXPECT_EQ(stats::quantile({0, 100, 200, 300, 1000}, 0.5), 200.0);
}

TEST(Stats, UnsortedInputGivesTheSameAsSorted) {
  const std::vector<double> unsorted{50, 10, 40, 30, 20};
  EXPECT_NEAR(stats::quantile(unsorted, 0.9), 46.0, 1e-12);
  EXPECT_NEAR(stats::quantile(unsorted, 0.1), 14.0, 1e-12);
  EXPECT_EQ(stats::median(unsorted), 30.0);
  EXPECT_EQ(stats::median({9, 1, 8, 2, 7, 3}), 5.0);  // middle two 3 and 7
  EXPECT_EQ(stats::quantile(unsorted, 1.0), 50.0);
  EXPECT_EQ(stats::quantile(unsorted, 0.0), 10.0);
  const std::vector<double> shuffled{7, 2, 9, 0, 5, 3, 8, 1, 6, 4};  // 0..9
  EXPECT_NEAR(stats::quantile(shuffled, 0.25), 2.25, 1e-12);         // rank 2.25
  EXPECT_NEAR(stats::quantile(shuffled, 0.75), 6.75, 1e-12);         // rank 6.75
  EXPECT_NEAR(stats::median(shuffled), 4.5, 1e-12);
  // Long enough that a partial sort leaves the values above a rank unordered: the next rank is
  // the smallest of them, not whichever comes next. 37 i mod 100 runs through 0..99.
  std::vector<double> long_shuffled;
  for (int i = 0; i < 100; ++i) long_shuffled.push_back((37 * i) % 100);
  for (const double q : {0.1, 0.255, 0.5, 0.6, 0.905})
    EXPECT_NEAR(stats::quantile(long_shuffled, q), 99 * q, 1e-9) << "q " << q;
}

TEST(Stats, EmptyIsNanUnlessGiven) {
  EXPECT_TRUE(std::isnan(stats::median({})));
  EXPECT_TRUE(std::isnan(stats::quantile({}, 0.3)));
  EXPECT_EQ(stats::median({}, 0.0), 0.0);
  EXPECT_EQ(stats::quantile({}, 0.99, -1.0), -1.0);
  EXPECT_EQ(stats::median({2.0}, -1.0), 2.0);  // only for no values
}

TEST(Stats, QuantileOutsideZeroToOneThrows) {
  const std::vector<double> v{1, 2, 3};
  EXPECT_THROW(stats::quantile(v, -0.01), std::invalid_argument);
  EXPECT_THROW(stats::quantile(v, 1.01), std::invalid_argument);
  EXPECT_THROW(stats::quantile(v, 50), std::invalid_argument);  // a percentile, not a quantile
  EXPECT_THROW(stats::quantile(v, std::nan("")), std::invalid_argument);
  EXPECT_THROW(stats::quantile({}, 2.0), std::invalid_argument);  // checked before emptiness
  EXPECT_NO_THROW(stats::quantile(v, 0.0));
  EXPECT_NO_THROW(stats::quantile(v, 1.0));
}
