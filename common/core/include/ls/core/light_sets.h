#pragma once
// The light sets of the renderer's glossy lobe (paper section 4.2).
//
// makeLightSets: from N ordered lights, L is the first n_L lights with rgb scaled by N/n_L and H
// the first n_H <= n_L lights scaled by N/n_H, so H is a prefix of L (same directions, rescaled
// power). For importance-sampled lights (equal luminance, DESIGN.md) each prefix carries the full
// set's total; for lights of unequal power (cell-weighted levels, where the first n_H lights are
// not a level) the rescaled prefix is biased: its total is N/n_H times the first n_H lights'
// power, not the set's.
//
// foldLights: an H for lights of any power. The first n_H lights are kept; every later light is
// folded into the kept light nearest to it (largest dot product, ties to the lower index), which
// carries the sum of its group's rgb in the group's luminance-weighted mean direction. The total
// rgb is the full set's (to float rounding) and power moves at most as far as its nearest kept
// light, whatever the weighting.
//
// glossyLobeError: how far H's glossy lobe is from the full set's, as a number the renderer can
// bound. The lobe of a light set seen along the reflection direction r (a normal looked at head
// on, so h is halfway between the light and r) is G(r) = Sum_i Y_i ((1 + d_i.r) / 2)^(e/2)
// max(0, d_i.r), Y the luminance, e the Blinn-Phong exponent. The error is the relative RMS
// sqrt(Sum_m (G_H - G)^2 / Sum_m G^2) over probe directions r_m taken at every (N/M)-th light
// of the full set: the lights are where the power is, so the probes are where the highlights are.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ls/core/light_set.h"

namespace ls {

struct LightSetsLH {
  LightSet low;   ///< L: the first n_L lights, rgb x N/n_L
  LightSet high;  ///< H: the first n_H <= n_L lights, rgb x N/n_H
};

/// n_L is clamped to N and n_H to n_L; a count of 0 gives an empty set.
LightSetsLH makeLightSets(const LightSet& full, std::size_t countL, std::size_t countH);

struct FoldedLights {
  LightSet lights;                  ///< H: min(n_H, N) lights
  std::vector<std::uint32_t> keep;  ///< per light of the full set, the H light it went to
};

/// The first n_H lights (clamped to N), each with the rgb of every later light nearest to it
/// added and its direction moved to its group's luminance-weighted mean (see above). A count of
/// 0 gives an empty set.
FoldedLights foldLights(const LightSet& full, std::size_t countH);

inline constexpr std::size_t kGlossyErrorProbes = 128;

/// The relative RMS lobe error of `h` against `full` at Blinn-Phong exponent `exponent` (see
/// above), on min(probes, N) probe directions; 0 for an empty or black full set.
double glossyLobeError(const LightSet& full, const LightSet& h, double exponent,
                       std::size_t probes = kGlossyErrorProbes);

}  // namespace ls
