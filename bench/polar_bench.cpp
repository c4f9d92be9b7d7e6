// PolarMap conversion and power (common/core/src/polar_map.cpp), and loading a bundled map.
// Every case reports the relative power error next to its time.
#include <algorithm>
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>

#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"
#include "ls/io/image_io.h"

namespace {

ls::Image randomEquirect(int w, int h) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> U(std::log(1e-3), std::log(1e5));
  ls::Image img{w, h, std::vector<float>(3 * static_cast<std::size_t>(w) * h)};
  for (float& v : img.rgb) v = static_cast<float>(std::exp(U(rng)));
  return img;
}

/// Upper-hemisphere green-channel power of an equirect map, (2pi/W)(cos ta - cos min(tb, pi/2)).
double upperPower(const ls::Image& img) {
  double p = 0.0;
  for (int v = 0; v < img.height; ++v) {
    const double ta = ls::kPi * v / img.height;
    const double tb = std::min(ls::kPi * (v + 1) / img.height, ls::kHalfPi);
    if (tb <= ta) break;
    const double dw = (ls::kTwoPi / img.width) * (std::cos(ta) - std::cos(tb));
    for (int u = 0; u < img.width; ++u) p += static_cast<double>(img.pixel(u, v)[1]) * dw;
  }
  return p;
}

void BM_PolarFromEquirect(benchmark::State& state) {
  const ls::Image img =
      randomEquirect(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  ls::PolarMap m;
  for (auto _ : state) {
    m = ls::polarFromEquirect(img, 360, 90);
    benchmark::DoNotOptimize(m.rgb.data());
  }
  state.counters["power_rel_err"] = std::abs(ls::totalPower(m).y / upperPower(img) - 1.0);
  state.counters["src_Mpx/s"] = benchmark::Counter(
      static_cast<double>(img.width) * img.height * 1e-6 * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PolarFromEquirect)
    ->Args({512, 256})
    ->Args({1024, 512})
    ->Args({4096, 2048})
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(7)
    ->ReportAggregatesOnly(true);

void BM_TotalPower(benchmark::State& state) {
  const ls::PolarMap m = ls::polarFromEquirect(randomEquirect(512, 256), 360, 90);
  for (auto _ : state) benchmark::DoNotOptimize(ls::totalPower(m));
}
BENCHMARK(BM_TotalPower)->Unit(benchmark::kMicrosecond)->Repetitions(7)->ReportAggregatesOnly(true);

void BM_LoadEnvironmentMap(benchmark::State& state) {
  const std::string path = std::string(LS_DATA_DIR) + "/hdri/park.exr";
  for (auto _ : state) {
    ls::Result<ls::LoadedMap> m = ls::loadEnvironmentMap(path);
    if (!m) {
      state.SkipWithError(m.error().c_str());
      break;
    }
    benchmark::DoNotOptimize(m->map.rgb.data());
  }
}
BENCHMARK(BM_LoadEnvironmentMap)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
