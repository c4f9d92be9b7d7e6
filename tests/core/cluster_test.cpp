// Greedy clustering to a light budget (common/core/src/cluster.cpp): the budget holds for every
// input, power is preserved, memberships follow the greedy rule, the two searches agree.
#include "ls/core/cluster.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"

namespace ls {
namespace {

glm::dvec3 unit(const glm::vec3& d) { return glm::normalize(glm::dvec3(d)); }

double chord2(const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 e = a - b;
  return glm::dot(e, e);
}

// Importance-sampled-like lights: random upper-hemisphere directions, equal luminance.
LightSet randomHemisphere(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 d = squareToUniformHemisphere({u(rng), u(rng)});
    const glm::vec3 tint(static_cast<float>(0.5 + u(rng)), static_cast<float>(0.5 + u(rng)),
                         static_cast<float>(0.5 + u(rng)));
    s.push(glm::vec3(d), tint * 0.01f);
  }
  return s;
}

// Spherical Fibonacci over the whole sphere: the worst case for the budget (no two close).
LightSet fibonacciSphere(std::size_t n) {
  LightSet s;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * static_cast<double>(i) + 1.0) / static_cast<double>(n);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * static_cast<double>(i);
    s.push(glm::vec3(glm::dvec3(r * std::cos(phi), r * std::sin(phi), z)), glm::vec3(1.0f));
  }
  return s;
}

// Dynamic range 1e-8..1e8 and some black lights.
LightSet wideRange(std::size_t n, std::uint64_t seed) {
  LightSet s = randomHemisphere(n, seed);
  std::mt19937_64 rng(seed + 1);
  std::uniform_real_distribution<double> e(-8.0, 8.0);
  for (std::size_t i = 0; i < n; ++i) {
    s.rgb[i] = (i % 7 == 3) ? glm::vec3(0.0f)
                            : glm::vec3(static_cast<float>(std::pow(10.0, e(rng))));
  }
  return s;
}

struct Case {
  std::string name;
  LightSet lights;
};

std::vector<Case> cases() {
  std::vector<Case> out;
  out.push_back({"empty", LightSet{}});
  out.push_back({"one", randomHemisphere(1, 1)});
  out.push_back({"random300", randomHemisphere(300, 2)});
  out.push_back({"random1024", randomHemisphere(1024, 3)});
  out.push_back({"fibonacci1024", fibonacciSphere(1024)});
  out.push_back({"fibonacci64", fibonacciSphere(64)});
  out.push_back({"wideRange500", wideRange(500, 4)});
  LightSet same;
  for (int i = 0; i < 200; ++i) same.push(glm::normalize(glm::vec3(0.3f, -0.2f, 0.9f)), glm::vec3(2.0f));
  out.push_back({"oneDirection", same});
  LightSet black = randomHemisphere(300, 5);
  for (glm::vec3& c : black.rgb) c = glm::vec3(0.0f);
  out.push_back({"black", black});
  LightSet opposite;  // pairs that cancel: the weighted mean of a merged pair is zero
  for (int i = 0; i < 8; ++i) {
    const glm::vec3 d = glm::vec3(fibonacciSphere(8).direction[static_cast<std::size_t>(i)]);
    opposite.push(d, glm::vec3(1.0f));
    opposite.push(-d, glm::vec3(1.0f));
  }
  out.push_back({"opposite", opposite});
  return out;
}

