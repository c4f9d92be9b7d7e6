#pragma once
// PolarMap: the paper's "polar projection" of the captured upper hemisphere.
//
// A W x H map (default 360 x 90): column j covers phi in [2pi j/W, 2pi (j+1)/W), row i covers
// theta in [i pi/2H, (i+1) pi/2H). Values are linear RGB radiance, interleaved, row-major.
#include <cstddef>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/image.h"

namespace ls {

inline constexpr int kDefaultPolarWidth = 360;
inline constexpr int kDefaultPolarHeight = 90;

/// Luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (Rec. 709 primaries).
inline constexpr double luminance(double r, double g, double b) {
  return 0.2126 * r + 0.7152 * g + 0.0722 * b;
}

struct PolarMap {
  int width = kDefaultPolarWidth;    ///< W, cells along phi
  int height = kDefaultPolarHeight;  ///< H, cells along theta (zenith to horizon)
  std::vector<float> rgb;            ///< 3 * W * H radiance values

  PolarMap() = default;
  /// A black map of the given size.
  PolarMap(int w, int h) : width(w), height(h), rgb(3 * static_cast<std::size_t>(w) * h, 0.0f) {}

  std::size_t cellCount() const { return static_cast<std::size_t>(width) * height; }
  float* cell(int j, int i) { return rgb.data() + 3 * (static_cast<std::size_t>(i) * width + j); }
  const float* cell(int j, int i) const {
    return rgb.data() + 3 * (static_cast<std::size_t>(i) * width + j);
  }
};

/// Solid angle (sr) of every cell of row i: (2pi/W)(cos theta_i - cos theta_{i+1}).
double polarCellSolidAngle(int i, int width, int height);

/// Integral of L over the hemisphere, per channel: sum over cells of L * solid angle (sr),
/// summed in double. For luminance use luminance() of the result.
glm::dvec3 totalPower(const PolarMap& map);

/// Area-weighted resampling of a full-sphere equirectangular map into a PolarMap: each polar
/// cell is the solid-angle-weighted mean of the source pixels it overlaps (pixels are constant
/// over their area), so the integral of L over the upper hemisphere is preserved exactly up to
/// rounding. Source rows that straddle the horizon contribute only their upper part.
/// Requires a non-empty source and width, height >= 1: an empty source gives a black map, a
/// width or height < 1 an empty one. NaN and Inf in the source propagate: sanitize() first.
/// The weights are separable (phi overlap x theta overlap), so the cost is one pass over the
/// source's upper half plus H x W x (source columns per cell).
PolarMap polarFromEquirect(const Image& equirect, int width = kDefaultPolarWidth,
                           int height = kDefaultPolarHeight);

/// A PolarMap read directly from an image of exactly the polar size (row 0 at the zenith).
PolarMap polarFromImage(const Image& image);

}  // namespace ls
