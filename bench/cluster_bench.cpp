// Clustering (brute force vs KD-tree) and angular-region builds. Run with
//   --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// and read the medians. Targets: clustering < 30 us / 300 lights, regions < 100 us for
// 200 regions x 1024 lights. Counters: clusters made, and eps after any growth (rad).
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>

#include "ls/core/angular_regions.h"
#include "ls/core/cluster.h"
#include "ls/core/mapping.h"

namespace {

// Two light fields: an overcast sky (uniform over the hemisphere, the most clusters) and a
// sunny one (70% of the lights within 8 degrees of the sun, as importance sampling puts them).
ls::LightSet makeLights(std::size_t n, bool sunny) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const glm::dvec3 sun = glm::normalize(glm::dvec3(0.4, 0.2, 0.8));
  const glm::dvec3 t = glm::normalize(glm::cross(sun, glm::dvec3(0.0, 0.0, 1.0)));
  const glm::dvec3 b = glm::cross(sun, t);
  ls::LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    glm::dvec3 d;
    if (sunny && u(rng) < 0.7) {
      const double a = 0.14 * std::sqrt(u(rng));
      const double phi = ls::kTwoPi * u(rng);
      d = std::cos(a) * sun + std::sin(a) * (std::cos(phi) * t + std::sin(phi) * b);
    } else {
      d = ls::squareToUniformHemisphere({u(rng), u(rng)});
    }
    s.push(glm::vec3(glm::normalize(d)), glm::vec3(0.01f));
  }
  return s;
}

void clusterBench(benchmark::State& state, ls::ClusterSearch search, bool sunny) {
  const ls::LightSet lights = makeLights(static_cast<std::size_t>(state.range(0)), sunny);
  const ls::ClusterOptions options{static_cast<std::size_t>(state.range(1)), 1.85, search};
  ls::ClusterResult r;
  for (auto _ : state) {
    r = ls::clusterLights(lights, options);
    benchmark::DoNotOptimize(r.lights.direction.data());
  }
  state.counters["clusters"] = static_cast<double>(r.size());
  state.counters["eps"] = r.radius;
}

void BM_ClusterBrute_Overcast(benchmark::State& s) {
  clusterBench(s, ls::ClusterSearch::BruteForce, false);
}
void BM_ClusterKdTree_Overcast(benchmark::State& s) {
  clusterBench(s, ls::ClusterSearch::KdTree, false);
}
void BM_ClusterBrute_Sunny(benchmark::State& s) {
  clusterBench(s, ls::ClusterSearch::BruteForce, true);
}
void BM_ClusterKdTree_Sunny(benchmark::State& s) { clusterBench(s, ls::ClusterSearch::KdTree, true); }

#define LS_CLUSTER_ARGS_GRID \
  ArgsProduct({{300, 512, 1024, 2048}, {64, 128, 256, 512}})
#define LS_CLUSTER_ARGS \
  Args({300, 64})->Args({1024, 64})->Args({1024, 256})->Args({4096, 256})->Args({16384, 256})->Args({3000,256})->Args({8192,1024})
BENCHMARK(BM_ClusterBrute_Overcast)->LS_CLUSTER_ARGS;
BENCHMARK(BM_ClusterKdTree_Overcast)->LS_CLUSTER_ARGS;
BENCHMARK(BM_ClusterBrute_Sunny)->LS_CLUSTER_ARGS;
BENCHMARK(BM_ClusterKdTree_Sunny)->LS_CLUSTER_ARGS;
// The grid behind kdTreeThreshold (overcast: the most clusters per light).
BENCHMARK(BM_ClusterBrute_Overcast)->Name("Grid/Brute")->LS_CLUSTER_ARGS_GRID;
BENCHMARK(BM_ClusterKdTree_Overcast)->Name("Grid/KdTree")->LS_CLUSTER_ARGS_GRID;

