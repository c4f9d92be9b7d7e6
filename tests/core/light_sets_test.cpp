// The L and H light sets (common/core/src/light_sets.cpp): prefixes, rescaled, same luminance.
#include "ls/core/light_sets.h"

#include <random>

#include <gtest/gtest.h>

namespace ls {
namespace {

double luminance(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

// Equal-luminance lights (as importance sampling gives), varied chromaticity.
LightSet equalLuminance(std::size_t n) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.2, 1.0);
  LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    glm::dvec3 c(u(rng), u(rng), u(rng));
    c *= 0.05 / luminance(c);
    s.push(glm::vec3(0.0f, 0.0f, 1.0f), glm::vec3(c));
  }
  return s;
}

TEST(LightSets, PrefixesRescaledAndHInsideL) {
  const LightSet full = equalLuminance(256);
  const LightSetsLH sets = makeLightSets(full, 128, 32);
  ASSERT_EQ(sets.low.size(), 128u);
  ASSERT_EQ(sets.high.size(), 32u);
  for (std::size_t i = 0; i < 128; ++i) {
    EXPECT_EQ(sets.low.direction[i], full.direction[i]);
    for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(sets.low.rgb[i][k], 2.0f * full.rgb[i][k]);
  }
  for (std::size_t i = 0; i < 32; ++i) {
    EXPECT_EQ(sets.high.direction[i], sets.low.direction[i]);
    for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(sets.high.rgb[i][k], 8.0f * full.rgb[i][k]);
  }
}

TEST(LightSets, SameTotalLuminanceAsFullSet) {
  const LightSet full = equalLuminance(300);
  const double y = luminance(full.totalRgb());
  for (std::size_t nl : {300u, 200u, 77u, 1u}) {
    for (std::size_t nh : {nl, nl / 2, std::size_t{1}}) {
      const LightSetsLH sets = makeLightSets(full, nl, nh);
      EXPECT_NEAR(luminance(sets.low.totalRgb()), y, 1e-5 * y);
      if (!sets.high.empty()) {
        EXPECT_NEAR(luminance(sets.high.totalRgb()), y, 1e-5 * y);
      }
    }
  }
}

TEST(LightSets, CountsAreClamped) {
  const LightSet full = equalLuminance(10);
  const LightSetsLH a = makeLightSets(full, 50, 80);  // n_L <= N, n_H <= n_L
  EXPECT_EQ(a.low.size(), 10u);
  EXPECT_EQ(a.high.size(), 10u);
  const LightSetsLH b = makeLightSets(full, 4, 9);
  EXPECT_EQ(b.low.size(), 4u);
  EXPECT_EQ(b.high.size(), 4u);
  const LightSetsLH c = makeLightSets(full, 0, 0);
  EXPECT_TRUE(c.low.empty());
  EXPECT_TRUE(c.high.empty());
  const LightSetsLH d = makeLightSets(LightSet{}, 5, 5);
  EXPECT_TRUE(d.low.empty());
  EXPECT_TRUE(d.high.empty());
}

}  // namespace
}  // namespace ls
