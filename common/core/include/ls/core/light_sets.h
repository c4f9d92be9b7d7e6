#pragma once
// The two light sets of the renderer (paper section 4.2), both prefixes of one ordered set.
//
// From N ordered lights, L is the first n_L lights with rgb scaled by N/n_L and H the first
// n_H <= n_L lights scaled by N/n_H, so H is a prefix of L (same directions, rescaled power).
// For importance-sampled lights (equal luminance, DESIGN.md) each carries the full set's total
// luminance; in general each is the progressive-prefix estimate of the full set.
#include <cstddef>

#include "ls/core/light_set.h"

namespace ls {

struct LightSetsLH {
  LightSet low;   ///< L: the first n_L lights, rgb x N/n_L
  LightSet high;  ///< H: the first n_H <= n_L lights, rgb x N/n_H
};

/// n_L is clamped to N and n_H to n_L; a count of 0 gives an empty set.
LightSetsLH makeLightSets(const LightSet& full, std::size_t countL, std::size_t countH);

}  // namespace ls
