// The shared white balance of importance-sampled lights (common/core/src/colour_balance.cpp).
#include "ls/core/colour_balance.h"

#include <random>

#include <gtest/gtest.h>

#include "ls/core/polar_map.h"

namespace ls {
namespace {

double Y(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }

// Lights of random colours, each of luminance y.
LightSet randomLights(std::size_t n, double y, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.05, 1.0);
  LightSet set;
  for (std::size_t i = 0; i < n; ++i) {
    glm::dvec3 c{U(rng), U(rng), U(rng)};
    c *= y / Y(c);
    set.push({0.0f, 0.0f, 1.0f}, glm::vec3(c));
  }
  return set;
}

TEST(ColourBalance, ReachesTheTargetAndKeepsEqualLuminance) {
  for (std::size_t n : {std::size_t{1}, std::size_t{8}, std::size_t{72}, std::size_t{4096}}) {
    const double y = 2.0;
    LightSet set = randomLights(n, y, static_cast<unsigned>(n));
    const LightSet before = set;
    // A target of the same luminance but another colour (a bluer sky than the samples).
    glm::dvec3 target = set.totalRgb() * glm::dvec3(0.8, 1.0, 1.6);
    target *= Y(set.totalRgb()) / Y(target);
    const ColourBalanceResult r = balanceColours(set, target, y);
    if (n == 1) {
      // One light: its colour becomes the target's exactly.
      EXPECT_LT(r.residual, 1e-6);
    }
    EXPECT_LT(r.residual, 1e-6) << n;
    const glm::dvec3 sum = set.totalRgb();
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], target[c], 1e-5 * target[c]) << n;
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_NEAR(Y(glm::dvec3(set.rgb[i])), y, 1e-5 * y) << i;
      // Shared balance: rgb_c / before_c over the green ratio is the same for every light.
      const glm::dvec3 q = glm::dvec3(set.rgb[i]) / glm::dvec3(before.rgb[i]);
      const glm::dvec3 q0 = glm::dvec3(set.rgb[0]) / glm::dvec3(before.rgb[0]);
      EXPECT_NEAR(q.x / q.y, q0.x / q0.y, 1e-4);
      EXPECT_NEAR(q.z / q.y, q0.z / q0.y, 1e-4);
    }
  }
}

TEST(ColourBalance, AlreadyBalancedListIsUnchanged) {
  LightSet set = randomLights(50, 1.0, 7);
  const LightSet before = set;
  const ColourBalanceResult r = balanceColours(set, set.totalRgb(), 1.0);
  EXPECT_LT(r.residual, 1e-6);
  for (std::size_t i = 0; i < set.size(); ++i) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(set.rgb[i][c], before.rgb[i][c], 1e-5f);
  }
}

// Pure primaries: the balance cannot change how many lights are red, so it cannot reach the
// target; luminance stays exact, zero channels stay zero, nothing is negative or NaN.
TEST(ColourBalance, InfeasibleTargetStopsShortSafely) {
  LightSet set;
  const double y = 1.0;
  for (int i = 0; i < 10; ++i) {
    if (i < 3) {
      set.push({0, 0, 1}, {static_cast<float>(y / 0.2126), 0.0f, 0.0f});
    } else {
      set.push({0, 0, 1}, {0.0f, 0.0f, static_cast<float>(y / 0.0722)});
    }
  }
  const glm::dvec3 target{10.0 * y / 0.2126 / 2.0, 0.0, 10.0 * y / 0.0722 / 2.0};  // 50/50
  const ColourBalanceResult r = balanceColours(set, target, y);
  EXPECT_GT(r.residual, 0.1);
  for (const glm::vec3& c : set.rgb) {
    EXPECT_NEAR(Y(glm::dvec3(c)), y, 1e-5);
    EXPECT_EQ(c.y, 0.0f);
    EXPECT_TRUE((c.x > 0.0f) != (c.z > 0.0f));
  }
}

TEST(ColourBalance, EmptyAndZeroCases) {
  LightSet empty;
  EXPECT_EQ(balanceColours(empty, {1, 1, 1}, 1.0).iterations, 0);
  LightSet set = randomLights(5, 1.0, 3);
  const LightSet before = set;
  balanceColours(set, {1, 1, 1}, 0.0);  // no luminance to share: untouched
  EXPECT_EQ(set.rgb, before.rgb);
  // A target without green: green is removed, luminance kept by the other channels.
  balanceColours(set, {3.0, 0.0, 3.0}, 1.0);
  for (const glm::vec3& c : set.rgb) {
    EXPECT_EQ(c.y, 0.0f);
    EXPECT_NEAR(Y(glm::dvec3(c)), 1.0, 1e-5);
  }
}

}  // namespace
}  // namespace ls