// Worst case for the budget: N directions spread evenly over the whole sphere (or hemisphere,
// as a relaxed pattern gives under a uniform sky), so the first
// pass makes more than Q clusters and eps grows (counter "eps" shows by how much).
void BM_ClusterGrowth_FibonacciSphere(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const bool hemisphere = state.range(2) != 0;
  const std::vector<glm::vec3> dirs = ls::sphericalFibonacci(hemisphere ? 2 * n : n);
  ls::LightSet lights;
  for (const glm::vec3& d : dirs) {
    if (!hemisphere || d.z > 0.0f) lights.push(d, glm::vec3(0.01f));
  }
  const ls::ClusterOptions options{static_cast<std::size_t>(state.range(1)), 1.85,
                                   ls::ClusterSearch::Auto};
  ls::ClusterResult r;
  for (auto _ : state) {
    r = ls::clusterLights(lights, options);
    benchmark::DoNotOptimize(r.lights.direction.data());
  }
  state.counters["clusters"] = static_cast<double>(r.size());
  state.counters["eps"] = r.radius;
}
BENCHMARK(BM_ClusterGrowth_FibonacciSphere)
    ->ArgsProduct({{300, 1024}, {64}, {0, 1}})
    ->ArgNames({"n", "Q", "hemisphere"});

// Per-frame region lists: K regions x N lights.
void BM_RegionLights(benchmark::State& state) {
  const ls::AngularRegions regions({static_cast<std::size_t>(state.range(0)), 32});
  const ls::LightSet lights = makeLights(static_cast<std::size_t>(state.range(1)), false);
  ls::RegionLights lists;
  for (auto _ : state) {
    ls::buildRegionLights(regions, lights, lists);
    benchmark::DoNotOptimize(lists.indices.data());
  }
  state.counters["entries"] = static_cast<double>(lists.offsets.back());
  state.counters["beta_deg"] = regions.beta() * 180.0 / ls::kPi;
}
BENCHMARK(BM_RegionLights)->Args({200, 1024})->Args({200, 300});

void BM_RegionLightsPortable(benchmark::State& state) {
  const ls::AngularRegions regions({static_cast<std::size_t>(state.range(0)), 32});
  const ls::LightSet lights = makeLights(static_cast<std::size_t>(state.range(1)), false);
  ls::RegionLights lists;
  for (auto _ : state) {
    ls::buildRegionLightsPortable(regions, lights, lists);
    benchmark::DoNotOptimize(lists.indices.data());
  }
  state.counters["entries"] = static_cast<double>(lists.offsets.back());
}
BENCHMARK(BM_RegionLightsPortable)->Args({200, 1024});

// Glossy query: the lights within gamma/2 of one reflection direction.
void BM_LightsWithinCone(benchmark::State& state) {
  const ls::LightSet lights = makeLights(1024, false);
  std::vector<std::uint32_t> out;
  for (auto _ : state) {
    ls::lightsWithinCone(lights, glm::vec3(0.0f, 0.6f, 0.8f), 0.5, out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_LightsWithinCone);

// Building the table once per K (not per frame).
void BM_RegionTableBuild(benchmark::State& state) {
  for (auto _ : state) {
    const ls::AngularRegions regions({200, static_cast<int>(state.range(0))});
    benchmark::DoNotOptimize(regions.radius());
  }
}
BENCHMARK(BM_RegionTableBuild)->Arg(32)->Unit(benchmark::kMillisecond);

// Table lookups normal -> region.
void BM_RegionOf(benchmark::State& state) {
  const ls::AngularRegions regions;
  const ls::LightSet normals = makeLights(4096, false);
  std::uint32_t acc = 0;
  for (auto _ : state) {
    for (const glm::vec3& n : normals.direction) acc += regions.regionOf(n);
    benchmark::DoNotOptimize(acc);
  }
  state.SetItemsProcessed(state.iterations() * 4096);
}
BENCHMARK(BM_RegionOf);

}  // namespace

BENCHMARK_MAIN();
