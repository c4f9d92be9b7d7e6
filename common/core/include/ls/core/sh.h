#pragma once
// Spherical harmonics up to l = 2 (nine coefficients per channel) of a PolarMap's radiance: the
// ambient probe engines take (Unity, Unreal, three.js LightProbe).
//
// Basis: the real orthonormal SH, order (0,0),(1,-1),(1,0),(1,1),(2,-2),(2,-1),(2,0),(2,1),(2,2)
// (DESIGN.md), in the project's frame (+z zenith) with x = sin(theta) cos(phi),
// y = sin(theta) sin(phi), z = cos(theta):
//   Y00 = 1/(2 sqrt(pi)),  Y1-1 = c1 y,  Y10 = c1 z,  Y11 = c1 x,  c1 = sqrt(3/(4 pi)),
//   Y2-2 = c2 xy,  Y2-1 = c2 yz,  Y20 = c3 (3z^2 - 1),  Y21 = c2 xz,  Y22 = c2/2 (x^2 - y^2),
//   c2 = sqrt(15/(4 pi)), c3 = sqrt(5/(16 pi)).
// Coefficients: L_lm = integral over the upper hemisphere of L(w) Y_lm(w) dw (the lower
// hemisphere counts as black), per channel, with the radiance constant over each map cell: the
// products of Y_lm by dw separate into a theta and a phi factor, both integrated analytically
// per row and column, so a constant map gives the analytic values exactly (up to rounding).
// Irradiance (Ramamoorthi and Hanrahan 2001): E(n) = Sum_lm A_l L_lm Y_lm(n), with the clamped
// cosine's band factors A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4 (the l = 2 truncation of
// max(0, cos): a single directional light of irradiance P at angle g from the normal gives
// E_SH = P (1/4 + cos(g)/2 + 5/32 (3 cos^2(g) - 1)), i.e. +P/16 at g = 0 and at g = 180 degrees,
// +3P/32 at 90 degrees; tests/core/sh_test.cpp).
#include <array>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/polar_map.h"

namespace ls {

using ShCoefficients = std::array<glm::dvec3, 9>;

/// The clamped cosine's convolution factor of band l (0, 1, 2): pi, 2 pi / 3, pi / 4.
double shBandFactor(int l);
/// The nine basis values Y_lm(d) at a unit direction d.
std::array<double, 9> shBasis(const glm::dvec3& d);
/// E(n) = Sum A_l L_lm Y_lm(n) for a unit normal n, per channel.
glm::dvec3 shIrradiance(const ShCoefficients& sh, const glm::dvec3& n);
/// The SH of a light list (each light a delta of its rgb): L_lm = Sum rgb_i Y_lm(d_i).
ShCoefficients shOfLights(const LightSet& lights);

/// Projects maps of one size; the per-row and per-column factors are computed once.
class ShProjector {
 public:
  ShProjector(int width, int height);
  int width() const { return width_; }
  int height() const { return height_; }
  /// The coefficients of `map` (which must have this size; another size gives all zeros).
  /// Non-finite and negative radiance counts as 0. No allocation.
  void project(const PolarMap& map, ShCoefficients& out) const;
  ShCoefficients project(const PolarMap& map) const;

 private:
  int width_, height_;
  std::vector<double> row_;  // 6 theta factors per row
  std::vector<double> col_;  // 5 phi factors per column
};

/// ShProjector(map.width, map.height).project(map).
ShCoefficients projectSh(const PolarMap& map);

}  // namespace ls
