#pragma once
// Procedural PolarMaps and exact map integrals shared by warp_test.cpp and lights_test.cpp.
// Computed here from the PolarMap conventions alone (not through polar_map.cpp), so the tests
// check the warps against independent arithmetic.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include <glm/vec3.hpp>

#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"

namespace ls::testmaps {

/// s = 1 - cos theta at the upper boundary of row i (theta_i = i pi / 2H).
inline double ringS(int i, int h) {
  const double half = std::sin(0.25 * kPi * i / h);
  return i >= h ? 1.0 : 2.0 * half * half;
}

/// Solid angle of one cell of row i: (2pi/W)(cos theta_i - cos theta_{i+1}).
inline double cellSolidAngle(int i, int w, int h) {
  return kTwoPi / w * (ringS(i + 1, h) - ringS(i, h));
}

/// Integral of L_rgb over the hemisphere of the piecewise-constant map, in double.
inline glm::dvec3 mapTotalRgb(const PolarMap& m) {
  glm::dvec3 sum(0.0);
  for (int i = 0; i < m.height; ++i) {
    glm::dvec3 row(0.0);
    for (int j = 0; j < m.width; ++j) {
      const float* c = m.cell(j, i);
      row += glm::dvec3(c[0], c[1], c[2]);
    }
    sum += row * cellSolidAngle(i, m.width, m.height);
  }
  return sum;
}

/// Direction of (s = 1 - cos theta, phi).
inline glm::dvec3 dirFromSPhi(double s, double phi) {
  const double st = std::sqrt(std::max(0.0, s * (2.0 - s)));
  return {st * std::cos(phi), st * std::sin(phi), 1.0 - s};
}

inline void setCell(PolarMap& m, int j, int i, const glm::dvec3& c) {
  float* p = m.cell(j, i);
  p[0] = static_cast<float>(c.x);
  p[1] = static_cast<float>(c.y);
  p[2] = static_cast<float>(c.z);
}

/// A blue sky brightening towards the horizon, brighter on one side (phi = 1 rad); no zero cell.
inline PolarMap skyGradient(int w = kDefaultPolarWidth, int h = kDefaultPolarHeight) {
  PolarMap m(w, h);
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j) {
      const double theta = kHalfPi * (i + 0.5) / h;
      const double phi = kTwoPi * (j + 0.5) / w;
      const double k = (0.4 + 0.6 * theta / kHalfPi) * (1.0 + 0.5 * std::cos(phi - 1.0));
      setCell(m, j, i, k * glm::dvec3(0.45, 0.6, 1.0));
    }
  return m;
}

/// skyGradient plus a warm disc of angular radius `radius` (rad) around (sunPhi, sunTheta),
/// every cell whose centre lies inside it at `sunRadiance` times white-yellow.
inline PolarMap sunSky(double sunPhi, double sunTheta, double radius, double sunRadiance,
                       int w = kDefaultPolarWidth, int h = kDefaultPolarHeight) {
  PolarMap m = skyGradient(w, h);
  const glm::dvec3 sun = sphericalToDirection(sunPhi, sunTheta);
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j) {
      const glm::dvec3 d = polarToDirection({j + 0.5, i + 0.5}, w, h);
      if (d.x * sun.x + d.y * sun.y + d.z * sun.z >= std::cos(radius))
        setCell(m, j, i, sunRadiance * glm::dvec3(1.0, 0.95, 0.8));
    }
  return m;
}

/// All cells black but (j, i).
inline PolarMap hotCell(int j, int i, double value = 1e6, int w = kDefaultPolarWidth,
                        int h = kDefaultPolarHeight) {
  PolarMap m(w, h);
  setCell(m, j, i, value * glm::dvec3(1.0, 0.9, 0.7));
  return m;
}

inline PolarMap uniformMap(int w, int h, const glm::dvec3& c = glm::dvec3(0.8, 0.9, 1.1)) {
  PolarMap m(w, h);
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j) setCell(m, j, i, c);
  return m;
}

/// Luminance log-uniform in [10^logMin, 10^logMax]; each channel a random factor in
/// [1 - tint, 1 + tint] of grey.
inline PolarMap randomMap(std::uint64_t seed, double logMin, double logMax, double tint = 0.3,
                          int w = kDefaultPolarWidth, int h = kDefaultPolarHeight) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> e(logMin, logMax), t(1.0 - tint, 1.0 + tint);
  PolarMap m(w, h);
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j) {
      const double y = std::pow(10.0, e(rng));
      glm::dvec3 c(t(rng), t(rng), t(rng));
      c *= y / luminance(c.x, c.y, c.z);
      setCell(m, j, i, c);
    }
  return m;
}

}  // namespace ls::testmaps
