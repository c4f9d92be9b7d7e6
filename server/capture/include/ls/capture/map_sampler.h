#pragma once
// `lightstream-server sample` as a library: environment maps -> ordered light-list JSON (and
// a preview). One map gives a single-frame list; several maps, a folder, a glob or a video give
// a sequence, filtered in time with each entry aligned with its input frame; a capture
// pipeline (a camera, through calibration and unwarp) gives a sequence the same way. Every
// path runs the FrameProcessor that serve and bench run, built from ProcessingOptions.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "ls/capture/pipeline.h"
#include "ls/core/light_count.h"
#include "ls/core/processing_options.h"
#include "ls/core/result.h"

namespace ls::capture {

struct MapSamplerOptions {
  ProcessingOptions processing;  ///< N, method, pattern, weights, filter, fps, polar
  std::string jsonPath;          ///< where the JSON goes; empty or "-": stdout
  /// A PNG of the map with its lights (empty: none). For a sequence: with a printf field
  /// ("frame_%04d.png") one per frame, else the first frame's.
  std::string previewPath;
  /// > 0: N is the smallest Halton-friendly count whose `metric` error against the exact
  /// quadrature is at most this (chooseLightCount), picked on the first frame; 0: off.
  double targetError = 0.0;
  ErrorMetric metric = ErrorMetric::Diffuse;
  std::size_t maxLights = 16384;  ///< the largest N targetError may pick
  std::size_t maxFrames = 0;      ///< sequences: at most this many input frames (0: all)
  /// Where the progress and the summary lines go (info) and what to look at (warn); unset:
  /// nowhere.
  std::function<void(const std::string&)> info, warn;
};

/// Maps (.exr/.hdr/.pfm files, a folder, a glob, or one video file) -> light-list JSON. One
/// map file: a single list; anything else: a sequence. Errors (kInvalidArgument for options
/// out of range, or what reading a map or writing the output said) come back as one line.
Status sampleMaps(const std::vector<std::string>& inputs, const MapSamplerOptions& options);

/// A capture pipeline's frames (their capture times drive the filter's gap detection) -> a
/// sequence's JSON. `described` names the source in messages.
Status samplePipeline(CapturePipeline& pipeline, const std::string& described,
                      const MapSamplerOptions& options);

/// The options' own range checks (targetError >= 0 and finite, fps in (0, 1000], N >= 1,
/// maxLights >= 1), as sampleMaps and samplePipeline run them first.
Status checkSamplerOptions(const MapSamplerOptions& options);

}  // namespace ls::capture
