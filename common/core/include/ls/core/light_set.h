#pragma once
// LightSet: an ordered list of directional lights, structure-of-arrays inside.
//
// A light's rgb is the irradiance it delivers to a surface facing it (radiance x solid angle,
// so Sum rgb estimates the integral of L over the hemisphere). Importance-sampled lights carry
// equal luminance and are ordered by sample index: the first n, with rgb scaled by N/n, are a
// decomposition of the frame on their own. A light's index is its identity across frames.
#include <cstddef>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/check.h"

namespace ls {

/// One light, the array-of-structures view used at the API edge and in tests.
struct Light {
  glm::vec3 direction{0.0f, 0.0f, 1.0f};  ///< unit vector towards the light
  glm::vec3 rgb{0.0f};                    ///< irradiance delivered at normal incidence
};

/// Invariant (LS_DCHECK in every method): direction.size() == rgb.size(). The arrays are public
/// for the hot loops; whoever resizes one resizes the other.
struct LightSet {
  std::vector<glm::vec3> direction;  ///< unit vectors
  std::vector<glm::vec3> rgb;        ///< irradiance per light, >= 0, finite

  /// The parallel arrays have one entry per light each.
  bool consistent() const { return direction.size() == rgb.size(); }
  std::size_t size() const {
    LS_DCHECK(consistent());
    return direction.size();
  }
  bool empty() const { return size() == 0; }
  void clear() {
    direction.clear();
    rgb.clear();
  }
  void reserve(std::size_t n) {
    direction.reserve(n);
    rgb.reserve(n);
  }
  void push(const glm::vec3& d, const glm::vec3& c) {
    LS_DCHECK(consistent());
    direction.push_back(d);
    rgb.push_back(c);
  }
  Light operator[](std::size_t i) const {
    LS_DCHECK(i < size());
    return {direction[i], rgb[i]};
  }

  /// Sum of rgb over all lights, in double.
  glm::dvec3 totalRgb() const;
  /// The first n lights with rgb scaled by size()/n: the progressive prefix (n clamped to size).
  LightSet prefix(std::size_t n) const;
};

/// The AoS view of a whole set.
std::vector<Light> toLights(const LightSet& set);
LightSet fromLights(const std::vector<Light>& lights);

/// Irradiance at a surface with unit normal n: E(n) = Sum rgb_i max(0, n . d_i).
glm::dvec3 irradiance(const LightSet& set, const glm::dvec3& n);

}  // namespace ls
