#pragma once
// PolarMap: the paper's "polar projection" of the captured upper hemisphere.
//
// A W x H map (default 360 x 90): column j covers phi in [2pi j/W, 2pi (j+1)/W), row i covers
// theta in [i pi/2H, (i+1) pi/2H). Values are linear RGB radiance, interleaved, row-major.
//
// Optionally each cell also carries where its light is inside the cell: the luminance-weighted
// mean direction of the source radiance over the cell, m = (integral of Y(w) w dw) / (integral
// of Y dw) (not normalised; |m| < 1). The resamplers that make maps from finer sources
// (polarFromEquirect, the fisheye unwarp, addDisc) fill it, so a sun or lamp smaller than a cell
// keeps its true position for the cell-integrated lights (cell_weights.h) at any map size. A map
// without it (empty vector) has radiance uniform over each cell: m is the cell's own geometric
// mean direction (polarCellMeanDirection). Operations that move radiance between cells without
// knowing m (rotateAboutZenith, resizing) leave it empty; scaling a cell keeps it.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/image.h"
#include "ls/core/result.h"

namespace ls {

inline constexpr int kDefaultPolarWidth = 360;
inline constexpr int kDefaultPolarHeight = 90;

/// A PolarMap's size, W x H cells (phi x theta); the default is the paper's 360 x 90.
struct PolarSize {
  int width = kDefaultPolarWidth;
  int height = kDefaultPolarHeight;
  friend bool operator==(const PolarSize&, const PolarSize&) = default;
};
inline constexpr int kMaxPolarSide = 16384;
/// "WxH" (or "WXH") -> the size, 1 <= W, H <= kMaxPolarSide; kInvalidArgument naming the text
/// otherwise.
Result<PolarSize> parsePolarSize(std::string_view text);
/// "360x90".
std::string polarSizeName(PolarSize size);

/// Luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (Rec. 709 primaries).
inline constexpr double luminance(double r, double g, double b) {
  return 0.2126 * r + 0.7152 * g + 0.0722 * b;
}

struct PolarMap {
  int width = kDefaultPolarWidth;    ///< W, cells along phi
  int height = kDefaultPolarHeight;  ///< H, cells along theta (zenith to horizon)
  std::vector<float> rgb;            ///< 3 * W * H radiance values
  /// 3 * W * H: per cell the luminance-weighted mean direction m (see above), or empty.
  std::vector<float> meanDirection;

  PolarMap() = default;
  /// A black map of the given size.
  PolarMap(int w, int h) : width(w), height(h), rgb(3 * static_cast<std::size_t>(w) * h, 0.0f) {}

  std::size_t cellCount() const { return static_cast<std::size_t>(width) * height; }
  float* cell(int j, int i) { return rgb.data() + 3 * (static_cast<std::size_t>(i) * width + j); }
  const float* cell(int j, int i) const {
    return rgb.data() + 3 * (static_cast<std::size_t>(i) * width + j);
  }
  /// True when meanDirection holds one vector per cell.
  bool hasMeanDirections() const { return meanDirection.size() == 3 * cellCount(); }
};

/// The geometric mean direction of cell (j, i) of a W x H map, (integral of w dw) / (solid
/// angle): the cell's m when its radiance is uniform.
glm::dvec3 polarCellMeanDirection(int j, int i, int width, int height);

/// Fills map.meanDirection with every cell's geometric mean direction (radiance taken as
/// uniform over each cell) unless it is already there.
void ensureMeanDirections(PolarMap& map);

/// Cell (j, i)'s mean direction m: the carried one when the map has them and it is finite,
/// else the geometric one.
glm::dvec3 cellMeanDirection(const PolarMap& map, int j, int i);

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
/// With `meanDirections` the map also carries each cell's luminance-weighted mean direction,
/// exact for pixels constant over their area (the integral of w dw over each pixel-cell overlap
/// is separable too: sin^2 theta and cos theta sin theta along theta, cos phi, sin phi and 1
/// along phi).
PolarMap polarFromEquirect(const Image& equirect, int width = kDefaultPolarWidth,
                           int height = kDefaultPolarHeight, bool meanDirections = true);

/// The map with every cell's luminance Y raised to `exponent` (its rgb scaled by Y^(exponent-1),
/// so chromaticity is kept), into `out` (storage reused): a sampling density that is flatter
/// than the radiance for exponent < 1, so fewer samples crowd onto a compact bright source.
/// Cells with Y <= 0 (or not finite) become black. exponent 1 copies; 0.5 and 0.75 use square
/// roots (no pow per cell). Mean directions are not copied (the density has no use for them).
void temperMap(const PolarMap& map, double exponent, PolarMap& out);

/// A PolarMap read directly from an image of exactly the polar size (row 0 at the zenith).
PolarMap polarFromImage(const Image& image);

}  // namespace ls
