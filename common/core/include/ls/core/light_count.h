#pragma once
// Model only what the scene requires: the smallest light count whose error against the exact
// quadrature of the map (reference.h) is at most a target. The search behind `sample
// --target-error`, here so that it is one function with a unit test, not a loop of processes.
#include <cstddef>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/frame_processor.h"
#include "ls/core/light_set.h"
#include "ls/core/lights.h"
#include "ls/core/names.h"
#include "ls/core/polar_map.h"
#include "ls/core/reference.h"

namespace ls {

/// What a light list's error is measured on (reference.h).
enum class ErrorMetric {
  Diffuse,  ///< diffuseError over referenceNormals(): relative RMSE of E(n)
  Shadow,   ///< relativeRmse of shadowEstimate against shadowReference (ShadowScene{})
};
/// diffuse, shadow (names.h).
NameTable<ErrorMetric> errorMetricNames();
std::string_view errorMetricName(ErrorMetric m);  ///< "diffuse", "shadow"
std::optional<ErrorMetric> parseErrorMetric(std::string_view name);

/// Halton-friendly light counts 2^a 3^b in [lo, hi], ascending (1, 2, 3, 4, 6, 8, 9, 12, ...):
/// the counts at which a Halton(2,3) prefix is stratified in both dimensions.
std::vector<std::size_t> haltonFriendlyCounts(std::size_t lo, std::size_t hi);

/// The error of light lists against the exact quadrature of one map, for one metric: the
/// reference is computed once (the expensive part) and reused for every list measured.
class LightErrorMeter {
 public:
  LightErrorMeter(const PolarMap& map, ErrorMetric metric);
  ErrorMetric metric() const { return metric_; }
  /// The metric's error of `lights` (a relative RMSE, >= 0).
  double operator()(const LightSet& lights) const;

 private:
  ErrorMetric metric_;
  std::vector<glm::dvec3> normals_;
  std::shared_ptr<const IrradianceReference> irradiance_;
  ShadowScene scene_;
  std::vector<glm::dvec3> shadow_;
};

/// The outcome of chooseLightCount.
struct LightCountChoice {
  std::size_t count = 1;  ///< the chosen N
  double error = 0.0;     ///< the metric's error of sampleLights(map, options with count = N)
  bool reached = false;   ///< error <= the target
  /// With reached: the friendly count tried just before N (0 if N is the first) and its error,
  /// which missed the target (why N and not less).
  std::size_t previous = 0;
  double previousError = 0.0;
};

/// The smallest N of haltonFriendlyCounts(1, maxLights) whose lights, sampleLights(map, options
/// with count = N), have an error of at most targetError; if none has, the N of least error
/// among them (the first on a tie) with reached = false. maxLights < 1 counts as 1. The
/// candidates are tried in ascending order, so every friendly count below the chosen one
/// misses the target when reached is true.
LightCountChoice chooseLightCount(const PolarMap& map, const SampleOptions& options,
                                  ErrorMetric metric, double targetError, std::size_t maxLights);

/// The same search over the lists `sample` writes with options.weighting (singleListOptions,
/// no temporal filter): with Weighting::Cells, candidate N is the cell-integrated list of the
/// first N sampled positions, so the same error needs fewer lights. With Equal it gives what the
/// overload above gives.
LightCountChoice chooseLightCount(const PolarMap& map, const FrameProcessorOptions& options,
                                  ErrorMetric metric, double targetError, std::size_t maxLights);

}  // namespace ls
