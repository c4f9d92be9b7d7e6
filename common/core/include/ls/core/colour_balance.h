#pragma once
// Colour balance of an importance-sampled light list: Sum rgb must equal the map's integral of
// L_rgb while every light keeps its share of the luminance. Sampling by luminance gets the
// luminance exact but the colour only in expectation (a few more samples on a blue sky than
// its share make the list too blue), so the list is corrected by a white balance common to all
// lights.
#include <cstddef>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"

namespace ls {

struct ColourBalanceResult {
  glm::dvec3 balance{1.0};  ///< the shared per-channel factors s (last iteration)
  double residual = 0.0;    ///< max over channels of |Sum rgb_c - target_c| / target_c after
  int iterations = 0;
};

/// Finds rgb_ic <- r_i s_c rgb_ic (a white balance s shared by all lights, a luminance scale r_i
/// per light) such that every light's luminance is `lightLuminance` and Sum rgb = targetRgb, by
/// iterative proportional fitting (Sinkhorn) on the lights' luminance contributions; it always
/// ends on the luminance step, so equal luminance is exact whatever happens. Colours stay
/// non-negative and a light's zero channels stay zero. When no such balance exists (e.g. every
/// light is a pure primary, or a channel the target has is missing from every light) the result
/// is the closest the fitting reaches in maxIterations, and `residual` says how far it is.
ColourBalanceResult balanceColours(LightSet& lights, const glm::dvec3& targetRgb,
                                   double lightLuminance, int maxIterations = 200,
                                   double tolerance = 1e-9);

}  // namespace ls
