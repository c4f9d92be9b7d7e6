// Single-channel hot region detection (common/core/src/channel_check.cpp), which serve runs on
// every frame: the bundled maps at the default 360 x 90 (the park map with its sun's red and
// green zeroed again, as the original file had them: one region found), and the flood fill's
// worst case.
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "ls/core/channel_check.h"
#include "ls/io/image_io.h"

namespace {

ls::PolarMap bundled(const std::string& name) {
  ls::Result<ls::LoadedMap> m =
      ls::loadEnvironmentMap(std::filesystem::path(LS_DATA_DIR) / "hdri" / (name + ".exr"));
  return m.ok() ? m.value().map : ls::PolarMap();
}

void run(benchmark::State& state, const ls::PolarMap& map) {
  ls::SingleChannelDetector d;
  std::size_t regions = d.detect(map).size();
  for (auto _ : state) {
    regions = d.detect(map).size();
    benchmark::DoNotOptimize(regions);
  }
  state.counters["regions"] = static_cast<double>(regions);
}

void BM_ChannelCheckBundled(benchmark::State& state, const std::string& name) {
  run(state, bundled(name));
}

void BM_ChannelCheckParkBlueSun(benchmark::State& state) {
  ls::Result<ls::Image> img =
      ls::readImage(std::filesystem::path(LS_DATA_DIR) / "hdri" / "park.exr");
  if (!img.ok()) {
    state.SkipWithError(img.error().c_str());
    return;
  }
  ls::Image& im = img.value();
  int sx = 0, sy = 0;
  float best = -1.0f;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const float* p = im.pixel(x, y);
      if (p[0] + p[1] + p[2] > best) best = p[0] + p[1] + p[2], sx = x, sy = y;
    }
  for (int y = sy - 3; y < sy + 3; ++y)
    for (int x = sx - 3; x < sx + 3; ++x) im.pixel(x, y)[0] = im.pixel(x, y)[1] = 0.0f;
  ls::sanitizeEnvironmentImage(im, ls::kDefaultPolarWidth, ls::kDefaultPolarHeight);
  run(state, ls::polarFromEquirect(im));
}

// The worst case the default rule allows: hot cells cover at most 1/hotFactor = 10% of the
// hemisphere's solid angle (they hold 10x the mean or more); here a cap around the zenith of
// almost that (25 rows, 9.4%), everything else black: one region of 9000 cells, the most.
void BM_ChannelCheckWorstCase(benchmark::State& state) {
  ls::PolarMap m(ls::kDefaultPolarWidth, ls::kDefaultPolarHeight);
  for (int i = 0; i < 25; ++i)
    for (int j = 0; j < m.width; ++j) m.cell(j, i)[2] = 1.0f;
  ls::SingleChannelDetector d;
  std::size_t regions = 0;
  for (auto _ : state) {
    regions = d.detect(m).size();
    benchmark::DoNotOptimize(regions);
  }
  state.counters["regions"] = static_cast<double>(regions);
  state.counters["cells"] = static_cast<double>(d.regions().empty() ? 0 : d.regions()[0].cells);
}

}  // namespace

BENCHMARK_CAPTURE(BM_ChannelCheckBundled, park, std::string("park"));
BENCHMARK_CAPTURE(BM_ChannelCheckBundled, studio, std::string("studio"));
BENCHMARK_CAPTURE(BM_ChannelCheckBundled, forest, std::string("forest"));
BENCHMARK(BM_ChannelCheckParkBlueSun);
BENCHMARK(BM_ChannelCheckWorstCase);
BENCHMARK_MAIN();
