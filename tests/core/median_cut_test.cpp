// Median cut (common/core/src/median_cut.cpp): energy, counts, hot cells, balance, extremes.
#include "ls/core/median_cut.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"

namespace ls {
namespace {

// Total power computed independently of the library: per cell L * (2pi/W)(cos t0 - cos t1).
glm::dvec3 referenceTotal(const PolarMap& map) {
  glm::dvec3 sum(0.0);
  for (int i = 0; i < map.height; ++i) {
    const double t0 = kHalfPi * i / map.height, t1 = kHalfPi * (i + 1) / map.height;
    const double omega = kTwoPi / map.width * (std::cos(t0) - std::cos(t1));
    for (int j = 0; j < map.width; ++j) {
      const float* c = map.cell(j, i);
      sum += omega * glm::dvec3(c[0], c[1], c[2]);
    }
  }
  return sum;
}

PolarMap randomMap(int w, int h, unsigned seed, double lo = 0.0, double hi = 1.0) {
  PolarMap map(w, h);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(lo, hi);
  for (float& v : map.rgb) v = static_cast<float>(U(rng));
  return map;
}

PolarMap uniformMap(int w, int h, float value) {
  PolarMap map(w, h);
  std::fill(map.rgb.begin(), map.rgb.end(), value);
  return map;
}

void expectSane(const LightSet& lights) {
  for (std::size_t k = 0; k < lights.size(); ++k) {
    const glm::dvec3 d(lights.direction[k]);
    ASSERT_TRUE(std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z));
    EXPECT_NEAR(glm::length(d), 1.0, 1e-6);
    EXPECT_GE(d.z, -1e-6);
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(std::isfinite(lights.rgb[k][c]));
      EXPECT_GE(lights.rgb[k][c], 0.0f);
    }
    if (k > 0) {
      const glm::dvec3 a(lights.rgb[k - 1]), b(lights.rgb[k]);
      EXPECT_GE(luminance(a.x, a.y, a.z), luminance(b.x, b.y, b.z) * (1.0 - 1e-5));
    }
  }
}

void expectEnergy(const LightSet& lights, const glm::dvec3& total, double tol) {
  const glm::dvec3 sum = lights.totalRgb();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], total[c], tol * std::max(total[c], 1e-300));
}

TEST(MedianCut, EnergyConservedAndCountExact) {
  const PolarMap map = randomMap(360, 90, 1);
  const glm::dvec3 total = referenceTotal(map);
  const MedianCut mc(map);
  for (std::size_t n : {1u, 2u, 3u, 16u, 72u, 256u, 1000u, 1024u}) {
    const LightSet lights = mc.cut(n);
    EXPECT_EQ(lights.size(), n);
    expectSane(lights);
    expectEnergy(lights, total, 1e-6);  // float rgb per light, summed in double
  }
}

TEST(MedianCut, SingleLightIsTotalAtMeanDirection) {
  const PolarMap map = uniformMap(360, 90, 2.0f);
  const LightSet lights = MedianCut(map).cut(1);
  ASSERT_EQ(lights.size(), 1u);
  expectEnergy(lights, referenceTotal(map), 1e-6);
  // Mean direction of a uniform hemisphere is +z.
  EXPECT_NEAR(lights.direction[0].z, 1.0, 1e-6);
}

// One light sits at the normalised power-weighted mean direction of the whole map, computed here
// by an independent midpoint rule (16 x 16 samples per cell).
TEST(MedianCut, DirectionIsPowerCentroid) {
  const PolarMap map = randomMap(72, 18, 13);
  const int s = 16;
  const double dp = kTwoPi / (map.width * s), dt = kHalfPi / (map.height * s);
  glm::dvec3 centroid(0.0);
  for (int i = 0; i < map.height * s; ++i) {
    const double t = (i + 0.5) * dt;
    for (int j = 0; j < map.width * s; ++j) {
      const float* c = map.cell(j / s, i / s);
      centroid += luminance(c[0], c[1], c[2]) * std::sin(t) *
                  sphericalToDirection((j + 0.5) * dp, t);
    }
  }
  centroid = glm::normalize(centroid);
  const LightSet one = MedianCut(map).cut(1);
  ASSERT_EQ(one.size(), 1u);
  // Angle between them (float direction: about 1e-7 rad of rounding).
  const glm::dvec3 d = glm::normalize(glm::dvec3(one.direction[0]));
  EXPECT_LT(glm::length(glm::cross(d, centroid)), 1e-6);
  EXPECT_GT(glm::dot(d, centroid), 0.0);
  // The weighting matters: the centroid of this random map is measurably off the zenith.
  EXPECT_LT(centroid.z, 1.0 - 1e-6);
}

