#pragma once
// The temporal bench: flicker, error and latency of the temporal filters on animated sequences
// made from real maps (issue "temporal coherence").
#include <cstddef>
#include <string>
#include <vector>

#include "ls/core/animation.h"
#include "ls/core/cell_weights.h"
#include "ls/core/processing_options.h"

namespace ls::bench {

struct TemporalBenchOptions {
  std::vector<std::string> maps;  ///< base maps (each makes every sequence)
  std::vector<AnimationKind> sequences{AnimationKind::Rotate,           AnimationKind::PowerFlicker,
                                       AnimationKind::SensorNoise,      AnimationKind::FluorescentBlink,
                                       AnimationKind::SeamSun,          AnimationKind::Occluder};
  std::vector<std::size_t> counts{16, 72, 256};
  std::vector<Method> methods;  ///< inverse transforms (empty: havran and standard)
  std::vector<FilterChoice> filters{FilterChoice::Fir, FilterChoice::Iir, FilterChoice::None};
  std::vector<Weighting> weights{Weighting::Equal, Weighting::Cells};  ///< frame_processor.h
  CellWeightOptions cells;                             ///< with cells: direction, sub-cells
  std::size_t frames = 48;
  double fps = kDefaultFps;
  std::size_t clusterBudget = 32;  ///< cluster the largest N to this Q as well (0: off)
  PolarSize polar = kDefaultPolar;
};

void runTemporalBench(const TemporalBenchOptions& options);

}  // namespace ls::bench
