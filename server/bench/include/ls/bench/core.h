#pragma once
// The core bench: error next to time, for every method, pattern, weighting and light count, on
// real maps (the bundled data/hdri maps and the procedural ones, split into a tuning half and a
// checking half, issue 11). Prints Markdown tables on stdout: every row, the per-half means,
// the score ranking that chooses the defaults, and the --target-error light counts.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "ls/core/cell_weights.h"
#include "ls/core/frame_processor.h"
#include "ls/core/processing_options.h"

namespace ls::bench {

struct CoreBenchOptions {
  std::vector<std::string> maps;  ///< empty: the bundled maps (and the procedural ones)
  std::vector<std::size_t> counts{4, 8, 16, 32, 64, 72, 128, 216, 256, 1024};
  std::vector<Method> methods{Method::Havran, Method::Standard, Method::MedianCut};
  std::vector<Pattern> patterns{Pattern::Halton, Pattern::HaltonRelaxed, Pattern::Sobol};
  std::vector<Weighting> weights{Weighting::Equal, Weighting::Cells};
  CellWeightOptions cells;        ///< with cells: direction, sub-cells (1 to 8)
  bool procedural = true;         ///< with the bundled maps: add the procedural maps
  std::size_t flickerFrames = 12;  ///< rotation frames for F (0: no flicker column)
  std::vector<double> targetErrors{0.05, 0.02, 0.01};  ///< the --target-error table (none: off)
  std::size_t maxLights = 1944;   ///< for the --target-error table
  PolarSize polar = kDefaultPolar;
  /// The map size of the exact references: finer than polar, so the error of a source smaller
  /// than a cell is measured against where it really is (nullopt: polar).
  std::optional<PolarSize> referencePolar = PolarSize{1440, 360};
  bool meanDirections = true;     ///< the maps carry their cells' mean directions (polar_map.h)
  double cellExponent = FrameProcessorOptions{}.cellSampleExponent;  ///< cells' sampling density
  std::vector<std::string> only;  ///< restrict to these map names (bundled or procedural)
  int repeats = 15;               ///< timed runs per measurement (median reported), >= 1
  std::string csvPath;            ///< also write the rows as CSV (empty: none)
};

/// Runs the suite and prints its tables. BenchError on a map that cannot be read, --only
/// naming no map, a CSV that cannot be written or options out of range.
void runCoreBench(CoreBenchOptions options);

/// The bundled maps (data/hdri/*.exr, *.hdr), sorted; BenchError when there are none.
std::vector<std::string> bundledMaps();

}  // namespace ls::bench