TEST(MedianCut, BlackMapGivesNoLights) {
  const PolarMap map(360, 90);
  const MedianCut mc(map);
  EXPECT_TRUE(mc.cut(0).empty());
  EXPECT_TRUE(mc.cut(1).empty());
  EXPECT_TRUE(mc.cut(72).empty());
}

TEST(MedianCut, ZeroOneAndMoreThanCells) {
  const PolarMap map = randomMap(360, 90, 2, 0.1, 1.0);
  const MedianCut mc(map);
  EXPECT_TRUE(mc.cut(0).empty());
  EXPECT_EQ(mc.cut(1).size(), 1u);
  // 65536 > 32400 cells: every cell becomes its own region.
  const LightSet all = mc.cut(65536);
  EXPECT_EQ(all.size(), map.cellCount());
  expectSane(all);
  expectEnergy(all, referenceTotal(map), 1e-6);
  // Each light then sits inside its own cell: no two lights share a cell.
  std::vector<int> seen(map.cellCount(), 0);
  for (std::size_t k = 0; k < all.size(); ++k) {
    const Cell c = directionToPolarCell(glm::dvec3(all.direction[k]), map.width, map.height);
    ++seen[static_cast<std::size_t>(c.i * map.width + c.j)];
  }
  EXPECT_EQ(*std::max_element(seen.begin(), seen.end()), 1);
}

// The light count is min(n, lit cells): a sparse map cannot give more lights than lit cells.
TEST(MedianCut, CountLimitedByLitCells) {
  PolarMap map(360, 90);
  const int lit[][2] = {{3, 0}, {100, 10}, {359, 89}, {180, 45}, {181, 45}};
  for (const auto& c : lit) map.cell(c[0], c[1])[1] = 5.0f;
  const MedianCut mc(map);
  EXPECT_EQ(mc.cut(3).size(), 3u);
  EXPECT_EQ(mc.cut(5).size(), 5u);
  const LightSet lights = mc.cut(100);
  EXPECT_EQ(lights.size(), 5u);
  expectEnergy(lights, referenceTotal(map), 1e-6);
}

// A single hot cell at the zenith, the horizon and either side of the seam: one light, in it.
TEST(MedianCut, HotCellOnBlack) {
  const int cells[][2] = {{0, 0}, {200, 0}, {17, 89}, {0, 40}, {359, 40}, {359, 89}};
  for (const auto& c : cells) {
    PolarMap map(360, 90);
    float* px = map.cell(c[0], c[1]);
    px[0] = 1e8f;
    px[1] = 5e7f;
    px[2] = 1.0f;
    const LightSet lights = MedianCut(map).cut(72);
    ASSERT_EQ(lights.size(), 1u);
    expectSane(lights);
    expectEnergy(lights, referenceTotal(map), 1e-6);
    const Cell got = directionToPolarCell(glm::dvec3(lights.direction[0]), 360, 90);
    EXPECT_EQ(got.j, c[0]);
    EXPECT_EQ(got.i, c[1]);
  }
}