// Every invariant of one result.
void checkResult(const LightSet& in, const ClusterResult& r, std::size_t budget) {
  const std::size_t n = in.size();
  const std::size_t count = r.size();
  ASSERT_LE(count, std::max<std::size_t>(budget, 1));
  if (n == 0) {
    EXPECT_EQ(count, 0u);
    return;
  }
  ASSERT_GE(count, 1u);
  ASSERT_EQ(r.power.size(), count);
  ASSERT_EQ(r.memberOffsets.size(), count + 1);
  ASSERT_EQ(r.members.size(), n);
  EXPECT_EQ(r.memberOffsets.front(), 0u);
  EXPECT_EQ(r.memberOffsets.back(), n);

  // Members: each input exactly once, ascending within a cluster, seeds ascending.
  std::vector<int> seen(n, 0);
  for (std::uint32_t i : r.members) ++seen[i];
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i], 1) << "light " << i;
  std::uint32_t lastSeed = 0;
  for (std::size_t c = 0; c < count; ++c) {
    const auto m = r.membersOf(c);
    ASSERT_FALSE(m.empty());
    for (std::size_t k = 1; k < m.size(); ++k) ASSERT_LT(m[k - 1], m[k]);
    if (c > 0) {
      ASSERT_GT(m[0], lastSeed);
    }
    lastSeed = m[0];
  }

  // Greedy rule: a member is within eps of its seed and farther than eps from every earlier
  // seed; the seed is the first light not taken by an earlier cluster (margins for rounding).
  const double r2 = r.radius >= kPi ? 1e300 : std::pow(2.0 * std::sin(0.5 * r.radius), 2.0);
  std::vector<std::size_t> clusterOf(n);
  for (std::size_t c = 0; c < count; ++c)
    for (std::uint32_t i : r.membersOf(c)) clusterOf[i] = c;
  for (std::size_t c = 0; c < count; ++c) {
    const glm::dvec3 seed = unit(in.direction[r.membersOf(c)[0]]);
    for (std::uint32_t i : r.membersOf(c)) {
      EXPECT_LE(chord2(seed, unit(in.direction[i])), r2 * (1.0 + 1e-9) + 1e-15);
    }
    for (std::size_t i = r.membersOf(c)[0] + 1; i < n; ++i) {
      if (clusterOf[i] > c) {
        EXPECT_GT(chord2(seed, unit(in.direction[i])), r2 * (1.0 - 1e-9) - 1e-15);
      }
    }
  }

  // Power: per cluster the members' sum; in total the input's sum; lights are finite, unit.
  glm::dvec3 sumPower(0.0);
  for (std::size_t c = 0; c < count; ++c) {
    glm::dvec3 p(0.0);
    for (std::uint32_t i : r.membersOf(c)) p += glm::dvec3(in.rgb[i]);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.power[c][k], p[k], 1e-12 * p[k]);
    sumPower += r.power[c];
    const glm::vec3 d = r.lights.direction[c];
    const glm::vec3 rgb = r.lights.rgb[c];
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(std::isfinite(d[k]) && std::isfinite(rgb[k]));
      EXPECT_GE(rgb[k], 0.0f);
    }
    EXPECT_NEAR(glm::length(glm::dvec3(d)), 1.0, 1e-6);
    // The luminance-weighted mean of a cap's directions lies in the cap (eps < pi/2).
    if (r.radius < kHalfPi) {
      const glm::dvec3 seed = unit(in.direction[r.membersOf(c)[0]]);
      EXPECT_LE(chord2(seed, unit(d)), r2 * (1.0 + 1e-6) + 1e-12);
    }
  }
  const glm::dvec3 total = in.totalRgb();
  const glm::dvec3 totalOut = r.lights.totalRgb();
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(sumPower[k], total[k], 1e-12 * total[k]);
    EXPECT_NEAR(totalOut[k], total[k], 1e-6 * total[k]);
  }
}

TEST(ClusterRadius, FormulaAndLimits) {
  EXPECT_NEAR(clusterRadius(64, 1.85), 1.85 * std::asin(std::sqrt(2.0 / 64.0)), 1e-15);
  EXPECT_NEAR(clusterRadius(64, 1.85), 0.32877, 1e-4);
  EXPECT_NEAR(clusterRadius(2, 1.0), kHalfPi, 1e-15);
  EXPECT_NEAR(clusterRadius(1, 1.0), kHalfPi, 1e-15);
  EXPECT_NEAR(clusterRadius(0, 1.0), kHalfPi, 1e-15);
  EXPECT_GT(clusterRadius(1000, 1.85), 0.0);
  EXPECT_LT(clusterRadius(1000, 1.85), clusterRadius(100, 1.85));
}

TEST(Cluster, InvariantsForEveryInputBudgetAndSearch) {
  for (const Case& c : cases()) {
    for (std::size_t q : {0u, 1u, 2u, 3u, 8u, 64u, 256u, 5000u}) {
      for (ClusterSearch s : {ClusterSearch::BruteForce, ClusterSearch::KdTree,
                              ClusterSearch::Auto}) {
        SCOPED_TRACE(c.name + " Q=" + std::to_string(q) + " search=" +
                     std::to_string(static_cast<int>(s)));
        const ClusterResult r = clusterLights(c.lights, {q, 1.85, s});
        checkResult(c.lights, r, q);
      }
    }
  }
}

