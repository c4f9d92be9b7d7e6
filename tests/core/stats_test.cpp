// ls/core/stats.h: the project's one percentile and median (nearest rank and the upper rule).
#include "ls/core/stats.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace ls {
namespace {

TEST(Stats, NearestRankPicksTheSmallestValueWithAtLeastPPercentAtOrBelow) {
  const std::vector<double> v{15, 20, 35, 40, 50};  // Wikipedia's example, shuffled below
  const std::vector<double> shuffled{40, 15, 50, 20, 35};
  EXPECT_EQ(percentile(shuffled, 5), 15.0);
  EXPECT_EQ(percentile(shuffled, 30), 20.0);   // rank ceil(1.5) = 2
  EXPECT_EQ(percentile(shuffled, 40), 20.0);   // rank 2 exactly: 40 % at or below 20
  EXPECT_EQ(percentile(shuffled, 50), 35.0);
  EXPECT_EQ(percentile(shuffled, 100), 50.0);
  EXPECT_EQ(percentile(shuffled, 0), 15.0);    // rank 0 -> the smallest
  EXPECT_EQ(percentile(shuffled, 250), 50.0);  // p clamped
  EXPECT_EQ(percentile(shuffled, -3), 15.0);
  // Even count: nearest rank gives the lower middle value, the upper rule the upper one.
  const std::vector<double> even{4, 1, 3, 2};
  EXPECT_EQ(percentile(even, 50), 2.0);
  EXPECT_EQ(upperPercentile(even, 50), 3.0);
  EXPECT_EQ(median(even), 3.0);
  EXPECT_EQ(median({5, 1, 3}), 3.0);
}

TEST(Stats, UpperRuleIsOneRankHigherOnlyAtWholeRanks) {
  std::vector<double> v;
  for (int i = 1; i <= 200; ++i) v.push_back(i);
  for (double p : {1.0, 12.5, 33.3, 50.0, 66.7, 99.0, 99.9}) {
    const double q = p / 100.0 * 200.0;
    const double near = *percentile(v, p);
    const double upper = *upperPercentile(v, p);
    EXPECT_EQ(near, std::max(1.0, std::ceil(q))) << p;
    EXPECT_EQ(upper, std::min(200.0, std::floor(q) + 1.0)) << p;
    EXPECT_EQ(upper - near, q == std::floor(q) ? 1.0 : 0.0) << p;
  }
  // The stream server's p99 of a window of 100 samples is its 100th value (index 99).
  std::vector<double> w;
  for (int i = 0; i < 100; ++i) w.push_back(i);
  EXPECT_EQ(upperPercentile(w, 99), 99.0);
  EXPECT_EQ(percentile(w, 99), 98.0);
}

TEST(Stats, NonFiniteValuesAreLeftOutAndNothingGivesNullopt) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(percentile({nan, 3, inf, 1, -inf, 2}, 50), 2.0);
  EXPECT_EQ(upperPercentile({nan, 3, inf, 1, -inf, 2}, 100), 3.0);
  EXPECT_FALSE(percentile({}, 50).has_value());
  EXPECT_FALSE(percentile({nan, inf}, 50).has_value());
  EXPECT_FALSE(upperPercentile({}, 50).has_value());
  EXPECT_EQ(median({}), 0.0);
}

}  // namespace
}  // namespace ls
