// FisheyeLens project / unproject (server/capture/src/lens.cpp): the unwarp table and the
// synthetic camera call them once per (sub-)pixel. Each case reports its worst round-trip
// error next to its time. Empty when the server (ls_capture) is not built.
#include <benchmark/benchmark.h>

#if __has_include("ls/capture/lens.h")
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <glm/geometric.hpp>

#include "ls/capture/lens.h"

namespace {

ls::capture::FisheyeLens kbLens() {
  ls::capture::FisheyeLens lens;
  lens.fx = lens.fy = 320.0;
  lens.cx = lens.cy = 512.0;
  lens.k = {-0.012, 0.0025, -0.0006, 0.00004};
  lens.maxThetaRad = 95.0 * std::numbers::pi / 180.0;
  return lens;
}

// Unproject every pixel centre of a 1024 x 1024 sensor; items = pixels.
void unprojectSensor(benchmark::State& state, const ls::capture::FisheyeLens& lens) {
  double worst = 0.0;
  for (auto _ : state) {
    double sum = 0.0;
    for (int y = 0; y < lens.height; ++y) {
      for (int x = 0; x < lens.width; ++x) {
        if (const auto d = lens.unproject({x + 0.5, y + 0.5})) sum += d->z;
      }
    }
    benchmark::DoNotOptimize(sum);
  }
  for (int y = 0; y < lens.height; y += 17) {
    for (int x = 0; x < lens.width; x += 17) {
      const glm::dvec2 p(x + 0.5, y + 0.5);
      if (const auto d = lens.unproject(p)) worst = std::max(worst, glm::length(*lens.project(*d) - p));
    }
  }
  state.SetItemsProcessed(state.iterations() * lens.width * lens.height);
  state.counters["roundtrip_err_px"] = worst;
}

void BM_UnprojectKannalaBrandt(benchmark::State& state) { unprojectSensor(state, kbLens()); }
void BM_UnprojectEquidistant(benchmark::State& state) {
  unprojectSensor(state, ls::capture::FisheyeLens::equidistant(1024, 1024, 512, 512, 500, 185));
}

void BM_ProjectKannalaBrandt(benchmark::State& state) {
  const ls::capture::FisheyeLens lens = kbLens();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<glm::dvec3> dirs(1 << 16);
  for (auto& d : dirs) d = glm::normalize(glm::dvec3(u(rng), u(rng), std::abs(u(rng)) + 0.05));
  for (auto _ : state) {
    double sum = 0.0;
    for (const auto& d : dirs) {
      if (const auto p = lens.project(d)) sum += p->x;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(dirs.size()));
}

}  // namespace

BENCHMARK(BM_UnprojectKannalaBrandt)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_UnprojectEquidistant)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ProjectKannalaBrandt)->Unit(benchmark::kMicrosecond);
#endif

BENCHMARK_MAIN();
