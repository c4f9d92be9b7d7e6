#pragma once
// The temporal bench: flicker, error and latency of the temporal filters on animated sequences
// made from real maps (issue "temporal coherence").
#include <cstddef>
#include <string>
#include <vector>

#include "ls/core/cell_weights.h"

namespace ls::cli {

struct TemporalBenchOptions {
  std::vector<std::string> maps;  ///< base maps (each makes every sequence)
  std::vector<std::string> sequences{"rotate", "flicker", "noise", "blink", "seam-sun",
                                     "occluder"};
  std::vector<std::size_t> counts{16, 72, 256};
  std::vector<std::string> methods;  ///< inverse transforms (empty: havran and standard)
  std::vector<std::string> filters{"fir", "iir", "none"};
  std::vector<std::string> weights{"equal", "cells"};  ///< weightings (frame_processor.h)
  CellWeightOptions cells;                             ///< with cells: direction, sub-cells
  std::size_t frames = 48;
  double fps = 21.0;
  std::size_t clusterBudget = 32;  ///< cluster the largest N to this Q as well (0: off)
  std::string polar = "360x90";
};

void runTemporalBench(const TemporalBenchOptions& options);

}  // namespace ls::cli
