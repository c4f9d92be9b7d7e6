// Reference quadrature and error metrics (common/core/src/reference.cpp): closed forms, brute
// force quadrature, resampling invariance, shadows, and the metrics' properties.
#include "ls/core/reference.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"
#include "ls/core/median_cut.h"

namespace ls {
namespace {

PolarMap uniformMap(int w, int h, float value) {
  PolarMap map(w, h);
  std::fill(map.rgb.begin(), map.rgb.end(), value);
  return map;
}

PolarMap randomMap(int w, int h, unsigned seed) {
  PolarMap map(w, h);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (float& v : map.rgb) v = static_cast<float>(U(rng));
  return map;
}

// The same piecewise-constant radiance on a k times finer grid.
PolarMap replicate(const PolarMap& map, int k) {
  PolarMap out(map.width * k, map.height * k);
  for (int i = 0; i < out.height; ++i) {
    for (int j = 0; j < out.width; ++j) std::copy_n(map.cell(j / k, i / k), 3, out.cell(j, i));
  }
  return out;
}

double theta(int i, int h) { return kHalfPi * i / h; }

// Brute force: midpoint rule with s x s samples per cell of L max(0, n.w) sin(t) dt dphi.
glm::dvec3 bruteIrradiance(const PolarMap& map, const glm::dvec3& n, int s) {
  glm::dvec3 e(0.0);
  const double dp = kTwoPi / map.width / s, dt = kHalfPi / map.height / s;
  for (int i = 0; i < map.height; ++i) {
    for (int j = 0; j < map.width; ++j) {
      double w = 0.0;
      for (int a = 0; a < s; ++a) {
        const double t = (i * s + a + 0.5) * dt;
        for (int b = 0; b < s; ++b) {
          const glm::dvec3 d = sphericalToDirection((j * s + b + 0.5) * dp, t);
          w += std::max(0.0, glm::dot(n, d)) * std::sin(t);
        }
      }
      const float* c = map.cell(j, i);
      e += w * dp * dt * glm::dvec3(c[0], c[1], c[2]);
    }
  }
  return e;
}

// Integral of w dw over cell (j, i) by a fine midpoint rule (independent of the library).
glm::dvec3 cellMoment(int j, int i, int w, int h, int s = 400) {
  const double p0 = kTwoPi * j / w, t0 = theta(i, h);
  const double dp = kTwoPi / w / s, dt = kHalfPi / h / s;
  glm::dvec3 v(0.0);
  for (int a = 0; a < s; ++a) {
    const double t = t0 + (a + 0.5) * dt;
    for (int b = 0; b < s; ++b) v += sphericalToDirection(p0 + (b + 0.5) * dp, t) * std::sin(t);
  }
  return v * dp * dt;
}

std::vector<glm::dvec3> testNormals() {
  std::vector<glm::dvec3> ns = referenceNormals(64);
  const double r = std::sqrt(0.5);
  for (const glm::dvec3& n :
       {glm::dvec3(0, 0, 1), glm::dvec3(0, 0, -1), glm::dvec3(1, 0, 0), glm::dvec3(-1, 0, 0),
        glm::dvec3(0, 1, 0), glm::dvec3(r, r, 0), glm::dvec3(1, -1e-9, 0), glm::dvec3(r, 0, r),
        glm::dvec3(1e-12, 0, 1), glm::dvec3(0.3, -0.2, -0.93)}) {
    ns.push_back(glm::normalize(n));
  }
  return ns;
}

// E(n) of a uniform upper hemisphere: L pi (1 + cos alpha)/2, alpha the normal's zenith angle.
TEST(IrradianceReference, UniformHemisphereClosedForm) {
  for (const auto& [w, h] : {std::pair{360, 90}, std::pair{37, 11}, std::pair{3, 2}, std::pair{1, 4}}) {
    const IrradianceReference ref(uniformMap(w, h, 1.5f));
    for (const glm::dvec3& n : testNormals()) {
      const glm::dvec3 e = ref.irradiance(n);
      const double expected = 1.5 * kPi * (1.0 + n.z) / 2.0;
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(e[c], expected, 1e-6 * 1.5 * kPi) << w << "x" << h << " n " << n.x << " "
                                                       << n.y << " " << n.z;
      }
    }
  }
}

// Energy: E(+z) is the sum of L times the cell's integral of cos(theta) dw.
TEST(IrradianceReference, ZenithNormalIsCosineWeightedTotal) {
  const PolarMap map = randomMap(360, 90, 3);
  glm::dvec3 expected(0.0);
  for (int i = 0; i < 90; ++i) {
    const double t0 = theta(i, 90), t1 = theta(i + 1, 90);
    const double z = kTwoPi / 360 * 0.5 * (std::sin(t1) * std::sin(t1) - std::sin(t0) * std::sin(t0));
    for (int j = 0; j < 360; ++j) {
      const float* c = map.cell(j, i);
      expected += z * glm::dvec3(c[0], c[1], c[2]);
    }
  }
  const glm::dvec3 e = IrradianceReference(map).irradiance({0, 0, 1});
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[c], expected[c], 1e-10 * expected[c]);
}

