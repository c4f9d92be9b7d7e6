// The L and H light sets (common/core/src/light_sets.cpp): prefixes, rescaled, same luminance;
// the folded H (every light's power into its nearest kept light) and the lobe error estimate.
#include "ls/core/light_sets.h"

#include <cmath>
#include <random>

#include <glm/geometric.hpp>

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

// n directions over the upper hemisphere (spherical Fibonacci) with unequal power: a bright
// patch around (1, 0, 1) carries most of it, as the lights of a cell level under a sun do.
LightSet unequalLights(std::size_t n) {
  LightSet s;
  const double golden = 3.14159265358979 * (3.0 - std::sqrt(5.0));
  const glm::dvec3 sun = glm::normalize(glm::dvec3(1, 0, 1));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double r = std::sqrt(1.0 - z * z);
    const glm::dvec3 d(r * std::cos(golden * static_cast<double>(i)),
                       r * std::sin(golden * static_cast<double>(i)), z);
    const double p = 0.01 + std::exp(20.0 * (glm::dot(d, sun) - 1.0));
    s.push(glm::vec3(d), glm::vec3(glm::dvec3(1.0, 0.9, 0.8) * p));
  }
  return s;
}

TEST(FoldLights, KeepsTheTotalAndGivesEachLightToItsNearestKeptLight) {
  const LightSet full = unequalLights(300);
  const FoldedLights h = foldLights(full, 40);
  ASSERT_EQ(h.lights.size(), 40u);
  ASSERT_EQ(h.keep.size(), 300u);
  const glm::dvec3 total = full.totalRgb(), kept = h.lights.totalRgb();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(kept[k], total[k], 1e-5 * total[k]);
  for (std::size_t j = 0; j < 300; ++j) {
    const std::uint32_t k = h.keep[j];
    if (j < 40) {
      EXPECT_EQ(k, j);  // a kept light stays itself
      continue;
    }
    const float mine = glm::dot(full.direction[k], full.direction[j]);
    for (std::size_t o = 0; o < 40; ++o) {
      EXPECT_LE(glm::dot(full.direction[o], full.direction[j]), mine) << j << " -> " << k;
    }
  }
  // Each H light's rgb is its group's sum, its direction the group's luminance-weighted mean.
  std::vector<glm::dvec3> rgb(40, glm::dvec3(0.0)), moment(40, glm::dvec3(0.0));
  for (std::size_t j = 0; j < 300; ++j) {
    rgb[h.keep[j]] += glm::dvec3(full.rgb[j]);
    moment[h.keep[j]] += glm::dvec3(full.rgb[j]).x * glm::dvec3(full.direction[j]);
  }
  for (std::size_t k = 0; k < 40; ++k) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(h.lights.rgb[k][c], rgb[k][c], 1e-5 * rgb[k][c] + 1e-9);
    EXPECT_GT(glm::dot(glm::dvec3(h.lights.direction[k]), glm::normalize(moment[k])), 1.0 - 1e-5);
  }
}

TEST(FoldLights, CountsAreClamped) {
  const LightSet full = unequalLights(10);
  const FoldedLights all = foldLights(full, 50);
  ASSERT_EQ(all.lights.size(), 10u);
  for (std::size_t i = 0; i < 10; ++i) {
    EXPECT_EQ(all.keep[i], i);
    EXPECT_EQ(all.lights.rgb[i], full.rgb[i]);
  }
  EXPECT_TRUE(foldLights(full, 0).lights.empty());
  EXPECT_TRUE(foldLights(LightSet{}, 5).lights.empty());
}

TEST(GlossyLobeError, ZeroForTheFullSetAndSmallerForTheFoldThanForThePrefixOnUnequalLights) {
  const LightSet full = unequalLights(400);
  const double e = 30.0;  // the built-in scene's glossy sphere (roughness 0.25)
  EXPECT_EQ(glossyLobeError(full, full, e), 0.0);
  EXPECT_EQ(glossyLobeError(LightSet{}, full, e), 0.0);
  // The prefix rescaled by N/n_H moves the bright patch's power where the first lights are; the
  // fold keeps it where it was.
  const double prefix = glossyLobeError(full, makeLightSets(full, 400, 50).high, e);
  const double fold50 = glossyLobeError(full, foldLights(full, 50).lights, e);
  const double fold150 = glossyLobeError(full, foldLights(full, 150).lights, e);
  EXPECT_GT(prefix, 0.1);
  EXPECT_LT(fold50, 0.5 * prefix);
  EXPECT_LT(fold150, fold50);  // more kept lights, less power moved
  // A sharper lobe sees the same fold as a larger error.
  EXPECT_GT(glossyLobeError(full, foldLights(full, 50).lights, 300.0), fold50);
}

}  // namespace
}  // namespace ls
