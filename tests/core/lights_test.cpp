// Warp-based light sampling (common/core/src/lights.cpp): power conservation, equal luminance,
// colour from the radiance model, the progressive prefix, extremes. The PolarMap +
// SampleOptions dispatch is tested with its own implementation.
#include "ls/core/lights.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/mapping.h"
#include "ls/core/warp.h"

namespace ls {
namespace {

double Y(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }
double Y(const glm::vec3& c) { return luminance(c.x, c.y, c.z); }

std::vector<glm::dvec2> randomPoints(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec2> pts(n);
  for (glm::dvec2& p : pts) p = {U(rng), U(rng)};
  return pts;
}

// One jittered point per cell of a k x k grid, in row order.
std::vector<glm::dvec2> jitteredPoints(int k, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec2> pts;
  for (int b = 0; b < k; ++b)
    for (int a = 0; a < k; ++a) pts.push_back({(a + U(rng)) / k, (b + U(rng)) / k});
  return pts;
}

// Every light finite, rgb >= 0, direction unit with z >= 0.
void expectWellFormed(const LightSet& set) {
  ASSERT_EQ(set.direction.size(), set.rgb.size());
  for (std::size_t i = 0; i < set.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(std::isfinite(set.rgb[i][c])) << i;
      ASSERT_GE(set.rgb[i][c], 0.0f) << i;
      ASSERT_TRUE(std::isfinite(set.direction[i][c])) << i;
    }
    ASSERT_NEAR(glm::length(glm::dvec3(set.direction[i])), 1.0, 1e-6) << i;
    ASSERT_GE(set.direction[i].z, 0.0f) << i;
  }
}

void expectSumEquals(const LightSet& set, const glm::dvec3& total, double rel) {
  const glm::dvec3 sum = set.totalRgb();
  const double scale = std::max({total.x, total.y, total.z});
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], total[c], rel * scale) << "channel " << c;
}

template <class Warp>
class LightsTest : public ::testing::Test {};
using WarpTypes = ::testing::Types<StandardWarp, HavranWarp>;
TYPED_TEST_SUITE(LightsTest, WarpTypes);

// Sum rgb = the map's integral of L_rgb; every light carries Phi_Y / N; light i comes from
// point i; for N = 1, 72, 1000 and 65536, on maps up to 1e-8..1e8.
TYPED_TEST(LightsTest, PowerConservedAndLuminanceEqual) {
  std::vector<PolarMap> maps;
  maps.push_back(testmaps::skyGradient());
  maps.push_back(testmaps::sunSky(2.0, 0.6, 0.03, 1e4));
  maps.push_back(testmaps::randomMap(61, -8.0, 8.0, 0.2));
  maps.push_back(testmaps::hotCell(33, 44));
  for (const PolarMap& map : maps) {
    const TypeParam warp(map);
    const glm::dvec3 total = testmaps::mapTotalRgb(map);
    const double phiY = Y(total);
    for (std::size_t n : {std::size_t{1}, std::size_t{72}, std::size_t{1000}, std::size_t{65536}}) {
      const std::vector<glm::dvec2> pts = randomPoints(n, 7 + n);
      const LightSet set = sampleLights(warp, pts, total);
      ASSERT_EQ(set.size(), n);
      expectWellFormed(set);
      expectSumEquals(set, total, 1e-6);
      for (std::size_t i = 0; i < n; ++i) {
        ASSERT_NEAR(Y(set.rgb[i]), phiY / static_cast<double>(n), 1e-5 * phiY / static_cast<double>(n))
            << "light " << i << " of " << n;
        ASSERT_EQ(set.direction[i], glm::vec3(warp.sample(pts[i]).direction)) << i;
      }
    }
  }
}

// Light i's rgb = the chromaticity of the model's radiance at its direction, scaled to Phi_Y / N,
// then times a white balance s shared by all lights (and renormalised to Phi_Y / N).
TYPED_TEST(LightsTest, ColourIsTheModelsChromaticityTimesASharedBalance) {
  PolarMap map = testmaps::sunSky(1.0, 0.9, 0.1, 30.0);  // blue sky, warm sun
  const TypeParam warp(map);
  const glm::dvec3 total = testmaps::mapTotalRgb(map);
  const std::vector<glm::dvec2> pts = randomPoints(500, 3);
  const LightSet set = sampleLights(warp, pts, total);
  expectSumEquals(set, total, 1e-6);
  glm::dvec3 ratio0(0.0);
  bool balanced = false;
  for (std::size_t i = 0; i < set.size(); ++i) {
    glm::dvec3 radiance;
    warp.sample(pts[i], radiance);
    // rgb_c / radiance_c = r_i s_c: divided by the green ratio it is s_c / s_G for every light.
    const glm::dvec3 q = glm::dvec3(set.rgb[i]) / radiance;
    const glm::dvec3 ratio = q / q.y;
    if (i == 0) {
      ratio0 = ratio;
      balanced = std::abs(ratio.x - 1.0) > 1e-4 || std::abs(ratio.z - 1.0) > 1e-4;
    }
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(ratio[c], ratio0[c], 1e-4 * ratio0[c]) << i;
  }
  EXPECT_TRUE(balanced) << "the two-colour map needs a balance other than 1";
}

