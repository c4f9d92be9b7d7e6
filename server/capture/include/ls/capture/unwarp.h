#pragma once
// Fisheye radiance -> PolarMap through a table built once per lens and polar size.
#include <cstdint>
#include <vector>

#include "ls/capture/frame_source.h"
#include "ls/capture/lens.h"
#include "ls/capture/response.h"
#include "ls/core/image.h"
#include "ls/core/polar_map.h"

namespace ls::capture {

struct UnwarpOptions {
  int polarWidth = 360;
  int polarHeight = 90;
  /// Pixels whose footprint spans several cells are split into s x s sub-pixel samples.
  int subsamples = 4;
};

class Unwarper {
 public:
  Unwarper(const FisheyeLens& lens, const UnwarpOptions& options = {});

  /// A float RGB radiance image of the lens's sensor size -> PolarMap: every cell is the
  /// solid-angle-weighted mean radiance of the (sub-)pixels whose directions fall in it.
  PolarMap unwarp(const Image& radiance) const;
  /// The fused fast path: sensor codes -> response LUT -> PolarMap in one pass (Mono, RGB and
  /// Bayer formats; a Bayer pixel feeds only its own colour). Error if the frame's size or
  /// format does not fit.
  Result<PolarMap> unwarp(const RawFrame& frame, const Response& response) const;

  /// 1 for cells the image circle covers, 0 for masked cells (they come out black).
  const std::vector<std::uint8_t>& cellMask() const;
  std::size_t maskedCells() const;
};

}  // namespace ls::capture
