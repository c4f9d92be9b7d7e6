#include "ls/core/sh.h"

#include <cmath>
#include <numbers>

namespace ls {
namespace {

constexpr double kPi = std::numbers::pi;
const double kY0 = 0.5 / std::sqrt(kPi);
const double kC1 = std::sqrt(3.0 / (4.0 * kPi));
const double kC2 = std::sqrt(15.0 / (4.0 * kPi));
const double kC3 = std::sqrt(5.0 / (16.0 * kPi));

// Theta factors (integrals over a row [a, b] of f(theta) sin(theta) d theta), by kind:
enum Theta { kT1, kTsin, kTcos, kTsin2, kTsincos, kT3cos2 };
// Phi factors (integrals over a column [p, q] of g(phi) d phi), by kind:
enum Phi { kP1, kPcos, kPsin, kPcos2, kPsin2 };
// Coefficient k = scale * theta[kind] * phi[kind].
struct Term {
  int theta, phi;
};
constexpr Term kTerms[9] = {
    {kT1, kP1},        // Y00:  1
    {kTsin, kPsin},    // Y1-1: sin(theta) sin(phi)
    {kTcos, kP1},      // Y10:  cos(theta)
    {kTsin, kPcos},    // Y11:  sin(theta) cos(phi)
    {kTsin2, kPsin2},  // Y2-2: sin^2(theta) sin(2 phi) / 2
    {kTsincos, kPsin}, // Y2-1: sin(theta) cos(theta) sin(phi)
    {kT3cos2, kP1},    // Y20:  3 cos^2(theta) - 1
    {kTsincos, kPcos}, // Y21:  sin(theta) cos(theta) cos(phi)
    {kTsin2, kPcos2},  // Y22:  sin^2(theta) cos(2 phi) / 2
};
double termScale(int k) {
  switch (k) {
    case 0: return kY0;
    case 1: case 2: case 3: return kC1;
    case 4: case 8: return kC2 / 2.0;
    case 5: case 7: return kC2;
    default: return kC3;
  }
}

}  // namespace

double shBandFactor(int l) {
  switch (l) {
    case 0: return kPi;
    case 1: return 2.0 * kPi / 3.0;
    case 2: return kPi / 4.0;
    default: return 0.0;
  }
}

std::array<double, 9> shBasis(const glm::dvec3& d) {
  const double x = d.x, y = d.y, z = d.z;
  return {kY0,          kC1 * y,     kC1 * z,
          kC1 * x,      kC2 * x * y, kC2 * y * z,
          kC3 * (3.0 * z * z - 1.0), kC2 * x * z, 0.5 * kC2 * (x * x - y * y)};
}

glm::dvec3 shIrradiance(const ShCoefficients& sh, const glm::dvec3& n) {
  const std::array<double, 9> y = shBasis(n);
  glm::dvec3 e(0.0);
  for (int k = 0; k < 9; ++k) {
    const int l = k == 0 ? 0 : (k < 4 ? 1 : 2);
    e += shBandFactor(l) * y[static_cast<std::size_t>(k)] * sh[static_cast<std::size_t>(k)];
  }
  return e;
}

ShCoefficients shOfLights(const LightSet& lights) {
  ShCoefficients out{};
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const std::array<double, 9> y = shBasis(glm::dvec3(lights.direction[i]));
    for (std::size_t k = 0; k < 9; ++k) out[k] += y[k] * glm::dvec3(lights.rgb[i]);
  }
  return out;
}

ShProjector::ShProjector(int width, int height)
    : width_(std::max(width, 0)), height_(std::max(height, 0)) {
  row_.resize(6 * static_cast<std::size_t>(height_));
  col_.resize(5 * static_cast<std::size_t>(width_));
  const double dt = 0.5 * kPi / std::max(height_, 1);
  for (int i = 0; i < height_; ++i) {
    const double a = i * dt, b = (i + 1) * dt;
    const double ua = std::cos(a), ub = std::cos(b);
    double* r = &row_[6 * static_cast<std::size_t>(i)];
    r[kT1] = ua - ub;                                                       // sin
    r[kTsin] = 0.5 * (b - a) - 0.25 * (std::sin(2.0 * b) - std::sin(2.0 * a));  // sin^2
    r[kTcos] = 0.5 * (ua * ua - ub * ub);                                   // cos sin
    r[kTsin2] = (ua - ua * ua * ua / 3.0) - (ub - ub * ub * ub / 3.0);      // sin^3
    const double sa = std::sin(a), sb = std::sin(b);
    r[kTsincos] = (sb * sb * sb - sa * sa * sa) / 3.0;                      // sin^2 cos
    r[kT3cos2] = (ua * ua * ua - ua) - (ub * ub * ub - ub);                 // (3cos^2-1) sin
  }
  const double dp = 2.0 * kPi / std::max(width_, 1);
  for (int j = 0; j < width_; ++j) {
    const double p = j * dp, q = (j + 1) * dp;
    double* c = &col_[5 * static_cast<std::size_t>(j)];
    c[kP1] = q - p;
    c[kPcos] = std::sin(q) - std::sin(p);
    c[kPsin] = std::cos(p) - std::cos(q);
    c[kPcos2] = 0.5 * (std::sin(2.0 * q) - std::sin(2.0 * p));
    c[kPsin2] = 0.5 * (std::cos(2.0 * p) - std::cos(2.0 * q));
  }
}

void ShProjector::project(const PolarMap& map, ShCoefficients& out) const {
  out.fill(glm::dvec3(0.0));
  if (map.width != width_ || map.height != height_ || map.rgb.size() != 3 * map.cellCount()) {
    return;
  }
  for (int i = 0; i < height_; ++i) {
    glm::dvec3 s[5] = {glm::dvec3(0.0), glm::dvec3(0.0), glm::dvec3(0.0), glm::dvec3(0.0),
                       glm::dvec3(0.0)};
    const float* px = map.cell(0, i);
    for (int j = 0; j < width_; ++j, px += 3) {
      glm::dvec3 l;
      for (int c = 0; c < 3; ++c) {
        const float v = px[c];
        l[c] = (std::isfinite(v) && v > 0.0f) ? static_cast<double>(v) : 0.0;
      }
      const double* cf = &col_[5 * static_cast<std::size_t>(j)];
      for (int f = 0; f < 5; ++f) s[f] += cf[f] * l;
    }
    const double* r = &row_[6 * static_cast<std::size_t>(i)];
    for (int k = 0; k < 9; ++k) {
      out[static_cast<std::size_t>(k)] += (termScale(k) * r[kTerms[k].theta]) * s[kTerms[k].phi];
    }
  }
}

ShCoefficients ShProjector::project(const PolarMap& map) const {
  ShCoefficients out{};
  project(map, out);
  return out;
}

ShCoefficients projectSh(const PolarMap& map) {
  return ShProjector(map.width, map.height).project(map);
}

}  // namespace ls
