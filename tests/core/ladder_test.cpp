// The one light-count ladder (ls/core/ladder.h) and the places that must agree with it.
#include "ls/core/ladder.h"

#include <gtest/gtest.h>

#include "ls/core/pattern.h"

namespace ls {
namespace {

TEST(Ladder, CountsAreEightTimesPowersOfThree) {
  EXPECT_EQ(ladderCount(0), 8u);
  for (int k = 1; k < 10; ++k) EXPECT_EQ(ladderCount(k), 3 * ladderCount(k - 1));
  EXPECT_EQ(ladderCount(2), 72u);   // the paper's counts are on it
  EXPECT_EQ(ladderCount(3), 216u);
}

TEST(Ladder, EndsCoverAFrameAndEndAtItsSize) {
  EXPECT_TRUE(ladderEnds(0).empty());
  EXPECT_EQ(ladderEnds(1), (std::vector<std::size_t>{1}));
  EXPECT_EQ(ladderEnds(8), (std::vector<std::size_t>{8}));
  EXPECT_EQ(ladderEnds(9), (std::vector<std::size_t>{8, 9}));
  EXPECT_EQ(ladderEnds(1944), (std::vector<std::size_t>{8, 24, 72, 216, 648, 1944}));
  for (std::size_t n : {2u, 30u, 100u, 1000u, 65536u}) {
    const std::vector<std::size_t> e = ladderEnds(n);
    ASSERT_FALSE(e.empty());
    EXPECT_EQ(e.back(), n);
    for (std::size_t k = 0; k + 1 < e.size(); ++k) EXPECT_EQ(e[k], ladderCount(static_cast<int>(k)));
  }
}

TEST(Ladder, TheRelaxedPatternsBlocksEndOnIt) {
  // The relaxed Halton pattern is built in ladder blocks up to its limit.
  std::size_t k = 0;
  while (ladderCount(static_cast<int>(k)) < relaxedPatternLimit()) ++k;
  EXPECT_EQ(ladderCount(static_cast<int>(k)), relaxedPatternLimit());
}

}  // namespace
}  // namespace ls