// One hot cell: fully lit, E = L n . V_cell; fully behind, 0; crossed, brute force agrees.
TEST(IrradianceReference, HotCell) {
  const int w = 360, h = 90;
  for (const auto& [j, i] : {std::pair{0, 0}, std::pair{359, 40}, std::pair{100, 89}}) {
    PolarMap map(w, h);
    map.cell(j, i)[0] = 1e6f;
    map.cell(j, i)[1] = 2.0f;
    const IrradianceReference ref(map);
    const glm::dvec3 v = cellMoment(j, i, w, h);
    const glm::dvec3 centre = polarToDirection({j + 0.5, i + 0.5}, w, h);
    // Fully lit: the cell centre direction and a normal tilted 45 degrees from it.
    const glm::dvec3 side = glm::normalize(glm::cross(centre, glm::dvec3(0.3, 0.4, 0.5)));
    for (const glm::dvec3& n : {centre, glm::normalize(centre + side), glm::dvec3(0, 0, 1)}) {
      const glm::dvec3 e = ref.irradiance(n);
      const double exact = glm::dot(n, v);
      if (exact < 1e-3 * glm::length(v)) continue;  // the zenith normal at the horizon cell
      EXPECT_NEAR(e.x, 1e6 * exact, 1e-6 * 1e6 * exact);
      EXPECT_NEAR(e.y, 2.0 * exact, 1e-6 * 2.0 * exact);
      EXPECT_EQ(e.z, 0.0);
    }
    EXPECT_EQ(ref.irradiance(-centre).x, 0.0);
    // Crossed by the terminator: a normal perpendicular to the cell centre, slightly tilted.
    for (double tilt : {0.0, 0.003, -0.004}) {
      const glm::dvec3 n = glm::normalize(side + tilt * centre);
      const double e = ref.irradiance(n).x;
      // Fine midpoint rule on the cell alone.
      const int s = 1000;
      const double p0 = kTwoPi * j / w, t0 = theta(i, h);
      const double dp = kTwoPi / w / s, dt = kHalfPi / h / s;
      double brute = 0.0;
      for (int a = 0; a < s; ++a) {
        const double t = t0 + (a + 0.5) * dt;
        for (int b = 0; b < s; ++b) {
          brute += std::max(0.0, glm::dot(n, sphericalToDirection(p0 + (b + 0.5) * dp, t))) *
                   std::sin(t);
        }
      }
      brute *= 1e6 * dp * dt;
      EXPECT_NEAR(e, brute, 1e-4 * std::max(brute, 1e6 * glm::length(v) * 1e-3));
      EXPECT_GE(e, 0.0);
    }
  }
}

// A random map against brute-force midpoint quadrature (8 x 8 samples per cell).
TEST(IrradianceReference, RandomMapAgreesWithBruteForce) {
  const PolarMap coarse = randomMap(36, 9, 5);
  const IrradianceReference refCoarse(coarse);
  for (const glm::dvec3& n : testNormals()) {
    const glm::dvec3 brute = bruteIrradiance(coarse, n, 24);
    const glm::dvec3 e = refCoarse.irradiance(n);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[c], brute[c], 1e-4 * std::max(brute[c], 0.05));
  }
  const PolarMap map = randomMap(360, 90, 6);
  const IrradianceReference ref(map);
  const std::vector<glm::dvec3> ns = referenceNormals(6);
  for (const glm::dvec3& n : ns) {
    const glm::dvec3 brute = bruteIrradiance(map, n, 4);
    const glm::dvec3 e = ref.irradiance(n);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[c], brute[c], 1e-4 * std::max(brute[c], 0.05));
  }
}

// The same radiance on a finer grid gives the same exact irradiance (two decompositions agree).
TEST(IrradianceReference, ResamplingInvariant) {
  const PolarMap map = randomMap(24, 6, 7);
  const IrradianceReference a(map), b(replicate(map, 5));
  for (const glm::dvec3& n : testNormals()) {
    const glm::dvec3 ea = a.irradiance(n), eb = b.irradiance(n);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(ea[c], eb[c], 1e-9 * std::max(1.0, ea[c]));
  }
}

