// Angular regions (common/core/src/angular_regions.cpp): the table respects the radius bound,
// the region lists hold exactly the lights within beta, and every light that can reach a normal
// is in the list of that normal's region.
#include "ls/core/angular_regions.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"

namespace ls {
namespace {

glm::dvec3 randomSphere(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double z = 2.0 * u(rng) - 1.0;
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  const double phi = kTwoPi * u(rng);
  return {r * std::cos(phi), r * std::sin(phi), z};
}

double angle(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0));
}

// Normals that stress the table: random, axes, cube edges and corners, texel corners.
std::vector<glm::dvec3> testNormals(int cubeSize, std::size_t randomCount) {
  std::mt19937_64 rng(11);
  std::vector<glm::dvec3> ns;
  for (std::size_t i = 0; i < randomCount; ++i) ns.push_back(randomSphere(rng));
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 e(0.0);
    e[a] = 1.0;
    ns.push_back(e);
    ns.push_back(-e);
  }
  for (double x : {-1.0, 1.0})
    for (double y : {-1.0, 1.0}) {
      ns.push_back(glm::normalize(glm::dvec3(x, y, 0.0)));
      ns.push_back(glm::normalize(glm::dvec3(x, 0.0, y)));
      ns.push_back(glm::normalize(glm::dvec3(0.0, x, y)));
      for (double z : {-1.0, 1.0}) ns.push_back(glm::normalize(glm::dvec3(x, y, z)));
    }
  const double step = 2.0 / cubeSize;
  for (int face = 0; face < 6; ++face)
    for (int i = 0; i <= cubeSize; ++i)
      for (int j = 0; j <= cubeSize; j += 3) {
        const glm::dvec3 c = cubeFaceDirection(face, -1.0 + step * i, -1.0 + step * j);
        ns.push_back(c);
        ns.push_back(glm::normalize(c + glm::dvec3(1e-7, -1e-7, 1e-7)));
      }
  return ns;
}

LightSet randomLights(std::size_t n, std::uint64_t seed, bool fullSphere) {
  std::mt19937_64 rng(seed);
  LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    glm::dvec3 d = randomSphere(rng);
    if (!fullSphere) d.z = std::abs(d.z);
    s.push(glm::vec3(d), glm::vec3(1.0f));
  }
  return s;
}

TEST(SphericalFibonacci, UnitAndSpread) {
  const std::vector<glm::vec3> c = sphericalFibonacci(200);
  ASSERT_EQ(c.size(), 200u);
  double minAngle = kPi;
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_NEAR(glm::length(glm::dvec3(c[i])), 1.0, 1e-6);
    for (std::size_t j = 0; j < i; ++j)
      minAngle = std::min(minAngle, angle(glm::dvec3(c[i]), glm::dvec3(c[j])));
  }
  // Equal-area cells of 4pi/200 sr have a diameter near 0.28 rad: no two centres much closer.
  EXPECT_GT(minAngle, 0.15);
}

TEST(AngularRegions, TableNeverViolatesRadiusAndMostlyEqualsExactNearest) {
  for (int s : {32, 8}) {
    const AngularRegions regions({200, s});
    EXPECT_GT(regions.radius(), 0.1);
    EXPECT_LT(regions.radius(), s == 32 ? 0.3 : 0.5);
    EXPECT_DOUBLE_EQ(regions.beta(), regions.radius() + kHalfPi);
    const std::vector<glm::dvec3> ns = testNormals(s, 100000);
    std::size_t same = 0;
    double worst = 0.0;
    for (const glm::dvec3& n : ns) {
      const std::uint32_t r = regions.regionOf(glm::vec3(n));
      ASSERT_LT(r, regions.size());
      const double a = angle(n, glm::dvec3(regions.centres()[r]));
      ASSERT_LE(a, regions.radius()) << n.x << " " << n.y << " " << n.z;
      worst = std::max(worst, a);
      if (r == regions.nearestRegion(n)) ++same;
    }
    // The bound is tight (corners realise it) and the table is right for most normals.
    EXPECT_GT(worst, 0.9 * regions.radius());
    EXPECT_GT(static_cast<double>(same) / static_cast<double>(ns.size()), s == 32 ? 0.9 : 0.6);
  }
}

TEST(AngularRegions, FewRegionsFallBackToTrivialBound) {
  for (std::size_t k : {1u, 2u}) {
    const AngularRegions regions({k, 4});
    EXPECT_EQ(regions.size(), k);
    EXPECT_DOUBLE_EQ(regions.beta(), kPi);
    LightSet lights = randomLights(100, 5, true);
    RegionLights lists;
    buildRegionLights(regions, lights, lists);
    for (std::size_t r = 0; r < k; ++r) EXPECT_EQ(lists.lightsOf(r).size(), 100u);
  }
}

TEST(AngularRegions, DegenerateNormalsGiveAValidRegion) {
  const AngularRegions regions;
  for (const glm::vec3& n : {glm::vec3(0.0f), glm::vec3(std::nanf(""), 1.0f, 0.0f),
                             glm::vec3(1e-30f, 0.0f, 0.0f), glm::vec3(0.0f, -1e30f, 0.0f)}) {
    EXPECT_LT(regions.regionOf(n), regions.size());
  }
}

