// Inverse transforms (warp.h) and warp-based light sampling (lights.h): build time of each warp
// at 360 x 90, sample throughput, and sampleLights at the paper's light counts with the
// irradiance error of the result next to its time.
//
// Budgets (DESIGN.md): CDF + power < 50 us at 360 x 90; sampling >= 20 000 samples/ms.
// Run: build/bin/warp_bench --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"
#include "ls/core/warp.h"
#include "pbrt_baseline.h"

namespace {

using namespace ls;

// A sky brightening towards the horizon with a sun of 5e4 at theta 0.6 rad (no zero cells).
PolarMap benchMap() {
  PolarMap m(kDefaultPolarWidth, kDefaultPolarHeight);
  const glm::dvec3 sun = sphericalToDirection(2.0, 0.6);
  for (int i = 0; i < m.height; ++i)
    for (int j = 0; j < m.width; ++j) {
      const glm::dvec3 d = polarToDirection({j + 0.5, i + 0.5}, m.width, m.height);
      const double theta = kHalfPi * (i + 0.5) / m.height;
      double k = (0.4 + 0.6 * theta / kHalfPi) * (1.0 + 0.5 * std::cos(kTwoPi * (j + 0.5) / m.width));
      if (d.x * sun.x + d.y * sun.y + d.z * sun.z > std::cos(0.03)) k = 5e4;
      float* c = m.cell(j, i);
      c[0] = static_cast<float>(0.45 * k);
      c[1] = static_cast<float>(0.6 * k);
      c[2] = static_cast<float>(1.0 * k);
    }
  return m;
}

const PolarMap& map() {
  static const PolarMap m = benchMap();
  return m;
}

std::vector<glm::dvec2> randomPoints(std::size_t n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec2> pts(n);
  for (glm::dvec2& p : pts) p = {U(rng), U(rng)};
  return pts;
}

// Halton(2,3), local so the benchmark needs only the warps.
double radicalInverse(unsigned base, std::uint64_t i) {
  double inv = 1.0 / base, f = inv, r = 0.0;
  for (; i > 0; i /= base, f *= inv) r += f * static_cast<double>(i % base);
  return r;
}

glm::dvec3 totalRgb(const PolarMap& m) {
  glm::dvec3 sum(0.0);
  for (int i = 0; i < m.height; ++i) {
    const double c0 = std::cos(kHalfPi * i / m.height), c1 = std::cos(kHalfPi * (i + 1) / m.height);
    for (int j = 0; j < m.width; ++j) {
      const float* c = m.cell(j, i);
      sum += glm::dvec3(c[0], c[1], c[2]) * (kTwoPi / m.width) * (c0 - c1);
    }
  }
  return sum;
}

// Exact E(+z) of the piecewise-constant map: sum L (2pi/W)(sin^2 theta_{i+1} - sin^2 theta_i)/2.
double exactIrradianceY(const PolarMap& m) {
  double e = 0.0;
  for (int i = 0; i < m.height; ++i) {
    const double s0 = std::sin(kHalfPi * i / m.height), s1 = std::sin(kHalfPi * (i + 1) / m.height);
    for (int j = 0; j < m.width; ++j) {
      const float* c = m.cell(j, i);
      e += luminance(c[0], c[1], c[2]) * (kTwoPi / m.width) * 0.5 * (s1 * s1 - s0 * s0);
    }
  }
  return e;
}

template <class Warp>
void BM_Build(benchmark::State& state) {
  const PolarMap& m = map();
  for (auto _ : state) {
    Warp warp(m);
    benchmark::DoNotOptimize(warp.totalLuminance());
  }
  state.counters["ns_per_build"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * 1e-9,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Build<StandardWarp>)->Name("BuildStandard/360x90")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Build<HavranWarp>)->Name("BuildHavran/360x90")->Unit(benchmark::kMicrosecond);

// The per-frame path keeps one warp and rebuilds it: no allocation.
template <class Warp>
void BM_Rebuild(benchmark::State& state) {
  const PolarMap& m = map();
  Warp warp(m);
  for (auto _ : state) {
    warp.rebuild(m);
    benchmark::DoNotOptimize(warp.totalLuminance());
  }
  state.counters["ns_per_build"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * 1e-9,
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Rebuild<StandardWarp>)->Name("RebuildStandard/360x90")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Rebuild<HavranWarp>)->Name("RebuildHavran/360x90")->Unit(benchmark::kMicrosecond);

template <class Warp>
void BM_Sample(benchmark::State& state) {
  const Warp warp(map());
  const std::vector<glm::dvec2> pts = randomPoints(4096);
  for (auto _ : state) {
    double acc = 0.0;
    for (const glm::dvec2& u : pts) {
      const WarpSample s = warp.sample(u);
      acc += s.direction.z + s.pdf;
    }
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * pts.size()));
  state.counters["samples_per_ms"] = benchmark::Counter(
      static_cast<double>(state.iterations() * pts.size()) * 1e-3, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Sample<StandardWarp>)->Name("SampleStandard/360x90")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sample<HavranWarp>)->Name("SampleHavran/360x90")->Unit(benchmark::kMicrosecond);

