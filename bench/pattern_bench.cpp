// Throughput of the sample patterns and the build time of the relaxed Halton table.
#include <benchmark/benchmark.h>

#include "ls/core/pattern.h"

namespace {

// Points per millisecond: a rate counter over n * 1e-3 items.
void setPointsPerMs(benchmark::State& state, std::size_t points) {
  state.counters["points_per_ms"] = benchmark::Counter(
      static_cast<double>(points) * 1e-3 * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

void BM_Halton(benchmark::State& state) {
  const auto n = static_cast<std::uint64_t>(state.range(0));
  for (auto _ : state) {
    for (std::uint64_t i = 0; i < n; ++i) benchmark::DoNotOptimize(ls::halton(i));
  }
  setPointsPerMs(state, n);
}
BENCHMARK(BM_Halton)->Arg(216)->Arg(4096);

// Large indices: radical inverses with more digits (2^32 .. 2^32 + n).
void BM_HaltonLargeIndex(benchmark::State& state) {
  const auto n = static_cast<std::uint64_t>(state.range(0));
  const std::uint64_t base = std::uint64_t{1} << 32;
  for (auto _ : state) {
    for (std::uint64_t i = 0; i < n; ++i) benchmark::DoNotOptimize(ls::halton(base + i));
  }
  setPointsPerMs(state, n);
}
BENCHMARK(BM_HaltonLargeIndex)->Arg(4096);

void BM_SobolOwen(benchmark::State& state) {
  const auto n = static_cast<std::uint64_t>(state.range(0));
  for (auto _ : state) {
    for (std::uint64_t i = 0; i < n; ++i) benchmark::DoNotOptimize(ls::sobolOwen(i));
  }
  setPointsPerMs(state, n);
}
BENCHMARK(BM_SobolOwen)->Arg(216)->Arg(4096);

// generatePattern of the cached relaxed table (a copy plus Halton past the limit).
void BM_GenerateRelaxedCached(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  benchmark::DoNotOptimize(ls::generatePattern(ls::Pattern::HaltonRelaxed, 1));  // warm cache
  for (auto _ : state) benchmark::DoNotOptimize(ls::generatePattern(ls::Pattern::HaltonRelaxed, n));
  setPointsPerMs(state, n);
}
BENCHMARK(BM_GenerateRelaxedCached)->Arg(1944);

// Building the relaxed table from scratch (what the first HaltonRelaxed request costs).
void BM_RelaxedTableBuild(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(ls::computeRelaxedHalton());
}
BENCHMARK(BM_RelaxedTableBuild)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
