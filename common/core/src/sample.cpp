// sampleLights(map, options): the per-frame entry point that picks the method.
#include <vector>

#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/median_cut.h"

namespace ls {

SampleResult sampleLights(const PolarMap& map, const SampleOptions& options) {
  SampleResult result;
  result.totalRgb = totalPower(map);
  result.totalLuminance = luminance(result.totalRgb.x, result.totalRgb.y, result.totalRgb.z);
  if (options.count == 0) return result;

  switch (options.method) {
    case Method::MedianCut:
      result.lights = MedianCut(map).cut(options.count);
      break;
    case Method::Havran: {
      const std::vector<glm::dvec2> points = generatePattern(options.pattern, options.count);
      result.lights = sampleLights(HavranWarp(map), points, result.totalRgb);
      break;
    }
    case Method::Standard: {
      const std::vector<glm::dvec2> points = generatePattern(options.pattern, options.count);
      result.lights = sampleLights(StandardWarp(map), points, result.totalRgb);
      break;
    }
  }
  return result;
}

}  // namespace ls
