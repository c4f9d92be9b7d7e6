#pragma once
// What a user chooses of the per-frame processing (the map's size, N, method, pattern,
// weighting, cell direction, temporal filter and frame rate), its defaults named once, and the
// one builder of FrameProcessorOptions from it. Every command that processes maps (sample,
// bench, serve, score) registers these choices with server/src/processing_cli.h's
// addProcessingOptions and builds its FrameProcessor through frameProcessorOptions().
#include <cstddef>

#include "ls/core/cell_weights.h"
#include "ls/core/fir_design.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/core/pattern.h"
#include "ls/core/polar_map.h"
#include "ls/core/temporal_filter.h"
#include "ls/core/warp.h"

namespace ls {

/// The defaults, named once. kDefaultLightCount, kDefaultMethod (standard) and kDefaultPattern
/// (sobol) are in lights.h, kDefaultWeighting (cells) in frame_processor.h: chosen on the
/// bench's tuning half (issue 11, docs/results.md "Defaults").
inline constexpr PolarSize kDefaultPolar{};  ///< 360 x 90, the paper's map
inline constexpr double kDefaultFps = kPaperFps;  ///< 21 Hz, the paper's camera rate
inline constexpr FilterChoice kDefaultFilter = FilterChoice::Fir;
inline constexpr CellDirection kDefaultCellDirection = CellDirection::Centroid;

struct ProcessingOptions {
  std::size_t lights = kDefaultLightCount;  ///< N of the whole list
  Method method = kDefaultMethod;
  Pattern pattern = kDefaultPattern;
  Weighting weighting = kDefaultWeighting;
  CellDirection cellDirection = kDefaultCellDirection;  ///< with cells
  FilterChoice filter = kDefaultFilter;
  double fps = kDefaultFps;  ///< the input's frame rate, Hz (> 0)
  PolarSize polar = kDefaultPolar;
};

/// The FrameProcessorOptions of these choices: sample = {lights, method, pattern}, weighting,
/// cells.direction, filter.fps = fps and filter.kind = filterKindFor(filter, fps); every other
/// field at FrameProcessorOptions' own defaults. (polar is the size maps are read at: not a
/// FrameProcessor option.)
FrameProcessorOptions frameProcessorOptions(const ProcessingOptions& options);

}  // namespace ls
