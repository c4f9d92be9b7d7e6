#include "ls/core/light_count.h"

#include <algorithm>
#include <limits>
#include <set>

#include "ls/core/check.h"

namespace ls {

NameTable<ErrorMetric> errorMetricNames() {
  static constexpr NamedValue<ErrorMetric> kNames[] = {{"diffuse", ErrorMetric::Diffuse},
                                                       {"shadow", ErrorMetric::Shadow}};
  return kNames;
}

std::string_view errorMetricName(ErrorMetric m) { return nameOf(errorMetricNames(), m); }

std::optional<ErrorMetric> parseErrorMetric(std::string_view name) {
  return valueNamed(errorMetricNames(), name);
}

std::vector<std::size_t> haltonFriendlyCounts(std::size_t lo, std::size_t hi) {
  std::set<std::size_t> counts;
  for (std::size_t a = 1; a <= hi; a *= 2) {
    for (std::size_t n = a; n <= hi; n *= 3) {
      if (n >= lo) counts.insert(n);
      if (n > hi / 3) break;  // n * 3 would pass hi (or overflow)
    }
    if (a > hi / 2) break;
  }
  return {counts.begin(), counts.end()};
}

LightErrorMeter::LightErrorMeter(const PolarMap& map, ErrorMetric metric) : metric_(metric) {
  if (metric_ == ErrorMetric::Diffuse) {
    normals_ = referenceNormals();
    irradiance_ = std::make_shared<const IrradianceReference>(map);
  } else {
    shadow_ = shadowReference(map, scene_);
  }
}

double LightErrorMeter::operator()(const LightSet& lights) const {
  if (metric_ == ErrorMetric::Diffuse) {
    LS_DCHECK(irradiance_ != nullptr);
    return diffuseError(lights, *irradiance_, normals_);
  }
  const std::vector<glm::dvec3> estimate = shadowEstimate(lights, scene_);
  LS_DCHECK(estimate.size() == shadow_.size());
  return relativeRmse(estimate, shadow_);
}

namespace {

// The smallest count of haltonFriendlyCounts(1, maxLights) whose list reaches targetError, or
// the most accurate one seen; listFor(n) makes the list of n lights.
template <class ListFor>
LightCountChoice smallestReaching(const PolarMap& map, ErrorMetric metric, double targetError,
                                  std::size_t maxLights, ListFor&& listFor) {
  const LightErrorMeter meter(map, metric);
  LightCountChoice best{1, std::numeric_limits<double>::infinity(), false};
  std::size_t previous = 0;
  double previousError = 0.0;
  for (std::size_t n : haltonFriendlyCounts(1, std::max<std::size_t>(maxLights, 1))) {
    const double err = meter(listFor(n));
    if (err <= targetError) return {n, err, true, previous, previousError};
    if (err < best.error) best = {n, err, false};
    previous = n;
    previousError = err;
  }
  return best;
}

}  // namespace

LightCountChoice chooseLightCount(const PolarMap& map, const SampleOptions& options,
                                  ErrorMetric metric, double targetError,
                                  std::size_t maxLights) {
  SampleOptions so = options;
  return smallestReaching(map, metric, targetError, maxLights, [&](std::size_t n) {
    so.count = n;
    return sampleLights(map, so).lights;
  });
}

LightCountChoice chooseLightCount(const PolarMap& map, const FrameProcessorOptions& options,
                                  ErrorMetric metric, double targetError,
                                  std::size_t maxLights) {
  FrameProcessorOptions po = options;
  po.filter.kind = FilterKind::None;
  return smallestReaching(map, metric, targetError, maxLights, [&](std::size_t n) {
    po.sample.count = n;
    FrameProcessor processor(singleListOptions(po));
    return singleList(processor.process(map, 0), po.weighting);
  });
}

}  // namespace ls