TEST(IrradianceReference, BlackExtremeAndDegenerate) {
  const IrradianceReference black(PolarMap(360, 90));
  for (const glm::dvec3& n : testNormals()) EXPECT_EQ(black.irradiance(n), glm::dvec3(0.0));
  PolarMap map = uniformMap(360, 90, 1e-8f);
  std::fill_n(map.cell(123, 45), 3, 1e8f);
  map.cell(7, 7)[1] = std::nanf("");
  map.cell(8, 7)[2] = -INFINITY;
  const IrradianceReference ref(map);
  for (const glm::dvec3& n : testNormals()) {
    const glm::dvec3 e = ref.irradiance(n);
    for (int c = 0; c < 3; ++c) {
      EXPECT_TRUE(std::isfinite(e[c]));
      EXPECT_GE(e[c], 0.0);
    }
  }
  EXPECT_EQ(ref.irradiance(glm::dvec3(0.0)), glm::dvec3(0.0));
  // Scale of the normal does not matter.
  const glm::dvec3 a = ref.irradiance({0.2, 0.3, 0.4}), b = ref.irradiance({2, 3, 4});
  EXPECT_NEAR(a.x, b.x, 1e-12 * a.x);
}

// --- Shadows ---------------------------------------------------------------------------------

TEST(ShadowScene, PointsAreCellCentresOnThePlane) {
  const ShadowScene scene;
  const std::vector<glm::dvec3> pts = scene.points();
  ASSERT_EQ(pts.size(), 576u);
  EXPECT_DOUBLE_EQ(pts.front().x, -4.0 + 4.0 / 24.0);
  EXPECT_DOUBLE_EQ(pts.back().y, 4.0 - 4.0 / 24.0);
  glm::dvec3 mean(0.0);
  for (const glm::dvec3& p : pts) {
    EXPECT_EQ(p.z, 0.0);
    EXPECT_LE(std::abs(p.x), 4.0);
    mean += p;
  }
  EXPECT_NEAR(glm::length(mean), 0.0, 1e-9);
}

TEST(ShadowReference, VanishingSphereIsPlainIrradiance) {
  const PolarMap map = randomMap(360, 90, 8);
  const glm::dvec3 e = IrradianceReference(map).irradiance({0, 0, 1});
  for (double r : {0.0, 1e-7}) {
    ShadowScene scene;
    scene.sphereRadius = r;
    scene.gridSize = 4;
    for (const glm::dvec3& s : shadowReference(map, scene)) {
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(s[c], e[c], 1e-6 * e[c]);
    }
  }
}

// A single bright cell: points whose cone holds the whole cell get ~0, points whose cone misses
// it get the full L * integral of cos(theta) dw, and the rest lie in between.
TEST(ShadowReference, SingleBrightCell) {
  const int w = 360, h = 90, j = 40, i = 30;
  PolarMap map(w, h);
  std::fill_n(map.cell(j, i), 3, 1e5f);
  const double t0 = theta(i, h), t1 = theta(i + 1, h);
  const double full = 1e5 * kTwoPi / w * 0.5 * (std::sin(t1) * std::sin(t1) - std::sin(t0) * std::sin(t0));
  ShadowScene scene;
  const std::vector<glm::dvec3> pts = scene.points();
  const std::vector<glm::dvec3> e = shadowReference(map, scene);
  int inside = 0, outside = 0;
  for (std::size_t p = 0; p < pts.size(); ++p) {
    const glm::dvec3 toC = scene.sphereCentre - pts[p];
    const double half = std::asin(scene.sphereRadius / glm::length(toC));
    const glm::dvec3 axis = glm::normalize(toC);
    double minAngle = 10.0, maxAngle = 0.0;
    for (int a = 0; a <= 20; ++a) {
      for (int b = 0; b <= 20; ++b) {
        const glm::dvec3 d = polarToDirection({j + a / 20.0, i + b / 20.0}, w, h);
        const double ang = std::acos(std::clamp(glm::dot(d, axis), -1.0, 1.0));
        minAngle = std::min(minAngle, ang);
        maxAngle = std::max(maxAngle, ang);
      }
    }
    EXPECT_GE(e[p].x, 0.0);
    EXPECT_LE(e[p].x, full * (1.0 + 1e-9));
    if (maxAngle < half - 0.01) {
      ++inside;
      EXPECT_LE(e[p].x, 1e-9 * full);
    } else if (minAngle > half + 0.01) {
      ++outside;
      EXPECT_NEAR(e[p].x, full, 1e-9 * full);
    }
  }
  EXPECT_GT(inside, 3);  // the test really sees both cases
  EXPECT_GT(outside, 100);
}