// A map of one chromaticity: every light has exactly that chromaticity (balance 1).
TYPED_TEST(LightsTest, OneChromaticityMapGivesThatColour) {
  PolarMap map = testmaps::randomMap(62, -3.0, 3.0, 0.0);
  for (std::size_t k = 0; k < map.rgb.size(); k += 3) {
    const float y = map.rgb[k + 1];
    map.rgb[k] = 1.5f * y;
    map.rgb[k + 2] = 0.5f * y;
  }
  const TypeParam warp(map);
  const glm::dvec3 total = testmaps::mapTotalRgb(map);
  const glm::dvec3 chroma = total / Y(total);
  const LightSet set = sampleLights(warp, randomPoints(300, 4), total);
  for (std::size_t i = 0; i < set.size(); ++i) {
    const glm::dvec3 c = glm::dvec3(set.rgb[i]) / Y(set.rgb[i]);
    for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(c[ch], chroma[ch], 1e-5 * chroma[ch]) << i;
  }
}

// A single hot cell at the zenith, the horizon and on the seam: every light of non-zero power
// lies within one cell of it.
TYPED_TEST(LightsTest, HotCellLightsStayAtTheCell) {
  const int w = kDefaultPolarWidth, h = kDefaultPolarHeight;
  for (auto [j0, i0] : {std::pair{17, 0}, std::pair{200, h - 1}, std::pair{0, 40},
                        std::pair{w - 1, 40}, std::pair{w - 1, h - 1}}) {
    const PolarMap map = testmaps::hotCell(j0, i0, 1e8);
    const TypeParam warp(map);
    const glm::dvec3 total = testmaps::mapTotalRgb(map);
    const LightSet set = sampleLights(warp, randomPoints(256, 5), total);
    expectWellFormed(set);
    expectSumEquals(set, total, 1e-6);
    for (std::size_t i = 0; i < set.size(); ++i) {
      if (Y(set.rgb[i]) <= 0.0) continue;
      const Cell c = directionToPolarCell(glm::dvec3(set.direction[i]), w, h);
      const int dj = std::min(std::abs(c.j - j0), w - std::abs(c.j - j0));
      EXPECT_LE(dj, 1) << j0 << " " << i0 << " light " << i;
      EXPECT_LE(std::abs(c.i - i0), 1) << j0 << " " << i0 << " light " << i;
    }
  }
}

// The first n of N lights, rescaled by N/n, carry the whole luminous power.
TYPED_TEST(LightsTest, PrefixCarriesTheWholePower) {
  const PolarMap map = testmaps::sunSky(4.0, 1.2, 0.05, 1e3);
  const TypeParam warp(map);
  const glm::dvec3 total = testmaps::mapTotalRgb(map);
  const LightSet set = sampleLights(warp, randomPoints(1000, 6), total);
  for (std::size_t n : {std::size_t{1}, std::size_t{7}, std::size_t{72}, std::size_t{500},
                        std::size_t{1000}}) {
    const LightSet pre = set.prefix(n);
    ASSERT_EQ(pre.size(), n);
    EXPECT_NEAR(Y(pre.totalRgb()), Y(total), 1e-5 * Y(total)) << n;
  }
}

TYPED_TEST(LightsTest, ZeroAndOneLight) {
  const PolarMap map = testmaps::sunSky(2.0, 0.6, 0.03, 1e4);
  const TypeParam warp(map);
  const glm::dvec3 total = testmaps::mapTotalRgb(map);
  EXPECT_TRUE(sampleLights(warp, std::span<const glm::dvec2>(), total).empty());
  for (const glm::dvec2& u : randomPoints(20, 8)) {
    const LightSet one = sampleLights(warp, std::span<const glm::dvec2>(&u, 1), total);
    ASSERT_EQ(one.size(), 1u);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(one.rgb[0][c], total[c], 1e-6 * total[c]);
  }
}

// Black map: N lights of zero rgb at the uniform-hemisphere directions of the points.
TYPED_TEST(LightsTest, BlackMapGivesDarkUniformLights) {
  const PolarMap map(kDefaultPolarWidth, kDefaultPolarHeight);
  const TypeParam warp(map);
  const std::vector<glm::dvec2> pts = randomPoints(100, 9);
  const LightSet set = sampleLights(warp, pts, glm::dvec3(0.0));
  ASSERT_EQ(set.size(), pts.size());
  expectWellFormed(set);
  for (std::size_t i = 0; i < set.size(); ++i) {
    EXPECT_EQ(set.rgb[i], glm::vec3(0.0f));
    EXPECT_EQ(set.direction[i], glm::vec3(squareToUniformHemisphere(pts[i])));
  }
}