// The same on a dim background, 16 orders of magnitude below: the power stays with the cell.
TEST(MedianCut, HotCellOnDimBackgroundExtremeRange) {
  const int cells[][2] = {{0, 0}, {17, 89}, {0, 40}, {359, 40}};
  for (const auto& c : cells) {
    PolarMap map = uniformMap(360, 90, 1e-8f);
    float* px = map.cell(c[0], c[1]);
    px[0] = px[1] = px[2] = 1e8f;
    const LightSet lights = MedianCut(map).cut(64);
    EXPECT_EQ(lights.size(), 64u);
    expectSane(lights);
    expectEnergy(lights, referenceTotal(map), 1e-6);
    // Power of lights whose direction is within one cell (column wraps at the seam) of the hot
    // cell.
    double near = 0.0, all = 0.0;
    for (std::size_t k = 0; k < lights.size(); ++k) {
      const glm::dvec3 rgb(lights.rgb[k]);
      const double y = luminance(rgb.x, rgb.y, rgb.z);
      all += y;
      const Cell got = directionToPolarCell(glm::dvec3(lights.direction[k]), 360, 90);
      const int dj = std::min(std::abs(got.j - c[0]), 360 - std::abs(got.j - c[0]));
      // At the zenith every column meets the pole: one row is enough there.
      if (std::abs(got.i - c[1]) <= 1 && (dj <= 1 || c[1] == 0)) near += y;
    }
    EXPECT_GE(near, (1.0 - 1e-9) * all);
  }
}

// A uniform map cut into 2^k regions: near-equal power (splits are at cell boundaries, so
// regions differ by at most a few slices).
TEST(MedianCut, UniformMapBalancedPowers) {
  const PolarMap map = uniformMap(360, 90, 1.0f);
  const MedianCut mc(map);
  for (std::size_t n : {2u, 4u, 8u, 16u, 64u, 256u}) {
    const LightSet lights = mc.cut(n);
    ASSERT_EQ(lights.size(), n);
    double lo = 1e300, hi = 0.0;
    for (const glm::vec3& c : lights.rgb) {
      lo = std::min(lo, static_cast<double>(c.y));
      hi = std::max(hi, static_cast<double>(c.y));
    }
    // Up to 8 the halvings are exact by symmetry; later ones are off by up to a slice.
    const double tol = n <= 8 ? 1e-6 : n <= 16 ? 0.05 : n <= 64 ? 0.15 : 0.25;
    EXPECT_LE(hi / lo, 1.0 + tol) << "n = " << n;
  }
}

// Regions of a random map are disjoint and cover it: each light's direction lies in a
// distinct region, so with n = 8 the mean direction of a region is inside the hemisphere and
// the lights are not all on top of each other.
TEST(MedianCut, LightsSpreadOverUniformMap) {
  const PolarMap map = uniformMap(360, 90, 1.0f);
  const LightSet lights = MedianCut(map).cut(8);
  ASSERT_EQ(lights.size(), 8u);
  double minAngle = 10.0;
  for (std::size_t a = 0; a < lights.size(); ++a) {
    for (std::size_t b = a + 1; b < lights.size(); ++b) {
      const double c = glm::dot(glm::dvec3(lights.direction[a]), glm::dvec3(lights.direction[b]));
      minAngle = std::min(minAngle, std::acos(std::clamp(c, -1.0, 1.0)));
    }
  }
  EXPECT_GT(minAngle, 0.3);
}

// Bad values (NaN, Inf, negative) count as zero; the output never holds NaN.
TEST(MedianCut, NonFiniteAndNegativeCountAsZero) {
  PolarMap map = randomMap(64, 16, 4, 1e-8, 1e8);
  PolarMap clean = map;
  map.cell(3, 3)[0] = std::nanf("");
  map.cell(4, 3)[1] = INFINITY;
  map.cell(5, 3)[2] = -3.0f;
  clean.cell(3, 3)[0] = 0.0f;
  clean.cell(4, 3)[1] = 0.0f;
  clean.cell(5, 3)[2] = 0.0f;
  const LightSet lights = MedianCut(map).cut(100);
  EXPECT_EQ(lights.size(), 100u);
  expectSane(lights);
  expectEnergy(lights, referenceTotal(clean), 1e-6);
}

TEST(MedianCut, SmallMaps) {
  const PolarMap one = uniformMap(1, 1, 3.0f);
  const LightSet l1 = MedianCut(one).cut(10);
  ASSERT_EQ(l1.size(), 1u);
  expectEnergy(l1, referenceTotal(one), 1e-6);
  const PolarMap strip = randomMap(1, 7, 9, 0.5, 1.0);
  const LightSet l7 = MedianCut(strip).cut(10);
  EXPECT_EQ(l7.size(), 7u);
  expectSane(l7);
  expectEnergy(l7, referenceTotal(strip), 1e-6);
}

}  // namespace
}  // namespace ls