TEST(Cluster, BruteForceAndKdTreeAgreeExactly) {
  std::vector<LightSet> inputs;
  for (const Case& c : cases()) inputs.push_back(c.lights);
  for (std::uint64_t seed = 10; seed < 20; ++seed) inputs.push_back(randomHemisphere(700, seed));
  inputs.push_back(randomHemisphere(6000, 99));
  for (const LightSet& in : inputs) {
    for (std::size_t q : {1u, 7u, 64u, 200u, 600u}) {
      for (double cf : {0.5, 1.85, 3.0}) {
        const ClusterResult a = clusterLights(in, {q, cf, ClusterSearch::BruteForce});
        const ClusterResult b = clusterLights(in, {q, cf, ClusterSearch::KdTree});
        const ClusterResult automatic = clusterLights(in, {q, cf, ClusterSearch::Auto});
        ASSERT_EQ(a.members, automatic.members);
        ASSERT_EQ(a.lights.direction, automatic.lights.direction);
        ASSERT_EQ(a.radius, b.radius);
        ASSERT_EQ(a.memberOffsets, b.memberOffsets);
        ASSERT_EQ(a.members, b.members);
        ASSERT_EQ(a.size(), b.size());
        for (std::size_t c = 0; c < a.size(); ++c) {
          ASSERT_EQ(a.power[c], b.power[c]);
          ASSERT_EQ(a.lights.direction[c], b.lights.direction[c]);
          ASSERT_EQ(a.lights.rgb[c], b.lights.rgb[c]);
        }
      }
    }
  }
}

TEST(Cluster, IrradianceErrorWithinTheRadiusBound) {
  // Members lie within eps of the seed and so does the cluster direction, so each member moves
  // by at most angle 2 eps (chord 2 sin eps) and, max(0, n.d) being 1-Lipschitz in d, every
  // channel of E(n) changes by at most 2 sin(eps) times the total power.
  const LightSet in = randomHemisphere(1024, 21);
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t q : {16u, 64u, 256u}) {
    const ClusterResult r = clusterLights(in, {q, 1.85, ClusterSearch::Auto});
    ASSERT_LT(r.radius, kHalfPi);
    const glm::dvec3 total = in.totalRgb();
    double worst = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const double z = 2.0 * u(rng) - 1.0;
      const double phi = kTwoPi * u(rng);
      const double s = std::sqrt(1.0 - z * z);
      const glm::dvec3 n(s * std::cos(phi), s * std::sin(phi), z);
      const glm::dvec3 e = irradiance(in, n);
      const glm::dvec3 ec = irradiance(r.lights, n);
      for (int c = 0; c < 3; ++c) {
        const double bound = 2.0 * std::sin(r.radius) * total[c] + 1e-6 * total[c];
        EXPECT_LE(std::abs(ec[c] - e[c]), bound);
        worst = std::max(worst, std::abs(ec[c] - e[c]) / total[c]);
      }
    }
    // The luminance-weighted mean makes the error second order in eps: measured about
    // 0.1 sin^2(eps) of the total (the seed's direction instead gives about 0.17 sin^2(eps));
    // at Q = 16 (eps = 0.67) higher orders take it to about 0.16 sin^2(eps).
    if (q >= 64) {
      EXPECT_LT(worst, 0.14 * std::pow(std::sin(r.radius), 2.0)) << q;
    }
  }
}

TEST(Cluster, OneDirectionGivesOneClusterAtTheDirection) {
  LightSet s;
  const glm::vec3 d = glm::normalize(glm::vec3(0.1f, 0.7f, 0.5f));
  for (int i = 0; i < 100; ++i) s.push(d, glm::vec3(1.0f, 2.0f, 3.0f));
  const ClusterResult r = clusterLights(s, {16, 1.85, ClusterSearch::Auto});
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NEAR(glm::dot(glm::dvec3(r.lights.direction[0]), glm::dvec3(d)), 1.0, 1e-6);
  EXPECT_DOUBLE_EQ(r.power[0].z, 300.0);
}

