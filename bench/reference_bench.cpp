// Median cut and the reference quadratures on a procedural 360 x 90 sky (sun, sky gradient,
// ground-bright horizon): time next to the error each light count gives.
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>

#include "ls/core/mapping.h"
#include "ls/core/median_cut.h"
#include "ls/core/reference.h"

namespace {

// A sky: blue gradient brightening to the horizon plus a small, 1e4 times brighter sun.
ls::PolarMap proceduralSky() {
  ls::PolarMap map(ls::kDefaultPolarWidth, ls::kDefaultPolarHeight);
  const glm::dvec3 sun = glm::normalize(glm::dvec3(0.6, 0.3, 0.75));
  for (int i = 0; i < map.height; ++i) {
    for (int j = 0; j < map.width; ++j) {
      const glm::dvec3 w = ls::polarToDirection({j + 0.5, i + 0.5}, map.width, map.height);
      const double horizon = 1.0 + 2.0 * std::pow(1.0 - w.z, 4.0);
      const double s = glm::dot(w, sun) > std::cos(0.02) ? 2e4 : 0.0;
      float* c = map.cell(j, i);
      c[0] = static_cast<float>(0.3 * horizon + s);
      c[1] = static_cast<float>(0.5 * horizon + s);
      c[2] = static_cast<float>(1.0 * horizon + 0.9 * s);
    }
  }
  return map;
}

const ls::PolarMap& sky() {
  static const ls::PolarMap map = proceduralSky();
  return map;
}

// SAT build plus one cut of N lights; reports the diffuse and shadow errors of the cut.
void BM_MedianCut(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  ls::LightSet lights;
  for (auto _ : state) {
    const ls::MedianCut mc(sky());
    lights = mc.cut(n);
    benchmark::DoNotOptimize(lights.rgb.data());
  }
  static const ls::IrradianceReference ref(sky());
  static const std::vector<glm::dvec3> normals = ls::referenceNormals(256);
  static const ls::ShadowScene scene;
  static const std::vector<glm::dvec3> shadow = ls::shadowReference(sky(), scene);
  state.counters["lights"] = static_cast<double>(lights.size());
  state.counters["diffuse_err"] = ls::diffuseError(lights, ref, normals);
  state.counters["shadow_err"] = ls::relativeRmse(ls::shadowEstimate(lights, scene), shadow);
}
BENCHMARK(BM_MedianCut)->Arg(16)->Arg(72)->Arg(256)->Arg(1024)->Unit(benchmark::kMicrosecond);

// The cut alone from prebuilt tables.
void BM_MedianCutOnly(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const ls::MedianCut mc(sky());
  for (auto _ : state) {
    ls::LightSet lights = mc.cut(n);
    benchmark::DoNotOptimize(lights.rgb.data());
  }
}
BENCHMARK(BM_MedianCutOnly)->Arg(16)->Arg(72)->Arg(256)->Arg(1024)->Unit(benchmark::kMicrosecond);

void BM_IrradianceReferenceBuild(benchmark::State& state) {
  for (auto _ : state) {
    const ls::IrradianceReference ref(sky());
    benchmark::DoNotOptimize(&ref);
  }
}
BENCHMARK(BM_IrradianceReferenceBuild)->Unit(benchmark::kMicrosecond);

// E(n) at the 256 reference normals.
void BM_IrradianceReference256(benchmark::State& state) {
  const ls::IrradianceReference ref(sky());
  const std::vector<glm::dvec3> normals = ls::referenceNormals(256);
  for (auto _ : state) {
    glm::dvec3 sum(0.0);
    for (const glm::dvec3& n : normals) sum += ref.irradiance(n);
    benchmark::DoNotOptimize(sum);
  }
}
BENCHMARK(BM_IrradianceReference256)->Unit(benchmark::kMillisecond);

// The shadow reference at the default 24 x 24 plane points.
void BM_ShadowReference24(benchmark::State& state) {
  const ls::ShadowScene scene;
  for (auto _ : state) {
    std::vector<glm::dvec3> e = ls::shadowReference(sky(), scene);
    benchmark::DoNotOptimize(e.data());
  }
}
BENCHMARK(BM_ShadowReference24)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