// The batched path (sampleBatch) over the same points.
template <class Warp>
void BM_SampleBatch(benchmark::State& state) {
  const Warp warp(map());
  const std::vector<glm::dvec2> pts = randomPoints(4096);
  std::vector<WarpSample> out(pts.size());
  for (auto _ : state) {
    warp.sampleBatch(pts, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * pts.size()));
  state.counters["samples_per_ms"] = benchmark::Counter(
      static_cast<double>(state.iterations() * pts.size()) * 1e-3, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SampleBatch<StandardWarp>)
    ->Name("SampleBatchStandard/360x90")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SampleBatch<HavranWarp>)
    ->Name("SampleBatchHavran/360x90")->Unit(benchmark::kMicrosecond);

// A real-map-like sky: smooth gradient, value noise clouds over two octaves, a dark ground
// band near the horizon and a sun of 1e5 (dynamic range ~1e6), no zero cells.
PolarMap realLikeMap() {
  PolarMap m(kDefaultPolarWidth, kDefaultPolarHeight);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> coarse(24 * 8), fine(96 * 24);
  for (double& v : coarse) v = U(rng);
  for (double& v : fine) v = U(rng);
  const glm::dvec3 sun = sphericalToDirection(4.1, 0.9);
  for (int i = 0; i < m.height; ++i)
    for (int j = 0; j < m.width; ++j) {
      const glm::dvec3 d = polarToDirection({j + 0.5, i + 0.5}, m.width, m.height);
      const double cloud = coarse[(j * 24 / m.width) + 24 * (i * 8 / m.height)] +
                           0.5 * fine[(j * 96 / m.width) + 96 * (i * 24 / m.height)];
      double k = (0.3 + 0.7 * i / m.height) * (0.2 + 2.0 * cloud * cloud);
      if (i > m.height - 6) k *= 0.05;  // ground
      const double c = d.x * sun.x + d.y * sun.y + d.z * sun.z;
      if (c > std::cos(0.02)) k = 1e5;
      else if (c > std::cos(0.15)) k += 50.0 * (c - std::cos(0.15)) / (1.0 - std::cos(0.15));
      float* px = m.cell(j, i);
      px[0] = static_cast<float>(0.9 * k);
      px[1] = static_cast<float>(1.0 * k);
      px[2] = static_cast<float>(1.1 * k);
    }
  return m;
}

template <class Warp>
void BM_SampleRealLike(benchmark::State& state) {
  static const PolarMap m = realLikeMap();
  const Warp warp(m);
  const std::vector<glm::dvec2> pts = randomPoints(4096);
  for (auto _ : state) {
    double acc = 0.0;
    for (const glm::dvec2& u : pts) {
      const WarpSample s = warp.sample(u);
      acc += s.direction.z + s.pdf;
    }
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * pts.size()));
  state.counters["samples_per_ms"] = benchmark::Counter(
      static_cast<double>(state.iterations() * pts.size()) * 1e-3, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SampleRealLike<StandardWarp>)
    ->Name("SampleStandard/realLike360x90")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SampleRealLike<HavranWarp>)
    ->Name("SampleHavran/realLike360x90")->Unit(benchmark::kMicrosecond);