// Saturated colours (pure red and pure blue halves): no white balance can fix the count of red
// against blue lights, so the balance stops short; channels stay >= 0, luminance stays exact.
TYPED_TEST(LightsTest, SaturatedMapKeepsChannelsNonNegative) {
  PolarMap map(kDefaultPolarWidth, kDefaultPolarHeight);
  for (int i = 0; i < map.height; ++i)
    for (int j = 0; j < map.width; ++j)
      testmaps::setCell(map, j, i, j < map.width / 2 ? glm::dvec3(2.0, 0, 0) : glm::dvec3(0, 0, 5.0));
  const TypeParam warp(map);
  const glm::dvec3 total = testmaps::mapTotalRgb(map);
  for (std::size_t n : {std::size_t{3}, std::size_t{72}, std::size_t{1001}}) {
    const LightSet set = sampleLights(warp, randomPoints(n, 10 + n), total);
    expectWellFormed(set);
    EXPECT_NEAR(Y(set.totalRgb()), Y(total), 1e-5 * Y(total));
    for (std::size_t i = 0; i < n; ++i)
      EXPECT_NEAR(Y(set.rgb[i]), Y(total) / static_cast<double>(n), 1e-5 * Y(total) / static_cast<double>(n));
    // A multiplicative balance keeps zero channels zero: each light keeps its pure colour.
    for (const glm::vec3& c : set.rgb) {
      EXPECT_EQ(c.y, 0.0f);
      EXPECT_TRUE((c.x > 0.0f) != (c.z > 0.0f));
    }
  }
}

// NaN, infinite and negative cells, and a non-finite total passed in: never NaN or Inf out.
TYPED_TEST(LightsTest, BadInputNeverGivesNaN) {
  PolarMap map = testmaps::skyGradient(36, 18);
  const float inf = std::numeric_limits<float>::infinity();
  const float bad[] = {std::numeric_limits<float>::quiet_NaN(), inf, -inf, -5.0f};
  for (int i = 0; i < 18; ++i)
    for (int j = 0; j < 36; j += 3) map.cell(j, i)[(i + j) % 3] = bad[(i + j) % 4];
  const TypeParam warp(map);
  const std::vector<glm::dvec2> pts = randomPoints(200, 11);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const glm::dvec3& total : {glm::dvec3(1.0, 2.0, 3.0), glm::dvec3(nan, 1.0, 1.0),
                                  glm::dvec3(inf, inf, inf), glm::dvec3(-1.0), glm::dvec3(0.0)}) {
    const LightSet set = sampleLights(warp, pts, total);
    ASSERT_EQ(set.size(), pts.size());
    expectWellFormed(set);
  }
}

// The lights reproduce the map's irradiance on a horizontal surface: exact quadrature
// E(+z) = sum_ij L_ij (2pi/W)(sin^2 theta_{i+1} - sin^2 theta_i) / 2, against 4096 lights from
// a jittered grid.
TYPED_TEST(LightsTest, IrradianceMatchesTheMap) {
  for (const PolarMap& map : {testmaps::skyGradient(), testmaps::sunSky(2.0, 0.6, 0.05, 1e3)}) {
    glm::dvec3 exact(0.0);
    for (int i = 0; i < map.height; ++i) {
      const double s0 = std::sin(kHalfPi * i / map.height), s1 = std::sin(kHalfPi * (i + 1) / map.height);
      for (int j = 0; j < map.width; ++j) {
        const float* c = map.cell(j, i);
        exact += glm::dvec3(c[0], c[1], c[2]) * (kTwoPi / map.width) * 0.5 * (s1 * s1 - s0 * s0);
      }
    }
    const TypeParam warp(map);
    const LightSet set = sampleLights(warp, jitteredPoints(64, 12), testmaps::mapTotalRgb(map));
    const glm::dvec3 e = irradiance(set, {0.0, 0.0, 1.0});
    EXPECT_NEAR(Y(e), Y(exact), 0.01 * Y(exact));
  }
}

TYPED_TEST(LightsTest, TinyAndHugeMaps) {
  const PolarMap tiny = testmaps::uniformMap(1, 1, glm::dvec3(1.0, 2.0, 3.0));
  const PolarMap huge = testmaps::randomMap(63, -2.0, 2.0, 0.2, 4096, 2048);
  for (const PolarMap* map : {&tiny, &huge}) {
    const TypeParam warp(*map);
    const glm::dvec3 total = testmaps::mapTotalRgb(*map);
    const LightSet set = sampleLights(warp, randomPoints(16, 13), total);
    expectWellFormed(set);
    expectSumEquals(set, total, 1e-6);
    for (std::size_t i = 0; i < set.size(); ++i)
      EXPECT_NEAR(Y(set.rgb[i]), Y(total) / 16.0, 1e-5 * Y(total) / 16.0);
  }
}

}  // namespace
}  // namespace ls
