#include "ls/core/mapping.h"

#include <algorithm>
#include <cmath>

namespace ls {
namespace {

constexpr double kQuarterPi = 0.25 * kPi;

double wrapPhi(double phi) {
  phi = std::fmod(phi, kTwoPi);
  if (phi < 0.0) phi += kTwoPi;
  return phi >= kTwoPi ? 0.0 : phi;
}

}  // namespace

glm::dvec3 sphericalToDirection(double phi, double theta) {
  const double st = std::sin(theta);
  return {st * std::cos(phi), st * std::sin(phi), std::cos(theta)};
}

Spherical directionToSpherical(const glm::dvec3& w) {
  const double len = std::sqrt(w.x * w.x + w.y * w.y + w.z * w.z);
  const double z = std::clamp(w.z / len, -1.0, 1.0);
  // atan2 of the horizontal length keeps theta accurate near the poles.
  const double theta = std::atan2(std::hypot(w.x, w.y), z * len);
  return {wrapPhi(std::atan2(w.y, w.x)), theta};
}

// Shirley-Chiu: the square [-1,1]^2 is cut into four triangles by its diagonals; in each, the
// distance to the centre along the dominant axis is the radius and the other coordinate, divided
// by it, is linear in the angle.
DiscPolar squareToConcentricDisc(const glm::dvec2& u) {
  const double a = 2.0 * u.x - 1.0;
  const double b = 2.0 * u.y - 1.0;
  if (a == 0.0 && b == 0.0) return {0.0, 0.0};
  double r, alpha;
  if (std::abs(a) >= std::abs(b)) {
    r = std::abs(a);
    alpha = kQuarterPi * (b / a);  // in [-pi/4, pi/4]
    if (a < 0.0) alpha += kPi;
  } else {
    r = std::abs(b);
    alpha = kHalfPi - kQuarterPi * (a / b);  // in [pi/4, 3pi/4]
    if (b < 0.0) alpha += kPi;
  }
  if (alpha < 0.0) alpha += kTwoPi;
  if (alpha >= kTwoPi) alpha -= kTwoPi;
  return {r, alpha};
}

glm::dvec2 squareToConcentricDiscXY(const glm::dvec2& u) {
  const DiscPolar d = squareToConcentricDisc(u);
  return {d.r * std::cos(d.alpha), d.r * std::sin(d.alpha)};
}

glm::dvec2 concentricDiscToSquare(const DiscPolar& d) {
  if (d.r <= 0.0) return {0.5, 0.5};
  // Octant of alpha decides the triangle; the angle within it is linear in the minor coordinate.
  double alpha = wrapPhi(d.alpha);
  double a, b;
  if (alpha < kQuarterPi || alpha >= 7.0 * kQuarterPi) {  // right triangle, a = r
    if (alpha >= 7.0 * kQuarterPi) alpha -= kTwoPi;
    a = d.r;
    b = d.r * alpha / kQuarterPi;
  } else if (alpha < 3.0 * kQuarterPi) {  // top, b = r
    b = d.r;
    a = -d.r * (alpha - kHalfPi) / kQuarterPi;
  } else if (alpha < 5.0 * kQuarterPi) {  // left, a = -r
    a = -d.r;
    b = -d.r * (alpha - kPi) / kQuarterPi;
  } else {  // bottom, b = -r
    b = -d.r;
    a = d.r * (alpha - 3.0 * kHalfPi) / kQuarterPi;
  }
  return {std::clamp(0.5 * (a + 1.0), 0.0, 1.0), std::clamp(0.5 * (b + 1.0), 0.0, 1.0)};
}

glm::dvec3 discToHemisphere(const DiscPolar& d) {
  const double s = d.r * d.r;             // s = r^2 = 1 - cos theta
  const double z = 1.0 - s;
  const double sinTheta = d.r * std::sqrt(std::max(0.0, 2.0 - s));  // sqrt(1 - z^2)
  return {sinTheta * std::cos(d.alpha), sinTheta * std::sin(d.alpha), z};
}

DiscPolar hemisphereToDisc(const glm::dvec3& w) {
  const double len = std::sqrt(w.x * w.x + w.y * w.y + w.z * w.z);
  const double z = std::clamp(w.z / len, 0.0, 1.0);
  // r^2 = 1 - z; for z near 1 use (x^2+y^2)/(1+z) to avoid cancellation.
  const double rho2 = (w.x * w.x + w.y * w.y) / (len * len);
  const double s = z > 0.5 ? rho2 / (1.0 + z) : 1.0 - z;
  return {std::sqrt(std::clamp(s, 0.0, 1.0)), wrapPhi(std::atan2(w.y, w.x))};
}

glm::dvec3 squareToUniformHemisphere(const glm::dvec2& u) {
  return discToHemisphere(squareToConcentricDisc(u));
}

glm::dvec2 uniformHemisphereToSquare(const glm::dvec3& w) {
  return concentricDiscToSquare(hemisphereToDisc(w));
}

glm::dvec3 equirectToDirection(const glm::dvec2& xy, int width, int height) {
  return sphericalToDirection(kTwoPi * xy.x / width, kPi * xy.y / height);
}

glm::dvec2 directionToEquirect(const glm::dvec3& w, int width, int height) {
  const Spherical s = directionToSpherical(w);
  return {s.phi / kTwoPi * width, s.theta / kPi * height};
}

double equirectJacobian(const glm::dvec2& xy, int width, int height) {
  return (kTwoPi / width) * (kPi / height) * std::sin(kPi * xy.y / height);
}

glm::dvec3 polarToDirection(const glm::dvec2& xy, int width, int height) {
  return sphericalToDirection(kTwoPi * xy.x / width, kHalfPi * xy.y / height);
}

glm::dvec2 directionToPolar(const glm::dvec3& w, int width, int height) {
  const Spherical s = directionToSpherical(w);
  return {s.phi / kTwoPi * width, std::min(s.theta, kHalfPi) / kHalfPi * height};
}

double polarJacobian(const glm::dvec2& xy, int width, int height) {
  return (kTwoPi / width) * (kHalfPi / height) * std::sin(kHalfPi * xy.y / height);
}

Cell directionToPolarCell(const glm::dvec3& w, int width, int height) {
  const glm::dvec2 p = directionToPolar(w, width, height);
  return {std::clamp(static_cast<int>(p.x), 0, width - 1),
          std::clamp(static_cast<int>(p.y), 0, height - 1)};
}

}  // namespace ls
