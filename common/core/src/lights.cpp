// Warp-based light sampling (lights.h): pattern points -> directions of equal luminance.
// The PolarMap + SampleOptions dispatch (patterns, median cut) is in its own source file.
#include "ls/core/lights.h"

#include "ls/core/check.h"
#include "ls/core/colour_balance.h"
#include "ls/core/sanitize.h"

#include <algorithm>
#include <limits>
#include <vector>

#include <glm/common.hpp>

namespace ls {
namespace {

constexpr double kMaxFinite = std::numeric_limits<double>::max();

double luminanceOf(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }

template <class Warp>
void sampleWithWarp(const Warp& warp, std::span<const glm::dvec2> points,
                    const glm::dvec3& totalRgb, LightSet& out) {
  const std::size_t n = points.size();
  out.direction.resize(n);
  out.rgb.assign(n, glm::vec3(0.0f));
  if (n == 0) return;
  const glm::dvec3 total = sanitizeRadiance(totalRgb);
  const double phiY = luminanceOf(total);
  // Black map (or no power to share): zero lights at the warp's directions (uniform if black)
  if (!warp.valid() || !(phiY > 0.0 && phiY <= kMaxFinite)) {
    for (std::size_t i = 0; i < n; ++i)
      out.direction[i] = glm::vec3(warp.sample(points[i]).direction);
    return;
  }
  // Light i: luminance Phi_Y / N with the chromaticity of the model's radiance at its direction
  const double perLight = phiY / static_cast<double>(n);
  const glm::dvec3 meanChroma = total / phiY;
  // Warp the points in chunks through the batched path (equal to warp.sample(u, radiance))
  constexpr std::size_t kChunk = 128;
  WarpSample ws[kChunk];
  glm::dvec3 radiance[kChunk];
  for (std::size_t i0 = 0; i0 < n; i0 += kChunk) {
    const std::size_t m = std::min(kChunk, n - i0);
    warp.sampleBatch(points.subspan(i0, m), std::span<WarpSample>(ws, m),
                     std::span<glm::dvec3>(radiance, m));
    for (std::size_t b = 0; b < m; ++b) {
      const std::size_t i = i0 + b;
      out.direction[i] = glm::vec3(ws[b].direction);
      const glm::dvec3 c = sanitizeRadiance(radiance[b]);
      const double y = luminanceOf(c);
      out.rgb[i] = glm::vec3((y > 0.0 && y <= kMaxFinite ? c / y : meanChroma) * perLight);
    }
  }
  // A white balance shared by all lights makes Sum rgb the map's integral (colour_balance.h)
  balanceColours(out, total, perLight);
  LS_DCHECK(out.size() == n);
}

}  // namespace

LightSet sampleLights(const HavranWarp& warp, std::span<const glm::dvec2> points,
                      const glm::dvec3& totalRgb) {
  LightSet out;
  sampleWithWarp(warp, points, totalRgb, out);
  return out;
}

LightSet sampleLights(const StandardWarp& warp, std::span<const glm::dvec2> points,
                      const glm::dvec3& totalRgb) {
  LightSet out;
  sampleWithWarp(warp, points, totalRgb, out);
  return out;
}

void sampleLights(const HavranWarp& warp, std::span<const glm::dvec2> points,
                  const glm::dvec3& totalRgb, LightSet& out) {
  sampleWithWarp(warp, points, totalRgb, out);
}

void sampleLights(const StandardWarp& warp, std::span<const glm::dvec2> points,
                  const glm::dvec3& totalRgb, LightSet& out) {
  sampleWithWarp(warp, points, totalRgb, out);
}

}  // namespace ls
