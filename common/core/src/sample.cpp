// sampleLights(map, options) and LightSampler: the per-frame entry points that pick the method.
#include <vector>

#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/median_cut.h"

namespace ls {

LightSampler::LightSampler(const SampleOptions& options) : options_(options) {
  if (options_.method != Method::MedianCut) {
    points_ = generatePattern(options_.pattern, options_.count);
  }
}

SampleResult LightSampler::sample(const PolarMap& map) {
  SampleResult result;
  sample(map, result);
  return result;
}

void LightSampler::sample(const PolarMap& map, SampleResult& result) {
  result.totalRgb = totalPower(map);
  result.totalLuminance = luminance(result.totalRgb.x, result.totalRgb.y, result.totalRgb.z);
  if (options_.count == 0) {
    result.lights.clear();
    return;
  }

  switch (options_.method) {
    case Method::MedianCut:
      result.lights = MedianCut(map).cut(options_.count);
      break;
    case Method::Havran:
      if (havran_) {
        havran_->rebuild(map);
      } else {
        havran_.emplace(map);
      }
      sampleLights(*havran_, points_, result.totalRgb, result.lights);
      break;
    case Method::Standard:
      if (standard_) {
        standard_->rebuild(map);
      } else {
        standard_.emplace(map);
      }
      sampleLights(*standard_, points_, result.totalRgb, result.lights);
      break;
  }
}

SampleResult sampleLights(const PolarMap& map, const SampleOptions& options) {
  return LightSampler(options).sample(map);
}

}  // namespace ls
