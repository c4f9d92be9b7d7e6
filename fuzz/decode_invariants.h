#pragma once
// What every accepted message must satisfy, shared by the libFuzzer target and the corpus replay
// test: counts agree with the layer boundaries, every value is finite, directions are unit.
#include <cmath>
#include <string>

#include <glm/geometric.hpp>

#include "ls/wire/frame.h"

namespace ls::wire {

/// Empty when the decoded layer is sound, else what is wrong.
inline std::string decodedLayerProblem(const DecodedLayer& d) {
  if (d.isLevel) {
    // A light level (1.2): the complete list of n_k = layerBoundaries(stream N)[k] lights
    const std::vector<std::size_t> ends = layerBoundaries(d.streamLightCount);
    if (d.layerCount != static_cast<int>(ends.size())) return "level count";
    if (d.layer < 0 || d.layer >= d.layerCount) return "level index";
    if (d.firstLight != 0) return "first light";
    if (d.lightCount != ends[static_cast<std::size_t>(d.layer)] || d.lights.size() != d.lightCount)
      return "level light count";
    if (d.layerError.size() > 1) return "level error";
  } else {
    const std::vector<std::size_t> ends = layerBoundaries(d.lightCount);
    if (d.layerCount != static_cast<int>(ends.size())) return "layer count";
    if (d.layer < 0 || d.layer >= d.layerCount) return "layer index";
    const std::size_t first = d.layer == 0 ? 0 : ends[static_cast<std::size_t>(d.layer) - 1];
    if (d.firstLight != first) return "first light";
    if (d.lights.size() != ends[static_cast<std::size_t>(d.layer)] - first) return "light count";
    if (d.layerError.size() != ends.size() && !(d.layer > 0 && d.layerError.empty()))
      return "layer errors";
    if (d.meta.sh && d.layer != 0) return "SH outside layer 0";
  }
  if (d.lights.rgb.size() != d.lights.direction.size()) return "arrays";
  if (d.meta.sh)
    for (const glm::dvec3& c : *d.meta.sh)
      if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z)) return "SH value";
  for (const float e : d.layerError)
    if (!std::isfinite(e) || e < 0.0f) return "layer error value";
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(d.totalRgb[k]) || d.totalRgb[k] < 0.0) return "total";
  for (std::size_t i = 0; i < d.lights.size(); ++i) {
    const glm::vec3 c = d.lights.rgb[i];
    const glm::vec3 w = d.lights.direction[i];
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(c[k]) || c[k] < 0.0f || !std::isfinite(w[k])) return "light value";
    if (std::abs(glm::length(w) - 1.0f) > 1e-5f) return "direction not unit";
  }
  if (!validStreamId(d.meta.streamId)) return "stream id";
  return {};
}

}  // namespace ls::wire