TEST(Cluster, UniformLightsExceedingTheBudgetStillFit) {
  // 1024 Fibonacci directions with Q = 64: the first pass makes more than Q clusters (no two
  // lights are close), so eps must grow; the count still ends at or below Q.
  const LightSet s = fibonacciSphere(1024);
  const ClusterResult r = clusterLights(s, {64, 1.85, ClusterSearch::Auto});
  EXPECT_LE(r.size(), 64u);
  EXPECT_GT(r.radius, clusterRadius(64, 1.85));  // it did grow
  EXPECT_GT(r.passes, 1);
  EXPECT_LT(r.passes, 10);
  EXPECT_GT(r.size(), 16u);                      // and not to a single blob
}

TEST(Cluster, EvenlySpreadHemisphereFitsInOnePass) {
  // c_f = 1.85 is sized for the hemisphere: lights spread evenly over it (as a relaxed pattern
  // under a uniform sky) already give at most Q clusters, so eps keeps its nominal value.
  LightSet s;
  const LightSet sphere = fibonacciSphere(2048);
  for (std::size_t i = 0; i < sphere.size(); ++i) {
    if (sphere.direction[i].z > 0.0f) s.push(sphere.direction[i], sphere.rgb[i]);
  }
  for (std::size_t q : {16u, 64u, 256u}) {
    const ClusterResult r = clusterLights(s, {q, 1.85, ClusterSearch::Auto});
    EXPECT_LE(r.size(), q);
    EXPECT_EQ(r.passes, 1) << q;
    EXPECT_EQ(r.radius, clusterRadius(q, 1.85));
  }
}

TEST(Cluster, BudgetAtLeastNKeepsSeparatedLightsApart) {
  const LightSet s = fibonacciSphere(32);
  const ClusterResult r = clusterLights(s, {32, 1.85, ClusterSearch::Auto});
  EXPECT_LE(r.size(), 32u);
  const ClusterResult big = clusterLights(s, {100000, 1.85, ClusterSearch::Auto});
  EXPECT_EQ(big.size(), 32u);  // eps tiny: every light its own cluster
  for (std::size_t i = 0; i < 32; ++i) {
    EXPECT_EQ(big.lights.direction[i], s.direction[i]);
    EXPECT_EQ(big.lights.rgb[i], s.rgb[i]);
  }
}

TEST(Cluster, CancellingMeanFallsBackToSeedDirection) {
  LightSet s;
  s.push({0.0f, 0.0f, 1.0f}, glm::vec3(1.0f));
  s.push({0.0f, 0.0f, -1.0f}, glm::vec3(1.0f));
  const ClusterResult r = clusterLights(s, {1, 1.85, ClusterSearch::BruteForce});
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r.lights.direction[0], glm::vec3(0.0f, 0.0f, 1.0f));
  EXPECT_EQ(r.lights.rgb[0], glm::vec3(2.0f));
}

TEST(Cluster, BlackLightsKeepSeedDirectionAndZeroPower) {
  LightSet s = randomHemisphere(50, 8);
  for (glm::vec3& c : s.rgb) c = glm::vec3(0.0f);
  const ClusterResult r = clusterLights(s, {4, 1.85, ClusterSearch::Auto});
  ASSERT_GE(r.size(), 1u);
  for (std::size_t c = 0; c < r.size(); ++c) {
    EXPECT_EQ(r.lights.direction[c], s.direction[r.membersOf(c)[0]]);
    EXPECT_EQ(r.lights.rgb[c], glm::vec3(0.0f));
  }
}

TEST(Cluster, BadDirectionsNeverGiveNaN) {
  LightSet s = randomHemisphere(20, 9);
  s.direction[3] = glm::vec3(0.0f);
  s.direction[7] = glm::vec3(std::nanf(""), 0.0f, 1.0f);
  for (ClusterSearch search : {ClusterSearch::BruteForce, ClusterSearch::KdTree}) {
    const ClusterResult r = clusterLights(s, {5, 1.85, search});
    EXPECT_LE(r.size(), 5u);
    for (const glm::vec3& d : r.lights.direction) {
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(d[k]));
    }
  }
}

