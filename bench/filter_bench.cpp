// Temporal filter per frame (common/core/src/temporal_filter.cpp). Budget: FIR < 20 us per
// frame at 1024 lights. Next to the time, `flicker` is the mean frame-to-frame angle of the
// output directions over that of the input (jittered lights around fixed directions, 1 = no
// smoothing), and `delay_ms` the latency the smoothing costs.
#include <cstdint>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>

#include "ls/core/temporal_filter.h"

namespace {

using ls::FilterKind;

constexpr int kFrames = 32;

// kFrames frames of n lights: fixed directions jittered by ~2 degrees, rgb jittered by 10 %.
std::vector<ls::LightSet> jitteredFrames(std::size_t n) {
  std::mt19937_64 rng(17);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<glm::vec3> base(n);
  for (glm::vec3& d : base) d = glm::normalize(glm::vec3(g(rng), g(rng), std::abs(g(rng)) + 0.1f));
  std::vector<ls::LightSet> frames(kFrames);
  for (ls::LightSet& f : frames) {
    for (std::size_t i = 0; i < n; ++i) {
      const glm::vec3 d = glm::normalize(base[i] + 0.035f * glm::vec3(g(rng), g(rng), g(rng)));
      f.push(d, glm::vec3(1.0f + 0.1f * g(rng)));
    }
  }
  return frames;
}

double meanAngle(const ls::LightSet& a, const ls::LightSet& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    s += std::acos(std::min(1.0, static_cast<double>(glm::dot(a.direction[i], b.direction[i]))));
  return s / static_cast<double>(a.size());
}

void BM_Filter(benchmark::State& state, FilterKind kind, double fps) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const std::vector<ls::LightSet> frames = jitteredFrames(n);
  std::vector<glm::dvec3> powers;
  for (const ls::LightSet& f : frames) powers.push_back(f.totalRgb());
  ls::TemporalFilterOptions options;
  options.kind = kind;
  options.fps = fps;
  const std::uint64_t dt = static_cast<std::uint64_t>(1e9 / fps);

  // Flicker ratio over two passes of the frames (untimed).
  {
    ls::TemporalFilter f(options);
    ls::LightSet prev, out;
    double in = 0.0, outSum = 0.0;
    for (int k = 0; k < 2 * kFrames; ++k) {
      const int j = k % kFrames;
      f.process(frames[j], powers[j], static_cast<std::uint64_t>(k) * dt, out);
      if (k >= kFrames) {
        in += meanAngle(frames[j], frames[(j + kFrames - 1) % kFrames]);
        outSum += meanAngle(out, prev);
      }
      prev = out;
    }
    state.counters["flicker"] = outSum / in;
    state.counters["delay_ms"] = f.delayMs();
    state.counters["taps"] = static_cast<double>(f.taps().size());
  }

  ls::TemporalFilter f(options);
  ls::LightSet out;
  std::uint64_t t = 0;
  int j = 0;
  for (auto _ : state) {
    f.process(frames[j], powers[j], t, out);
    benchmark::DoNotOptimize(out.direction.data());
    benchmark::ClobberMemory();
    t += dt;
    j = (j + 1) % kFrames;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
}

void sizes(benchmark::internal::Benchmark* b) {
  b->Arg(256)->Arg(1024)->Unit(benchmark::kMicrosecond)->Repetitions(7)->ReportAggregatesOnly(true);
}

BENCHMARK_CAPTURE(BM_Filter, PaperFir21Hz, FilterKind::PaperFir21Hz, 21.0)->Apply(sizes);
BENCHMARK_CAPTURE(BM_Filter, DesignedFir60Hz, FilterKind::DesignedFir, 60.0)->Apply(sizes);
BENCHMARK_CAPTURE(BM_Filter, Iir21Hz, FilterKind::Iir, 21.0)->Apply(sizes);
BENCHMARK_CAPTURE(BM_Filter, Iir60Hz, FilterKind::Iir, 60.0)->Apply(sizes);
BENCHMARK_CAPTURE(BM_Filter, None, FilterKind::None, 21.0)->Apply(sizes);

// A cell level's filter (per-light power), with and without each light's extent beside it
// (TemporalFilterOptions::perLightExtent: 7 floats per light in the history instead of 6).
void BM_LevelFilter(benchmark::State& state, bool extents) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const std::vector<ls::LightSet> frames = jitteredFrames(n);
  std::vector<glm::dvec3> powers;
  for (const ls::LightSet& f : frames) powers.push_back(f.totalRgb());
  std::vector<float> extent(n);
  for (std::size_t i = 0; i < n; ++i) extent[i] = 0.01f + 0.001f * static_cast<float>(i % 97);
  ls::TemporalFilterOptions options;
  options.perLightPower = true;
  options.perLightExtent = extents;
  const std::uint64_t dt = static_cast<std::uint64_t>(1e9 / options.fps);
  ls::TemporalFilter f(options);
  ls::LightSet out;
  std::vector<float> outExtent;
  std::uint64_t t = 0;
  int j = 0;
  for (auto _ : state) {
    f.process(frames[j], extent, powers[j], t, out, outExtent);
    benchmark::DoNotOptimize(out.direction.data());
    benchmark::DoNotOptimize(outExtent.data());
    benchmark::ClobberMemory();
    t += dt;
    j = (j + 1) % kFrames;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
}
BENCHMARK_CAPTURE(BM_LevelFilter, power, false)->Apply(sizes);
BENCHMARK_CAPTURE(BM_LevelFilter, power_and_extent, true)->Apply(sizes);

}  // namespace

BENCHMARK_MAIN();
