// Round trips and Jacobians of the mappings (common/core/src/mapping.cpp).
#include "ls/core/mapping.h"

#include <cmath>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

namespace ls {
namespace {

std::vector<glm::dvec2> testPoints() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec2> pts;
  for (int i = 0; i < 2000; ++i) pts.push_back({U(rng), U(rng)});
  // Near the centre (pole), the edges (horizon), the diagonals and the seam (alpha = 0).
  for (double e : {1e-9, 1e-6, 1e-3}) {
    pts.push_back({0.5 + e, 0.5});
    pts.push_back({0.5, 0.5 - e});
    pts.push_back({1.0 - e, 0.5});
    pts.push_back({1.0 - e, 0.5 + e});
    pts.push_back({1.0 - e, 0.5 - e});
    pts.push_back({e, e});
    pts.push_back({0.5 + 0.3, 0.5 + 0.3 - e});
  }
  return pts;
}

TEST(Mapping, ConcentricRoundTrip) {
  for (const glm::dvec2& u : testPoints()) {
    const DiscPolar d = squareToConcentricDisc(u);
    EXPECT_LE(d.r, 1.0);
    EXPECT_GE(d.alpha, 0.0);
    EXPECT_LT(d.alpha, kTwoPi);
    const glm::dvec2 back = concentricDiscToSquare(d);
    EXPECT_NEAR(back.x, u.x, 1e-12) << u.x << " " << u.y;
    EXPECT_NEAR(back.y, u.y, 1e-12) << u.x << " " << u.y;
  }
}

// |det J| by central finite differences against the stated constant.
TEST(Mapping, ConcentricJacobianIsPi) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.05, 0.95);
  const double h = 1e-6;
  for (int k = 0; k < 500; ++k) {
    const glm::dvec2 u{U(rng), U(rng)};
    if (std::abs(std::abs(u.x - 0.5) - std::abs(u.y - 0.5)) < 1e-3) continue;  // on a diagonal
    const glm::dvec2 dx = (squareToConcentricDiscXY(u + glm::dvec2(h, 0)) -
                           squareToConcentricDiscXY(u - glm::dvec2(h, 0))) / (2 * h);
    const glm::dvec2 dy = (squareToConcentricDiscXY(u + glm::dvec2(0, h)) -
                           squareToConcentricDiscXY(u - glm::dvec2(0, h))) / (2 * h);
    EXPECT_NEAR(std::abs(dx.x * dy.y - dx.y * dy.x), kConcentricJacobian, 1e-5);
  }
}

TEST(Mapping, DiscHemisphereRoundTripAndJacobian) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const DiscPolar d{std::sqrt(U(rng)), kTwoPi * U(rng)};
    const glm::dvec3 w = discToHemisphere(d);
    EXPECT_NEAR(glm::length(w), 1.0, 1e-12);
    EXPECT_GE(w.z, 0.0);
    EXPECT_NEAR(w.z, 1.0 - d.r * d.r, 1e-12);
    const DiscPolar back = hemisphereToDisc(w);
    EXPECT_NEAR(back.r, d.r, 1e-9);
    if (d.r > 1e-6) {
      const double da = std::remainder(back.alpha - d.alpha, kTwoPi);
      EXPECT_NEAR(da, 0.0, 1e-9);
    }
  }
  // Solid angle of an annulus between radii r0 < r1: 2pi (r1^2 - r0^2) = 2 * disc area.
  const double r0 = 0.3, r1 = 0.7;
  const double z0 = discToHemisphere({r0, 0}).z, z1 = discToHemisphere({r1, 0}).z;
  EXPECT_NEAR(kTwoPi * (z0 - z1), kDiscToHemisphereJacobian * kPi * (r1 * r1 - r0 * r0), 1e-12);
}

TEST(Mapping, HemisphereToDiscAccurateNearZenith) {
  const double t = 1e-7;
  const glm::dvec3 w{std::sin(t), 0.0, std::cos(t)};
  // r^2 = 1 - cos t ~ t^2 / 2
  EXPECT_NEAR(hemisphereToDisc(w).r, t / std::sqrt(2.0), 1e-15);
}