// sampleLights alone (the warp built once), 1024 Halton points.
template <class Warp>
void BM_SampleLights(benchmark::State& state) {
  const PolarMap& m = map();
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  std::vector<glm::dvec2> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = {radicalInverse(2, i), radicalInverse(3, i)};
  const glm::dvec3 total = totalRgb(m);
  const Warp warp(m);
  for (auto _ : state) {
    LightSet set = sampleLights(warp, pts, total);
    benchmark::DoNotOptimize(set.rgb.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_SampleLights<StandardWarp>)
    ->Name("LightsStandard/360x90")->Arg(1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SampleLights<HavranWarp>)
    ->Name("LightsHavran/360x90")->Arg(1024)->Unit(benchmark::kMicrosecond);

template <class Warp>
void BM_Invert(benchmark::State& state) {
  const Warp warp(map());
  std::vector<glm::dvec3> dirs;
  for (const glm::dvec2& u : randomPoints(4096)) dirs.push_back(warp.sample(u).direction);
  for (auto _ : state) {
    double acc = 0.0;
    for (const glm::dvec3& w : dirs) acc += warp.invert(w).x;
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * dirs.size()));
}
BENCHMARK(BM_Invert<StandardWarp>)->Name("InvertStandard/360x90")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Invert<HavranWarp>)->Name("InvertHavran/360x90")->Unit(benchmark::kMicrosecond);

// The per-frame path: rebuild the frame's warp, then N lights; irradiance error at +z reported.
template <class Warp>
void BM_BuildAndSampleLights(benchmark::State& state) {
  const PolarMap& m = map();
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  std::vector<glm::dvec2> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = {radicalInverse(2, i), radicalInverse(3, i)};
  const glm::dvec3 total = totalRgb(m);
  LightSet set;
  Warp warp(m);
  for (auto _ : state) {
    warp.rebuild(m);
    set = sampleLights(warp, pts, total);
    benchmark::DoNotOptimize(set.rgb.data());
  }
  const glm::dvec3 e = irradiance(set, {0.0, 0.0, 1.0});
  const double exact = exactIrradianceY(m);
  state.counters["irradiance_rel_err"] = std::abs(luminance(e.x, e.y, e.z) - exact) / exact;
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_BuildAndSampleLights<StandardWarp>)
    ->Name("FrameStandard/360x90")->Arg(72)->Arg(216)->Arg(1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BuildAndSampleLights<HavranWarp>)
    ->Name("FrameHavran/360x90")->Arg(72)->Arg(216)->Arg(1024)->Unit(benchmark::kMicrosecond);

// The speed bar: a pbrt-v4-style PiecewiseConstant2D (pbrt_baseline.h) on the same map and
// points, per frame rebuilt and sampled into reused storage (direction and f / pdf per light).
template <class Real>
void BM_BaselineFrame(benchmark::State& state) {
  const PolarMap& m = map();
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  std::vector<glm::dvec2> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = {radicalInverse(2, i), radicalInverse(3, i)};
  LightSet set;
  ls::bench::PiecewiseConstant2DBaseline<Real> dist;
  dist.rebuild(m);
  for (auto _ : state) {
    dist.rebuild(m);
    dist.sampleLights(pts, set);
    benchmark::DoNotOptimize(set.rgb.data());
    benchmark::ClobberMemory();
  }
  const glm::dvec3 e = irradiance(set, {0.0, 0.0, 1.0});
  const double exact = exactIrradianceY(m);
  state.counters["irradiance_rel_err"] = std::abs(luminance(e.x, e.y, e.z) - exact) / exact;
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_BaselineFrame<float>)
    ->Name("FramePbrtBaseline/360x90")->Arg(72)->Arg(216)->Arg(1024)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BaselineFrame<double>)
    ->Name("FramePbrtBaselineDouble/360x90")->Arg(72)->Arg(216)->Arg(1024)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