// Against brute force: midpoint rule, 100 x 100 samples per cell of a coarse map, visibility by
// the cone test. The rule's own error (the visibility edge) is about 3e-4 of the value at this
// sampling; one misclassified 10 x 10 degree cell would be about 1e-2.
TEST(ShadowReference, AgreesWithBruteForce) {
  const PolarMap map = randomMap(36, 9, 12);
  ShadowScene scene;
  scene.gridSize = 5;
  const std::vector<glm::dvec3> pts = scene.points();
  const std::vector<glm::dvec3> e = shadowReference(map, scene);
  const int s = 100;
  const double dp = kTwoPi / (map.width * s), dt = kHalfPi / (map.height * s);
  for (std::size_t p : {0u, 7u, 12u, 18u}) {
    const glm::dvec3 toC = scene.sphereCentre - pts[p];
    const double dist = glm::length(toC), cosHalf = std::sqrt(1.0 - 1.0 / (dist * dist));
    const glm::dvec3 axis = toC / dist;
    glm::dvec3 brute(0.0);
    for (int i = 0; i < map.height * s; ++i) {
      const double t = (i + 0.5) * dt;
      for (int j = 0; j < map.width * s; ++j) {
        const glm::dvec3 d = sphericalToDirection((j + 0.5) * dp, t);
        if (glm::dot(d, axis) > cosHalf) continue;
        const float* c = map.cell(j / s, i / s);
        brute += d.z * std::sin(t) * glm::dvec3(c[0], c[1], c[2]);
      }
    }
    brute *= dp * dt;
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(e[p][c], brute[c], 1e-3 * brute[c]) << p;
  }
}

// Ray-traced lights one per cell (rgb = L dw at the cell centre) converge to the reference as
// the same radiance is resampled finer; the reference itself does not change.
TEST(ShadowReference, DenseLightsConverge) {
  const PolarMap map = randomMap(36, 9, 9);
  ShadowScene scene;
  scene.gridSize = 12;
  const std::vector<glm::dvec3> exact = shadowReference(map, scene);
  double previous = 1e300;
  for (int k : {1, 2, 4, 8}) {
    const PolarMap fine = replicate(map, k);
    const std::vector<glm::dvec3> again = shadowReference(fine, scene);
    for (std::size_t p = 0; p < exact.size(); ++p) {
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(again[p][c], exact[p][c], 1e-8 * exact[p][c]);
    }
    LightSet lights;
    for (int i = 0; i < fine.height; ++i) {
      const double omega = kTwoPi / fine.width * (std::cos(theta(i, fine.height)) -
                                                  std::cos(theta(i + 1, fine.height)));
      for (int j = 0; j < fine.width; ++j) {
        const float* c = fine.cell(j, i);
        lights.push(glm::vec3(polarToDirection({j + 0.5, i + 0.5}, fine.width, fine.height)),
                    glm::vec3(glm::dvec3(c[0], c[1], c[2]) * omega));
      }
    }
    const double err = relativeRmse(shadowEstimate(lights, scene), exact);
    EXPECT_LT(err, 0.7 * previous) << "k = " << k;
    previous = err;
  }
  EXPECT_LT(previous, 5e-3);
}

// Median cut with more lights is closer to the shadow reference.
TEST(ShadowReference, MedianCutImprovesWithCount) {
  const PolarMap map = randomMap(360, 90, 10);
  ShadowScene scene;
  scene.gridSize = 8;
  const std::vector<glm::dvec3> exact = shadowReference(map, scene);
  const MedianCut mc(map);
  const double e4 = relativeRmse(shadowEstimate(mc.cut(4), scene), exact);
  const double e1024 = relativeRmse(shadowEstimate(mc.cut(1024), scene), exact);
  EXPECT_LT(e1024, 0.5 * e4);
  EXPECT_LT(e1024, 0.02);
}

