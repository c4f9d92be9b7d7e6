#pragma once
// Reference quadrature and error metrics: what a light list is measured against.
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/polar_map.h"

namespace ls {

/// Exact quadrature of irradiance E(n) = integral of L(w) max(0, n.w) dw over all PolarMap
/// cells (radiance constant per cell): the cosine is integrated analytically over each cell
/// wholly in front (row prefix sums of L times the cell's integral of w dw), and in the cells the
/// terminator n.w = 0 crosses the integral over phi is analytic and the one over theta is
/// Gauss-Legendre on the pieces between the theta where the terminator meets a cell side
/// (agrees with the same radiance on a 5x finer grid to 1e-9). About 0.15 ms per normal at
/// 360 x 90. The map is copied; non-finite and negative radiance counts as 0.
class IrradianceReference {
 public:
  explicit IrradianceReference(const PolarMap& map);
  /// E(n) per channel for a non-zero normal n (normalised here); 0 for n = 0.
  glm::dvec3 irradiance(const glm::dvec3& n) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

/// The paper's Figure-6 scene: an opaque unit sphere centred 1.5 above the ground plane z = 0;
/// irradiance (normal +z) with visibility at a grid of plane points.
struct ShadowScene {
  double sphereRadius = 1.0;
  glm::dvec3 sphereCentre{0.0, 0.0, 1.5};
  double halfExtent = 4.0;  ///< the grid covers [-halfExtent, halfExtent]^2
  int gridSize = 24;        ///< gridSize x gridSize plane points
  /// The plane points (x, y, 0) at the centres of a gridSize^2 grid over the square, row by row
  /// (y outer, x inner, both increasing).
  std::vector<glm::dvec3> points() const;
};

/// Exact irradiance with visibility at each plane point (cells crossing the sphere's shadow
/// cone are integrated like IrradianceReference's terminator cells), per channel: integral of L cos(theta) V dw, V = 0 inside the cone of
/// half-angle asin(R / D) around the direction to the centre. Points inside the sphere get 0.
std::vector<glm::dvec3> shadowReference(const PolarMap& map, const ShadowScene& scene);
/// The light list's estimate at the same points (shadow rays against the sphere).
std::vector<glm::dvec3> shadowEstimate(const LightSet& lights, const ShadowScene& scene);

/// A fixed set of n unit normals spread uniformly over the whole sphere (spherical Fibonacci).
std::vector<glm::dvec3> referenceNormals(std::size_t n = 256);

/// Relative RMSE of estimates against references, on luminance: sqrt(mean (Y_e - Y_r)^2) /
/// mean(Y_r), over the first min(sizes) entries. 0 when both are all zero (or empty); returns
/// the absolute RMSE if the mean reference is 0.
double relativeRmse(std::span<const glm::dvec3> estimate, std::span<const glm::dvec3> reference);

/// Diffuse error of a light list: relativeRmse over referenceNormals() of E(n).
double diffuseError(const LightSet& lights, const IrradianceReference& ref,
                    std::span<const glm::dvec3> normals);
}  // namespace ls
