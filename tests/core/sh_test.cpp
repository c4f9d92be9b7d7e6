// SH L2 of PolarMaps (sh.h): analytic values of a constant map, the Ramamoorthi-Hanrahan
// irradiance of a single light against the clamped cosine's known L2 truncation, orthonormality.
#include <cmath>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"
#include "ls/core/reference.h"
#include "ls/core/sh.h"

namespace ls {
namespace {

constexpr double kPiD = std::numbers::pi;

TEST(Sh, ConstantMapHasTheAnalyticCoefficients) {
  PolarMap map(360, 90);
  for (std::size_t k = 0; k < map.rgb.size(); k += 3) {
    map.rgb[k] = 1.0f;
    map.rgb[k + 1] = 2.0f;
    map.rgb[k + 2] = 0.5f;
  }
  const ShCoefficients sh = projectSh(map);
  // Upper hemisphere of constant L: L00 = L 2pi Y00, L10 = L pi c1 (integral of z dw = pi),
  // L20 = c3 L integral (3z^2 - 1) dw = 0, the others vanish by symmetry in phi.
  const glm::dvec3 l(1.0, 2.0, 0.5);
  const glm::dvec3 e00 = l * 2.0 * kPiD * 0.5 / std::sqrt(kPiD);
  const glm::dvec3 e10 = l * kPiD * std::sqrt(3.0 / (4.0 * kPiD));
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(sh[0][c], e00[c], 1e-12);
    EXPECT_NEAR(sh[2][c], e10[c], 1e-12);
    for (int k : {1, 3, 4, 5, 6, 7, 8}) EXPECT_NEAR(sh[static_cast<std::size_t>(k)][c], 0.0, 1e-12);
  }
  // Its SH irradiance at the zenith.
  const glm::dvec3 e = shIrradiance(sh, {0.0, 0.0, 1.0});
  // pi L / 2 from l = 0 and pi L / 2 from l = 1 (L20 = 0): exactly the true pi L.
  EXPECT_NEAR(e.x, kPiD, 1e-9);
  EXPECT_NEAR(e.y, 2.0 * kPiD, 1e-9);
}

TEST(Sh, SingleLightMatchesTheClampedCosineTruncation) {
  // A small bright patch acts as one directional light of irradiance P.
  PolarMap map(720, 180);
  const glm::dvec3 d = sphericalToDirection(0.7, 0.9);
  const auto cell = glm::ivec2(static_cast<int>(0.7 / kTwoPi * 720), static_cast<int>(0.9 / kHalfPi * 180));
  float* px = map.cell(cell.x, cell.y);
  px[0] = px[1] = px[2] = 1000.0f;
  const double p = 1000.0 * polarCellSolidAngle(cell.y, 720, 180);
  const glm::dvec3 at = polarToDirection({cell.x + 0.5, cell.y + 0.5}, 720, 180);
  const ShCoefficients sh = projectSh(map);
  const IrradianceReference ref(map);
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  double maxTruncation = 0.0;
  for (int k = 0; k < 200; ++k) {
    const glm::dvec3 n = glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
    const double c = glm::dot(n, at);
    const double truncated = p * (0.25 + 0.5 * c + 5.0 / 32.0 * (3.0 * c * c - 1.0));
    const double esh = shIrradiance(sh, n).x;
    EXPECT_NEAR(esh, truncated, 2e-4 * p);
    // The exact irradiance differs by the L2 truncation's known error (at most P/16 + a bit at
    // the light and its antipode, 3P/32 on the terminator).
    const double exact = ref.irradiance(n).x;
    maxTruncation = std::max(maxTruncation, std::abs(esh - exact));
    EXPECT_LE(std::abs(esh - exact), 0.0938 * p + 2e-4 * p);
  }
  EXPECT_GT(maxTruncation, 0.05 * p);  // the truncation is real, not hidden by the test
  EXPECT_NEAR(shIrradiance(sh, at).x, 1.0625 * p, 2e-4 * p);
  EXPECT_NEAR(shIrradiance(sh, -at).x, 0.0625 * p, 2e-4 * p);
  (void)d;
}

TEST(Sh, BasisIsOrthonormalOverTheSphere) {
  // Monte Carlo-free check: a fine Fibonacci sum over the whole sphere.
  const std::vector<glm::dvec3> dirs = referenceNormals(20000);
  for (int a = 0; a < 9; ++a)
    for (int b = 0; b < 9; ++b) {
      double s = 0.0;
      for (const glm::dvec3& d : dirs) {
        const auto y = shBasis(d);
        s += y[static_cast<std::size_t>(a)] * y[static_cast<std::size_t>(b)];
      }
      s *= 4.0 * kPiD / static_cast<double>(dirs.size());
      EXPECT_NEAR(s, a == b ? 1.0 : 0.0, 2e-3) << a << "," << b;
    }
}

TEST(Sh, ProjectorOfAnotherSizeGivesZeros) {
  const ShProjector pr(36, 9);
  const ShCoefficients sh = pr.project(testmaps::skyGradient(40, 10));
  for (const glm::dvec3& c : sh) EXPECT_EQ(c, glm::dvec3(0.0));
  // NaN and negative radiance count as 0.
  PolarMap m(36, 9);
  m.rgb[0] = std::nanf("");
  m.rgb[3] = -5.0f;
  for (const glm::dvec3& c : pr.project(m)) EXPECT_EQ(c, glm::dvec3(0.0));
}

}  // namespace
}  // namespace ls