TEST(Cluster, EmptyInputGivesEmptyResult) {
  const ClusterResult r = clusterLights(LightSet{}, {});
  EXPECT_EQ(r.size(), 0u);
  EXPECT_TRUE(r.members.empty());
  ASSERT_EQ(r.memberOffsets.size(), 1u);
  EXPECT_EQ(r.memberOffsets[0], 0u);
}

}  // namespace
// mergedExtents: alpha_c = sqrt(2 Sum P_i (alpha_i^2 / 2 + theta_ic^2) / Sum P_i).
TEST(Cluster, MergedExtentOfOneMemberIsItsOwn) {
  LightSet l;
  l.push(glm::vec3(0.0f, 0.0f, 1.0f), glm::vec3(1.0f, 2.0f, 3.0f));
  l.push(glm::vec3(1.0f, 0.0f, 0.0f), glm::vec3(0.5f));
  ClusterOptions o;
  o.budget = 64;  // eps 0.33 rad: the two lights, 90 degrees apart, stay apart
  const ClusterResult c = clusterLights(l, o);
  ASSERT_EQ(c.size(), 2u);
  const std::vector<float> extents = {0.05f, 0.3f};
  const std::vector<float> merged = mergedExtents(l, extents, c);
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_NEAR(merged[0], 0.05f, 1e-6f);
  EXPECT_NEAR(merged[1], 0.3f, 1e-6f);
  // No extents: point lights stay points.
  for (const float e : mergedExtents(l, {}, c)) EXPECT_EQ(e, 0.0f);
}

TEST(Cluster, MergedExtentOfTwoLightsIsTheirSecondMoment) {
  for (const double theta : {0.01, 0.1, 0.3}) {
    const glm::vec3 a(sphericalToDirection(0.4, 0.6 - theta));
    const glm::vec3 b(sphericalToDirection(0.4, 0.6 + theta));  // 2 theta apart
    ClusterOptions o;
    o.budget = 1;
    // Equal power, point lights: the cluster points half way, each member theta from it, so
    // alpha = sqrt(2 theta^2) = theta sqrt 2.
    LightSet equal;
    equal.push(a, glm::vec3(1.0f));
    equal.push(b, glm::vec3(1.0f));
    const ClusterResult ce = clusterLights(equal, o);
    ASSERT_EQ(ce.size(), 1u);
    EXPECT_NEAR(mergedExtents(equal, {}, ce)[0], theta * std::sqrt(2.0), 1e-5 * theta) << theta;
    // Power 3 : 1 and extents 0.02, 0.04: the cluster's direction is the luminance-weighted
    // mean 3a + b, t1 = atan2(sin 2theta, 3 + cos 2theta) from a, t2 = 2 theta - t1 from b.
    LightSet unequal;
    unequal.push(a, glm::vec3(3.0f));
    unequal.push(b, glm::vec3(1.0f));
    const ClusterResult cu = clusterLights(unequal, o);
    ASSERT_EQ(cu.size(), 1u);
    const double t1 = std::atan2(std::sin(2 * theta), 3.0 + std::cos(2 * theta));
    const double t2 = 2 * theta - t1;
    const double a1 = 0.02, a2 = 0.04;
    const double expect =
        std::sqrt(2.0 * (3.0 * (a1 * a1 / 2 + t1 * t1) + 1.0 * (a2 * a2 / 2 + t2 * t2)) / 4.0);
    const std::vector<float> ext = {static_cast<float>(a1), static_cast<float>(a2)};
    EXPECT_NEAR(mergedExtents(unequal, ext, cu)[0], expect, 1e-4 * expect) << theta;
  }
}

TEST(Cluster, MergedExtentsNeverNaN) {
  LightSet l;
  l.push(glm::vec3(0.0f, 0.0f, 1.0f), glm::vec3(0.0f));
  l.push(glm::vec3(NAN, 0.0f, 1.0f), glm::vec3(0.0f));
  l.push(glm::vec3(0.0f, 1.0f, 0.0f), glm::vec3(0.0f));
  ClusterOptions o;
  o.budget = 1;
  const ClusterResult c = clusterLights(l, o);
  const std::vector<float> ext = {NAN, -1.0f, INFINITY};
  for (const float e : mergedExtents(l, ext, c)) {
    EXPECT_TRUE(std::isfinite(e));
    EXPECT_GE(e, 0.0f);
  }
  // A black cluster weights its members equally: +z twice and +y, about +z.
  EXPECT_GT(mergedExtents(l, {}, c)[0], 0.0f);
}

}  // namespace ls
