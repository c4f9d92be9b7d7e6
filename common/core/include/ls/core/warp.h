#pragma once
// Inverse transforms of a PolarMap's luminance: unit square <-> upper hemisphere with a density
// proportional to luminance. Each offers sample (forward map with pdf), pdf and invert.
//
// StandardWarp: marginal CDF over theta rows (cell masses, sin-theta weighted), conditional
//   piecewise-constant CDF over phi within the row; theta within a row is uniform in cos theta.
//   The density is exactly the piecewise-constant map's luminance / total.
// HavranWarp: square -> concentric disc (s = r^2, alpha) -> marginal over s -> conditional over
//   phi -> area-preserving disc -> hemisphere (cos theta = 1 - s). Luminance is modelled linear
//   in s between ring centres (constant in phi within a cell, constant beyond the first and last
//   ring centre), so the conditional at s blends the two rings' unnormalised CDFs and the
//   marginal CDF over s is piecewise quadratic. The mapping is continuous wherever the map has
//   no zero-luminance region, and the pdf is the exact density of the model.
#include <cstddef>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/core/polar_map.h"

namespace ls {

struct WarpSample {
  glm::dvec3 direction{0.0, 0.0, 1.0};  ///< unit, z >= 0
  double pdf = 0.0;                     ///< per steradian
};

class StandardWarp {
 public:
  /// Builds the CDFs of the map's luminance. A map of zero total luminance gives a warp with
  /// valid() == false, whose sample() is the uniform hemisphere mapping with pdf 1/(2pi).
  /// The map is borrowed: it must outlive the warp (radiance() reads it).
  explicit StandardWarp(const PolarMap& map);

  bool valid() const { return total_ > 0.0; }
  /// Total luminous power: integral of Y over the hemisphere of the piecewise-constant map.
  double totalLuminance() const { return total_; }
  WarpSample sample(const glm::dvec2& u) const;
  double pdf(const glm::dvec3& w) const;
  glm::dvec2 invert(const glm::dvec3& w) const;
  /// Interpolated rgb radiance the warp's model assigns to direction w (the cell's value).
  glm::dvec3 radiance(const glm::dvec3& w) const;

 private:
  int width_ = 0, height_ = 0;
  double total_ = 0.0;
  std::vector<double> rowCdf_;   // H + 1 values, unnormalised, rowCdf_[0] = 0
  std::vector<double> cellCdf_;  // H * (W + 1) values, per row unnormalised, first = 0
  std::vector<double> cosTheta_; // H + 1 ring boundaries
  std::vector<float> lum_;       // W * H luminance
  const PolarMap* map_ = nullptr;
};

class HavranWarp {
 public:
  /// The map is borrowed: it must outlive the warp (radiance() reads it). A map of zero total
  /// luminance gives valid() == false and the plain concentric hemisphere mapping.
  explicit HavranWarp(const PolarMap& map);

  bool valid() const { return total_ > 0.0; }
  /// Total luminous power of the interpolated model (integral over s in [0,1], phi in [0,2pi)).
  double totalLuminance() const { return total_; }
  WarpSample sample(const glm::dvec2& u) const;
  double pdf(const glm::dvec3& w) const;
  glm::dvec2 invert(const glm::dvec3& w) const;
  glm::dvec3 radiance(const glm::dvec3& w) const;

 private:
  int width_ = 0, height_ = 0;
  double total_ = 0.0;
  std::vector<double> knotS_;     // H + 2 knots in s: 0, ring centres, 1
  std::vector<double> knotMass_;  // per knot: integral over phi of the knot's row (M_k)
  std::vector<double> marginal_;  // H + 2 values: unnormalised CDF over s at each knot
  std::vector<double> rowCdf_;    // H * (W + 1): unnormalised CDF over phi of each ring
  const PolarMap* map_ = nullptr;
};

enum class Method {
  Havran,     ///< HavranWarp over a sample pattern
  Standard,   ///< StandardWarp over a sample pattern
  MedianCut,  ///< Debevec 2005 median cut (see median_cut.h); not progressive
};

std::string_view methodName(Method m);
std::optional<Method> parseMethod(std::string_view name);

}  // namespace ls
