#pragma once
// From a PolarMap to an ordered LightSet: the paper's importance sampling (sections 3.1-3.2),
// plus median cut for comparison.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/pattern.h"
#include "ls/core/polar_map.h"
#include "ls/core/warp.h"

namespace ls {

/// The defaults (standard, sobol) were chosen on the tuning half of the bench's maps and
/// confirmed on the checking half (issue 11, docs/results.md "Defaults"): with cell weights
/// (frame_processor.h) and with equal power alike, the least geometric-mean error.
inline constexpr std::size_t kDefaultLightCount = 72;
inline constexpr Method kDefaultMethod = Method::Standard;
inline constexpr Pattern kDefaultPattern = Pattern::Sobol;

struct SampleOptions {
  std::size_t count = kDefaultLightCount;  ///< N, the number of lights
  Method method = kDefaultMethod;          ///< inverse transform (or median cut)
  Pattern pattern = kDefaultPattern;       ///< sample pattern for the inverse transforms
};

struct SampleResult {
  LightSet lights;
  glm::dvec3 totalRgb{0.0};   ///< the map's integral of L_rgb over the hemisphere (W/m^2-like)
  double totalLuminance = 0;  ///< the map's luminous power Phi_Y
};

/// Samples N lights from a map.
///
/// Havran and Standard: light i is pattern point i warped to a direction; every light has
/// luminance Phi_Y / N and the chromaticity of the warp's radiance model at its direction. A
/// luminance-neutral colour offset shared by all lights then makes Sum rgb equal the map's
/// integral of L_rgb (skipped as far as needed so that no channel goes negative).
/// Median cut: N regions of near-equal power (see median_cut.h), each light at its energy
/// centroid carrying its region's integral of L_rgb.
///
/// All-black map (Phi_Y == 0): Havran and Standard give N lights of zero rgb at the
/// uniform-hemisphere directions of the pattern (identities stay stable across frames); median
/// cut gives no lights (no region carries power). N == 0 gives an empty set.
SampleResult sampleLights(const PolarMap& map, const SampleOptions& options);

/// The per-frame sampler of a stream: keeps its warp and its pattern between frames, so a frame
/// rebuilds the CDFs in place (no allocation once warmed up) instead of building new ones.
/// sample(map) equals sampleLights(map, options).
class LightSampler {
 public:
  explicit LightSampler(const SampleOptions& options);
  SampleResult sample(const PolarMap& map);
  /// The same into `out`, reusing its storage: with Havran or Standard nothing is allocated
  /// once the sampler has seen a frame (median cut builds its tables per frame).
  void sample(const PolarMap& map, SampleResult& out);
  const SampleOptions& options() const { return options_; }

 private:
  SampleOptions options_;
  std::vector<glm::dvec2> points_;
  std::optional<HavranWarp> havran_;
  std::optional<StandardWarp> standard_;
};

/// The same from prebuilt warps (the per-frame path builds the warp once and samples many N).
LightSet sampleLights(const HavranWarp& warp, std::span<const glm::dvec2> points,
                      const glm::dvec3& totalRgb);
LightSet sampleLights(const StandardWarp& warp, std::span<const glm::dvec2> points,
                      const glm::dvec3& totalRgb);
/// In place: `out` is resized to points.size() and its storage reused.
void sampleLights(const HavranWarp& warp, std::span<const glm::dvec2> points,
                  const glm::dvec3& totalRgb, LightSet& out);
void sampleLights(const StandardWarp& warp, std::span<const glm::dvec2> points,
                  const glm::dvec3& totalRgb, LightSet& out);

}  // namespace ls
