// FrameProcessor options of a cell-weighted stream of n lights, unfiltered, with every level of
// the layer cuts (8, 24, 72, ...): what the wire, net and record level tests encode.
#pragma once

#include <cstddef>

#include "ls/core/frame_processor.h"
#include "ls/wire/frame.h"

namespace ls::test {

inline FrameProcessorOptions cellLevelOptions(std::size_t n) {
  FrameProcessorOptions p;
  p.sample.count = n;
  p.filter.kind = FilterKind::None;
  p.weighting = Weighting::Cells;
  p.levels = wire::layerBoundaries(n);
  return p;
}

}  // namespace ls::test
