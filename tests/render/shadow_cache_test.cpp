// ShadowCache (no GL): slots follow light identity and direction, only moved maps are redrawn,
// the budget takes the most moved first and never leaves a map undrawn, staleness is counted.
#include "ls/render/shadow_cache.h"

#include <cmath>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

namespace ls::render {
namespace {

glm::vec3 dir(double azimuthDeg, double elevationDeg) {
  const double a = azimuthDeg * M_PI / 180.0, e = elevationDeg * M_PI / 180.0;
  return glm::normalize(glm::vec3(static_cast<float>(std::cos(e) * std::cos(a)),
                                  static_cast<float>(std::cos(e) * std::sin(a)),
                                  static_cast<float>(std::sin(e))));
}

std::vector<glm::vec3> ring(std::size_t n, double elevationDeg, double turnDeg = 0.0) {
  std::vector<glm::vec3> d;
  for (std::size_t i = 0; i < n; ++i) {
    d.push_back(dir(360.0 * static_cast<double>(i) / static_cast<double>(n) + turnDeg, elevationDeg));
  }
  return d;
}

constexpr double kThreshold = 1.0 / 512.0;  // half a texel of a 512^2 map

TEST(ShadowCache, FirstListDrawsEveryMapThenASteadyListDrawsNone) {
  ShadowCache c;
  std::vector<int> slots, redraw;
  const auto d = ring(24, 40);
  c.assign(d, true, slots);
  c.plan(0, kThreshold, 8, redraw);
  EXPECT_EQ(redraw.size(), 24u);  // never drawn: outside the budget
  for (int f = 1; f < 10; ++f) {
    c.assign(d, true, slots);
    c.plan(static_cast<std::uint64_t>(f), kThreshold, 8, redraw);
    EXPECT_TRUE(redraw.empty());
    EXPECT_EQ(c.staleFrames(), 0u);
  }
  for (std::size_t k = 0; k < d.size(); ++k) EXPECT_EQ(slots[k], static_cast<int>(k));
}

TEST(ShadowCache, OnlyLightsMovedBeyondHalfATexelAreRedrawn) {
  ShadowCache c;
  std::vector<int> slots, redraw;
  auto d = ring(16, 30);
  c.assign(d, true, slots);
  c.plan(0, kThreshold, 0, redraw);
  // Light 3 moves by 0.05 degrees (under 1/512 rad = 0.11 degrees), light 7 by 0.5 degrees.
  d[3] = dir(360.0 * 3 / 16 + 0.05, 30);
  d[7] = dir(360.0 * 7 / 16, 30.5);
  c.assign(d, true, slots);
  c.plan(1, kThreshold, 0, redraw);
  ASSERT_EQ(redraw.size(), 1u);
  EXPECT_EQ(redraw[0], slots[7]);
  // Light 3 keeps drifting: once the sum passes the threshold its map is redrawn.
  d[3] = dir(360.0 * 3 / 16 + 0.15, 30);
  c.assign(d, true, slots);
  c.plan(2, kThreshold, 0, redraw);
  ASSERT_EQ(redraw.size(), 1u);
  EXPECT_EQ(redraw[0], slots[3]);
}

TEST(ShadowCache, BudgetTakesTheMostMovedFirstAndCountsTheWait) {
  ShadowCache c;
  std::vector<int> slots, redraw;
  auto d = ring(12, 45);
  c.assign(d, true, slots);
  c.plan(0, kThreshold, 4, redraw);
  ASSERT_EQ(redraw.size(), 12u);
  // Every light moves, light k by (k + 1) * 0.3 degrees.
  for (std::size_t k = 0; k < d.size(); ++k) {
    d[k] = dir(30.0 * static_cast<double>(k), 45.0 + 0.3 * static_cast<double>(k + 1));
  }
  c.assign(d, true, slots);
  c.plan(1, kThreshold, 4, redraw);
  ASSERT_EQ(redraw.size(), 4u);
  EXPECT_EQ(redraw, (std::vector<int>{slots[11], slots[10], slots[9], slots[8]}));
  EXPECT_EQ(c.staleSlots(), 8u);
  EXPECT_EQ(c.staleFrames(), 0u);  // they became stale this frame
  c.assign(d, true, slots);
  c.plan(2, kThreshold, 4, redraw);
  EXPECT_EQ(redraw, (std::vector<int>{slots[7], slots[6], slots[5], slots[4]}));
  EXPECT_EQ(c.staleFrames(), 1u);
  c.assign(d, true, slots);
  c.plan(3, kThreshold, 4, redraw);
  EXPECT_EQ(redraw.size(), 4u);
  EXPECT_EQ(c.staleSlots(), 0u);
  c.assign(d, true, slots);
  c.plan(4, kThreshold, 4, redraw);
  EXPECT_TRUE(redraw.empty());
}

TEST(ShadowCache, AnotherListOfTheSameSizeIsMatchedByDirectionNotIndex) {
  ShadowCache c;
  std::vector<int> slots, redraw;
  std::vector<glm::vec3> a = ring(8, 20), b = ring(8, 60);
  std::vector<glm::vec3> ab = a;
  ab.insert(ab.end(), b.begin(), b.end());
  c.assign(ab, true, slots);
  c.plan(0, kThreshold, 2, redraw);
  c.assign(a, true, slots);
  c.plan(1, kThreshold, 2, redraw);
  EXPECT_TRUE(redraw.empty());
  // b has a's size, but its lights are ab's second half: they take those maps.
  c.assign(b, true, slots);
  c.plan(2, kThreshold, 2, redraw);
  EXPECT_TRUE(redraw.empty());
  for (std::size_t k = 0; k < b.size(); ++k) EXPECT_EQ(slots[k], static_cast<int>(8 + k));
}

TEST(ShadowCache, ClustersFollowTheirDirectionWhenTheirOrderChanges) {
  ShadowCache c;
  std::vector<int> slots, redraw;
  auto d = ring(10, 50);
  c.assign(d, false, slots);
  c.plan(0, kThreshold, 0, redraw);
  std::vector<int> first = slots;
  std::vector<glm::vec3> reversed(d.rbegin(), d.rend());
  c.assign(reversed, false, slots);
  c.plan(1, kThreshold, 0, redraw);
  EXPECT_TRUE(redraw.empty());
  for (std::size_t k = 0; k < d.size(); ++k) EXPECT_EQ(slots[k], first[d.size() - 1 - k]);
}

TEST(ShadowCache, InvalidateRedrawsEveryMapInUseWhateverTheBudget) {
  ShadowCache c;
  std::vector<int> slots, redraw;
  const auto d = ring(20, 35);
  c.assign(d, true, slots);
  c.plan(0, kThreshold, 3, redraw);
  c.invalidate();
  c.assign(d, true, slots);
  c.plan(1, kThreshold, 3, redraw);
  EXPECT_EQ(redraw.size(), 20u);
  // Fewer lights later: only the ones in use are planned.
  const std::vector<glm::vec3> fewer(d.begin(), d.begin() + 5);
  c.invalidate();
  c.assign(fewer, true, slots);
  c.plan(2, kThreshold, 3, redraw);
  EXPECT_EQ(redraw.size(), 5u);
  EXPECT_EQ(c.used(), 5u);
}

}  // namespace
}  // namespace ls::render