TEST(ShadowEstimate, RayTestAgainstTheSphere) {
  ShadowScene scene;
  scene.gridSize = 2;  // points (+-2, +-2, 0)
  LightSet lights;
  lights.push({0, 0, 1}, {1, 1, 1});                     // straight up: misses from (2, 2)
  const glm::dvec3 toSphere = glm::normalize(glm::dvec3(-2, -2, 1.5));
  lights.push(glm::vec3(toSphere), {2, 0, 0});           // from (2, 2) hits the sphere
  lights.push({1, 0, 0}, {5, 5, 5});                     // horizon: contributes nothing
  const std::vector<glm::dvec3> e = shadowEstimate(lights, scene);
  ASSERT_EQ(e.size(), 4u);
  EXPECT_NEAR(e[3].x, 1.0, 1e-12);  // (2, 2): only the zenith light
  EXPECT_NEAR(e[3].y, 1.0, 1e-12);
  // (-2, -2): the second light points away from the sphere and is seen.
  EXPECT_NEAR(e[0].x, 1.0 + 2.0 * toSphere.z, 1e-6);
}

// --- Metrics ---------------------------------------------------------------------------------

TEST(ReferenceNormals, UnitAndBalanced) {
  for (std::size_t n : {1u, 2u, 17u, 256u}) {
    const std::vector<glm::dvec3> ns = referenceNormals(n);
    ASSERT_EQ(ns.size(), n);
    glm::dvec3 mean(0.0);
    for (const glm::dvec3& v : ns) {
      EXPECT_NEAR(glm::length(v), 1.0, 1e-12);
      mean += v;
    }
    if (n >= 17) {
      EXPECT_LT(glm::length(mean) / static_cast<double>(n), 0.02);
    }
  }
  EXPECT_TRUE(referenceNormals(0).empty());
  // Nearest-neighbour spacing of 256 points is near-uniform.
  const std::vector<glm::dvec3> ns = referenceNormals(256);
  double lo = 10.0, hi = 0.0;
  for (std::size_t a = 0; a < ns.size(); ++a) {
    double best = 10.0;
    for (std::size_t b = 0; b < ns.size(); ++b) {
      if (a != b) best = std::min(best, std::acos(std::clamp(glm::dot(ns[a], ns[b]), -1.0, 1.0)));
    }
    lo = std::min(lo, best);
    hi = std::max(hi, best);
  }
  EXPECT_GT(lo, 0.5 * hi);
}

TEST(RelativeRmse, Properties) {
  std::vector<glm::dvec3> ref, est;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0.1, 2.0);
  for (int k = 0; k < 100; ++k) {
    ref.push_back({U(rng), U(rng), U(rng)});
    est.push_back(ref.back() * U(rng));
  }
  EXPECT_EQ(relativeRmse(ref, ref), 0.0);
  const double e = relativeRmse(est, ref);
  EXPECT_GT(e, 0.0);
  // Scale invariance.
  std::vector<glm::dvec3> ref2 = ref, est2 = est;
  for (auto& v : ref2) v *= 1e7;
  for (auto& v : est2) v *= 1e7;
  EXPECT_NEAR(relativeRmse(est2, ref2), e, 1e-12 * e);
  // A known value: 10% too bright everywhere on a constant reference.
  const std::vector<glm::dvec3> one(10, glm::dvec3(1.0)), more(10, glm::dvec3(1.1));
  EXPECT_NEAR(relativeRmse(more, one), 0.1, 1e-12);
  // Zero references: 0 when both are zero, else the absolute RMSE.
  const std::vector<glm::dvec3> zero(10, glm::dvec3(0.0));
  EXPECT_EQ(relativeRmse(zero, zero), 0.0);
  EXPECT_NEAR(relativeRmse(one, zero), 1.0, 1e-12);
  EXPECT_EQ(relativeRmse({}, {}), 0.0);
}

TEST(DiffuseError, DenseLightsBeatFewLights) {
  const PolarMap map = randomMap(72, 18, 11);
  const IrradianceReference ref(map);
  const std::vector<glm::dvec3> normals = referenceNormals(256);
  LightSet dense;
  for (int i = 0; i < map.height; ++i) {
    const double omega =
        kTwoPi / map.width * (std::cos(theta(i, map.height)) - std::cos(theta(i + 1, map.height)));
    for (int j = 0; j < map.width; ++j) {
      const float* c = map.cell(j, i);
      dense.push(glm::vec3(polarToDirection({j + 0.5, i + 0.5}, map.width, map.height)),
                 glm::vec3(glm::dvec3(c[0], c[1], c[2]) * omega));
    }
  }
  const double eDense = diffuseError(dense, ref, normals);
  const double eFew = diffuseError(MedianCut(map).cut(8), ref, normals);
  EXPECT_LT(eDense, 2e-3);
  EXPECT_LT(eDense, 0.2 * eFew);
  EXPECT_GT(eFew, 0.0);
}

}  // namespace
}  // namespace ls
