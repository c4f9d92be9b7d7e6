// Cell-integrated light weights (common/core/src/cell_weights.cpp) and the SH projection
// (sh.cpp) per frame. Budget (DESIGN.md): every level of the layer boundaries (8, 24, 72, 216,
// 648, 1944) together <= 6x warp_bench FrameStandard/360x90/72, one 1944-light level <= 2x.
// Next to the time: the candidates the search hands down its tree and the dot products it
// evaluates (the brute force would take n x 32400), and the diffuse error of the weighted lights
// against the exact quadrature (the error the time buys). The searches tried are options
// (CellSearch), benchmarked side by side; reading the map once per frame is BM_CellMap.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include "ls/core/cell_weights.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/core/reference.h"
#include "ls/core/sh.h"
#include "ls/io/image_io.h"

namespace {

const ls::PolarMap& parkMap() {
  static const ls::PolarMap map = [] {
    const auto m = ls::loadEnvironmentMap(std::string(LS_DATA_DIR) + "/hdri/park.exr");
    return m.ok() ? m.value().map : ls::PolarMap(360, 90);
  }();
  return map;
}

std::vector<glm::vec3> positions(std::size_t n) {
  ls::SampleOptions o;
  o.count = n;
  o.method = ls::Method::Havran;
  o.pattern = ls::Pattern::Halton;
  return ls::sampleLights(parkMap(), o).lights.direction;
}

// One level's search and sums on a map already read (setMap): what each level costs per frame.
void BM_CellWeights(benchmark::State& state, int subdivision, ls::CellSearch search) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const std::vector<glm::vec3> dirs = positions(n);
  ls::CellWeighter w(360, 90, {ls::CellDirection::Centroid, subdivision, search});
  ls::LightSet out;
  w.setMap(parkMap());
  w.weight(dirs, out);
  for (auto _ : state) {
    w.weight(dirs, out);
    benchmark::DoNotOptimize(out.rgb.data());
  }
  const ls::IrradianceReference ref(parkMap());
  state.counters["dots"] = static_cast<double>(w.lastDotProducts());
  state.counters["candidates"] = static_cast<double>(w.lastCandidates());
  state.counters["diffuse"] = ls::diffuseError(out, ref, ls::referenceNormals());
}
BENCHMARK_CAPTURE(BM_CellWeights, whole, 1, ls::CellSearch::Bisector)
    ->Arg(8)->Arg(24)->Arg(72)->Arg(216)->Arg(648)->Arg(1944)->Unit(benchmark::kMicrosecond);
// The candidate searches tried (the same cells; cell_weights_test checks they agree).
BENCHMARK_CAPTURE(BM_CellWeights, triangle, 1, ls::CellSearch::Triangle)
    ->Arg(8)->Arg(72)->Arg(1944)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CellWeights, brute, 1, ls::CellSearch::Brute)
    ->Arg(8)->Arg(72)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CellWeights, split3, 3, ls::CellSearch::Bisector)
    ->Arg(72)->Arg(1944)->Unit(benchmark::kMicrosecond);

// Reading a frame's map (once per frame, shared by every level).
void BM_CellMap(benchmark::State& state) {
  ls::CellWeighter w(360, 90);
  for (auto _ : state) {
    w.setMap(parkMap());
    benchmark::DoNotOptimize(w.mapPower());
  }
}
BENCHMARK(BM_CellMap)->Unit(benchmark::kMicrosecond);

// Every level of one frame: what FrameProcessor does with Weighting::Cells (one setMap, then
// the levels 8 ... 1944).
void BM_CellWeightsAllLevels(benchmark::State& state) {
  const std::vector<glm::vec3> dirs = positions(1944);
  const std::vector<std::size_t> levels = {8, 24, 72, 216, 648, 1944};
  ls::CellWeighter w(360, 90);
  std::vector<ls::LightSet> out(levels.size());
  for (std::size_t k = 0; k < levels.size(); ++k)
    w.weight(parkMap(), std::span(dirs).first(levels[k]), out[k]);
  for (auto _ : state) {
    w.setMap(parkMap());
    for (std::size_t k = 0; k < levels.size(); ++k) {
      w.weight(std::span(dirs).first(levels[k]), out[k]);
      benchmark::DoNotOptimize(out[k].rgb.data());
    }
  }
}
BENCHMARK(BM_CellWeightsAllLevels)->Unit(benchmark::kMicrosecond);

// The cells stage of `serve`'s defaults (648 lights; the levels 8, 24, 72, 216, 648 of its
// layer cuts) per frame, through the FrameProcessor: with everything taken, and with one client
// on level 72 alone (FrameProcessor::setDemand, as the stream server sets it from the
// subscriptions). Counters: the cells stage as FrameLights::cellsUs reports it (SH, tempered
// positions, the map read once, the levels), and the whole process() time.
void BM_FrameCellsStage(benchmark::State& state) {
  ls::FrameProcessorOptions o;
  o.sample.count = 648;
  o.levels = {8, 24, 72, 216, 648};
  ls::FrameProcessor p(o);
  const bool only72 = state.range(0) == 1;
  const bool demand[] = {false, false, true, false, false};
  if (only72) p.setDemand(false, demand);
  std::uint64_t t = 0;
  p.process(parkMap(), t);
  std::vector<double> cells;
  for (auto _ : state) {
    t += 33'000'000;
    const ls::FrameLights& f = p.process(parkMap(), t);
    cells.push_back(f.cellsUs);
    benchmark::DoNotOptimize(f.levels.data());
  }
  std::nth_element(cells.begin(), cells.begin() + static_cast<std::ptrdiff_t>(cells.size() / 2),
                   cells.end());
  state.counters["cells_us"] = cells[cells.size() / 2];
}
BENCHMARK(BM_FrameCellsStage)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_ShProject(benchmark::State& state) {
  const ls::ShProjector p(360, 90);
  ls::ShCoefficients sh{};
  for (auto _ : state) {
    p.project(parkMap(), sh);
    benchmark::DoNotOptimize(sh.data());
  }
}
BENCHMARK(BM_ShProject)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
