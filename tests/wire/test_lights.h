#pragma once
// A light list for wire and network tests: n lights of equal luminance spread over the upper
// hemisphere (a deterministic low-discrepancy walk), each of rgb scale * (0.5, 1, 0.25).
#include <cmath>
#include <cstddef>

#include "ls/core/light_set.h"
#include "ls/core/mapping.h"

namespace ls::test {

inline LightSet spreadLights(std::size_t n, float scale = 1.0f) {
  LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    s.push(glm::vec3(squareToUniformHemisphere({u, std::fmod(u * 7.31, 1.0)})),
           scale * glm::vec3(0.5f, 1.0f, 0.25f));
  }
  return s;
}

}  // namespace ls::test
