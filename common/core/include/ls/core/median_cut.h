#pragma once
// Median cut (Debevec, "A Median Cut Algorithm for Light Probe Sampling", 2005) on a PolarMap,
// with solid-angle weighting: regions are rectangles of cells; the region of largest luminous
// power is split next, across its longer side (angular extent, the phi side scaled by
// sin theta), at the cell boundary that best halves its power, until there are N regions or no
// region can be split. Each light sits at the power-weighted mean direction (normalised) of its
// region and carries the region's integral of L_rgb. The lights are ordered by power,
// descending; unlike the importance-sampled lists, a prefix is not a decomposition.
//
// A split always leaves non-zero power on both sides, so every region carries power: a map
// whose power lies in fewer than N cells gives fewer than N lights, and an all-black map gives
// none. Sum rgb equals the map's integral of L_rgb up to rounding. Non-finite and negative
// radiance values count as 0 (sanitize() should have removed them already).
#include <cstddef>
#include <memory>

#include "ls/core/light_set.h"
#include "ls/core/polar_map.h"

namespace ls {

/// Summed-area tables of a map (built once, many N can be cut from them).
class MedianCut {
 public:
  explicit MedianCut(const PolarMap& map);
  /// At most n lights, ordered by luminous power descending: exactly min(n, number of cells of
  /// non-zero luminance) lights (0 for a black map or n == 0).
  LightSet cut(std::size_t n) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace ls