TEST(Mapping, UniformHemisphereRoundTrip) {
  for (const glm::dvec2& u : testPoints()) {
    const glm::dvec3 w = squareToUniformHemisphere(u);
    const glm::dvec2 back = uniformHemisphereToSquare(w);
    EXPECT_NEAR(back.x, u.x, 1e-5);
    EXPECT_NEAR(back.y, u.y, 1e-5);
  }
}

TEST(Mapping, EquirectRoundTripAndConvention) {
  const int W = 512, H = 256;
  // Pixel (0,0)'s centre is near the zenith at small phi; row H/2 is the horizon.
  const glm::dvec3 top = equirectToDirection({0.5, 0.5}, W, H);
  EXPECT_GT(top.z, 0.99);
  const glm::dvec3 east = equirectToDirection({0.0, H / 2.0}, W, H);
  EXPECT_NEAR(east.x, 1.0, 1e-12);
  const glm::dvec3 north = equirectToDirection({W / 4.0, H / 2.0}, W, H);
  EXPECT_NEAR(north.y, 1.0, 1e-12);  // phi grows from +x towards +y
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> X(0.0, W), Y(0.001, H - 0.001);
  for (int k = 0; k < 2000; ++k) {
    const glm::dvec2 p{X(rng), Y(rng)};
    const glm::dvec2 back = directionToEquirect(equirectToDirection(p, W, H), W, H);
    EXPECT_NEAR(std::remainder(back.x - p.x, W), 0.0, 1e-8);
    EXPECT_NEAR(back.y, p.y, 1e-8);
  }
  // Jacobian integrates to 4pi over the map.
  double sum = 0.0;
  for (int v = 0; v < H; ++v) sum += W * equirectJacobian({0.5, v + 0.5}, W, H);
  EXPECT_NEAR(sum, 4.0 * kPi, 1e-3);
}

TEST(Mapping, PolarRoundTripAndCells) {
  const int W = 360, H = 90;
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> X(0.0, W), Y(0.001, H);
  for (int k = 0; k < 2000; ++k) {
    const glm::dvec2 p{X(rng), Y(rng)};
    const glm::dvec3 w = polarToDirection(p, W, H);
    EXPECT_GE(w.z, -1e-15);
    const glm::dvec2 back = directionToPolar(w, W, H);
    EXPECT_NEAR(std::remainder(back.x - p.x, W), 0.0, 1e-8);
    EXPECT_NEAR(back.y, p.y, 1e-8);
    const Cell c = directionToPolarCell(polarToDirection({std::floor(p.x) + 0.5,
                                                          std::floor(p.y) + 0.5}, W, H), W, H);
    EXPECT_EQ(c.j, static_cast<int>(p.x));
    EXPECT_EQ(c.i, static_cast<int>(p.y));
  }
  // Jacobian integrates (midpoint rule, fine rows) to 2pi over the hemisphere.
  double sum = 0.0;
  const int fine = 9000;
  for (int v = 0; v < fine; ++v) sum += W * polarJacobian({0.5, (v + 0.5) * H / fine}, W, H) * H / fine;
  EXPECT_NEAR(sum, kTwoPi, 1e-6);
  // Below the horizon clamps to the last row; the seam phi -> 2pi maps to column 0.
  EXPECT_EQ(directionToPolarCell({1.0, 0.0, -0.5}, W, H).i, H - 1);
  EXPECT_EQ(directionToPolarCell({1.0, -1e-12, 0.1}, W, H).j, W - 1);
  EXPECT_EQ(directionToPolarCell({1.0, 0.0, 0.1}, W, H).j, 0);
}

TEST(Mapping, SphericalRoundTrip) {
  for (double theta : {0.0, 1e-9, 0.3, kHalfPi, 2.0, kPi}) {
    for (double phi : {0.0, 1.0, kPi, 6.0}) {
      const Spherical s = directionToSpherical(sphericalToDirection(phi, theta));
      EXPECT_NEAR(s.theta, theta, 1e-12);
      if (theta > 1e-6 && theta < kPi - 1e-6) {
        EXPECT_NEAR(s.phi, phi, 1e-9);
      }
    }
  }
}

}  // namespace
}  // namespace ls
