#include "ls/core/light_set.h"

#include <algorithm>

#include <glm/geometric.hpp>

namespace ls {

glm::dvec3 LightSet::totalRgb() const {
  LS_DCHECK(consistent());
  glm::dvec3 sum(0.0);
  for (const glm::vec3& c : rgb) sum += glm::dvec3(c);
  return sum;
}

LightSet LightSet::prefix(std::size_t n) const {
  n = std::min(n, size());
  LightSet out;
  out.direction.assign(direction.begin(), direction.begin() + static_cast<std::ptrdiff_t>(n));
  out.rgb.assign(rgb.begin(), rgb.begin() + static_cast<std::ptrdiff_t>(n));
  LS_DCHECK(out.consistent());
  if (n > 0) {
    const float scale = static_cast<float>(static_cast<double>(size()) / static_cast<double>(n));
    for (glm::vec3& c : out.rgb) c *= scale;
  }
  return out;
}

std::vector<Light> toLights(const LightSet& set) {
  std::vector<Light> out(set.size());
  for (std::size_t i = 0; i < set.size(); ++i) out[i] = set[i];
  return out;
}

LightSet fromLights(const std::vector<Light>& lights) {
  LightSet out;
  out.reserve(lights.size());
  for (const Light& l : lights) out.push(l.direction, l.rgb);
  LS_DCHECK(out.size() == lights.size());
  return out;
}

glm::dvec3 irradiance(const LightSet& set, const glm::dvec3& n) {
  glm::dvec3 e(0.0);
  LS_DCHECK(set.consistent());
  for (std::size_t i = 0; i < set.size(); ++i) {
    const double c = glm::dot(n, glm::dvec3(set.direction[i]));
    if (c > 0.0) e += c * glm::dvec3(set.rgb[i]);
  }
  return e;
}

}  // namespace ls