TEST(RegionLights, ListsHoldExactlyTheLightsWithinBeta) {
  const AngularRegions regions;
  const double cosBeta = std::cos(regions.beta());
  RegionLights lists;
  for (bool fullSphere : {false, true}) {
    const LightSet lights = randomLights(1024, fullSphere ? 2 : 1, fullSphere);
    buildRegionLights(regions, lights, lists);
    ASSERT_EQ(lists.regions(), regions.size());
    for (std::size_t r = 0; r < regions.size(); ++r) {
      const auto list = lists.lightsOf(r);
      ASSERT_TRUE(std::is_sorted(list.begin(), list.end()));
      std::vector<char> in(lights.size(), 0);
      for (std::uint32_t i : list) {
        ASSERT_LT(i, lights.size());
        in[i] = 1;
      }
      const glm::dvec3 c(regions.centres()[r]);
      std::size_t borderline = 0;
      for (std::size_t i = 0; i < lights.size(); ++i) {
        const double d = glm::dot(c, glm::dvec3(lights.direction[i]));
        if (std::abs(d - cosBeta) < 1e-6) {
          ++borderline;  // float rounding may decide either way
        } else {
          ASSERT_EQ(in[i] != 0, d >= cosBeta) << "region " << r << " light " << i;
        }
      }
      EXPECT_LE(borderline, 2u);
    }
  }
}

TEST(RegionLights, EveryLightReachingANormalIsInItsRegionList) {
  const AngularRegions regions;
  const LightSet lights = randomLights(1024, 3, false);
  RegionLights lists;
  buildRegionLights(regions, lights, lists);
  std::vector<std::vector<char>> member(regions.size(), std::vector<char>(lights.size(), 0));
  for (std::size_t r = 0; r < regions.size(); ++r)
    for (std::uint32_t i : lists.lightsOf(r)) member[r][i] = 1;
  for (const glm::dvec3& n : testNormals(regions.cubeSize(), 20000)) {
    const glm::vec3 nf(n);
    const std::uint32_t r = regions.regionOf(nf);
    for (std::size_t i = 0; i < lights.size(); ++i) {
      // The renderer's test, in float as a shader would do it.
      if (glm::dot(nf, lights.direction[i]) > 0.0f) {
        ASSERT_TRUE(member[r][i]) << "normal " << n.x << " " << n.y << " " << n.z << " light "
                                  << i;
      }
    }
  }
}

TEST(RegionLights, RebuildReusesBuffersForAnySize) {
  const AngularRegions regions({50, 16});
  RegionLights lists;
  for (std::size_t n : {1024u, 10u, 0u, 300u}) {
    const LightSet lights = randomLights(n, n + 1, false);
    buildRegionLights(regions, lights, lists);
    ASSERT_EQ(lists.offsets.size(), 51u);
    EXPECT_EQ(lists.offsets[0], 0u);
    for (std::size_t r = 0; r < 50; ++r) {
      ASSERT_LE(lists.offsets[r], lists.offsets[r + 1]);
      EXPECT_LE(lists.lightsOf(r).size(), n);
    }
    if (n == 0) {
      EXPECT_EQ(lists.offsets.back(), 0u);
    }
  }
}

TEST(RegionLights, FastAndPortableBuildsAgreeExactly) {
  const AngularRegions regions;
  RegionLights fast;
  RegionLights portable;
  for (std::size_t n : {0u, 1u, 7u, 8u, 9u, 300u, 1024u, 1031u}) {
    const LightSet lights = randomLights(n, 100 + n, n % 2 == 1);
    buildRegionLights(regions, lights, fast);
    buildRegionLightsPortable(regions, lights, portable);
    ASSERT_EQ(fast.offsets, portable.offsets) << n;
    for (std::size_t r = 0; r < regions.size(); ++r) {
      const auto a = fast.lightsOf(r);
      const auto b = portable.lightsOf(r);
      ASSERT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << n << " " << r;
    }
  }
}

TEST(LightsWithinCone, MatchesBruteForceAndLimits) {
  const LightSet lights = randomLights(1024, 4, false);
  std::mt19937_64 rng(5);
  std::vector<std::uint32_t> out;
  for (int trial = 0; trial < 50; ++trial) {
    const glm::dvec3 axis = randomSphere(rng);
    const double gamma = 0.05 * trial;
    lightsWithinCone(lights, glm::vec3(axis), gamma, out);
    ASSERT_TRUE(std::is_sorted(out.begin(), out.end()));
    std::vector<char> in(lights.size(), 0);
    for (std::uint32_t i : out) in[i] = 1;
    const glm::dvec3 a = glm::normalize(glm::dvec3(glm::vec3(axis)));
    for (std::size_t i = 0; i < lights.size(); ++i) {
      const double ang = angle(a, glm::dvec3(lights.direction[i]));
      if (std::abs(ang - 0.5 * gamma) > 1e-6) {
        ASSERT_EQ(in[i] != 0, ang <= 0.5 * gamma) << trial << " " << i;
      }
    }
  }
  lightsWithinCone(lights, {0.0f, 0.0f, 1.0f}, kTwoPi, out);
  EXPECT_EQ(out.size(), lights.size());
  lightsWithinCone(lights, {0.0f, 0.0f, 0.0f}, 1.0, out);
  EXPECT_TRUE(out.empty());
  lightsWithinCone(lights, lights.direction[17], 1e-3, out);
  EXPECT_NE(std::find(out.begin(), out.end(), 17u), out.end());
}

}  // namespace
}  // namespace ls
