// Frame time of the GL renderer (ls_render) at 640 x 480, headless EGL (llvmpipe here, the
// NVIDIA EGL device on a GPU machine): lights 16 / 72 / 216 / 1024 x shadow maps 0 / 16 / 72 /
// 216, with and without region culling (paper 4.1) and, where S < N, with lights beyond S
// unshadowed or clustered onto the S maps (paper 4.3). The built-in scene (bunny, glossy
// sphere, ground), a glossy set H of min(64, max(8, N/4)) lights (forced), Reinhard tone
// mapping; a frame is render() plus glFinish (shadow pass, lighting, log-average read back,
// tone mapping).
//
// Run (medians of repetitions on a GPU):
//   build/bench/render_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// On llvmpipe a frame takes seconds: --benchmark_min_time=0.01 times one frame per case (after
// one warm frame), about 5 minutes for the grid on 2 cores.
// Arguments: lights, shadow maps, culling (0/1), cluster (0/1), L/H sets (0/1). Counters: gpu_ms (the GL
// timer query of an earlier frame; llvmpipe's is the CPU time of its threads), maps (layers
// drawn), region_lights (mean lights per region list), fps.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>

#include "ls/core/lights.h"
#include "ls/core/polar_map.h"
#include "ls/render/context.h"
#include "ls/render/renderer.h"
#include "ls/render/scene.h"

namespace {

constexpr double kPi = 3.14159265358979323846;

// A blue sky with a 3-degree sun holding about half the power, importance-sampled into n
// ordered equal-luminance lights (as a stream frame of an outdoor scene is).
ls::LightSet skyLights(std::size_t n) {
  ls::PolarMap map(360, 90);
  const glm::dvec3 sun(std::sin(kPi / 4) * std::cos(kPi / 3), std::sin(kPi / 4) * std::sin(kPi / 3),
                       std::cos(kPi / 4));
  for (int i = 0; i < map.height; ++i) {
    const double theta = (i + 0.5) * (kPi / 2) / map.height;
    for (int j = 0; j < map.width; ++j) {
      const double phi = (j + 0.5) * 2 * kPi / map.width;
      const glm::dvec3 d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      const double sky = 0.4 + 0.6 * std::cos(theta);
      const bool inSun = glm::dot(d, sun) > std::cos(3.0 * kPi / 180.0);
      float* c = map.cell(j, i);
      c[0] = static_cast<float>(0.35 * sky + (inSun ? 300.0 : 0.0));
      c[1] = static_cast<float>(0.5 * sky + (inSun ? 280.0 : 0.0));
      c[2] = static_cast<float>(0.8 * sky + (inSun ? 240.0 : 0.0));
    }
  }
  ls::SampleOptions o;
  o.count = n;
  return ls::sampleLights(map, o).lights;
}

// One context and renderer for the whole run (context creation is not what is measured).
struct Fixture {
  std::unique_ptr<ls::render::GlContext> context;
  std::unique_ptr<ls::render::Renderer> renderer;
};

Fixture* fixture() {
  static Fixture* f = [] {
    auto* x = new Fixture;
    ls::render::ContextOptions o;
    o.headless = true;
    o.width = 640;
    o.height = 480;
    auto c = ls::render::GlContext::create(o);
    if (!c.ok()) {
      std::fprintf(stderr, "render_bench: %s\n", c.error().c_str());
      return x;
    }
    x->context = std::move(c.value());
    auto r = ls::render::Renderer::create(*x->context, ls::render::Scene::builtIn({}));
    if (!r.ok()) {
      std::fprintf(stderr, "render_bench: %s\n", r.error().c_str());
      return x;
    }
    x->renderer = std::move(r.value());
    std::fprintf(stderr, "render_bench: %s, %s\n", x->context->rendererName().c_str(),
                 x->context->platform().c_str());
    return x;
  }();
  return f;
}

void BM_Frame(benchmark::State& state) {
  Fixture* f = fixture();
  if (!f->renderer) {
    state.SkipWithError("no GL context");
    return;
  }
  ls::render::Renderer& r = *f->renderer;
  r.setLights(skyLights(static_cast<std::size_t>(state.range(0))));
  ls::render::RenderSettings s;
  s.shadowMaps = static_cast<std::size_t>(state.range(1));
  s.regionCulling = state.range(2) != 0;
  s.clusterUnshadowed = state.range(3) != 0;
  // lh = 1: a glossy set H of min(64, max(8, N/4)) lights, forced (the rule of RenderSettings
  // would choose none here); lh = 0: the lobe over every light, in the diffuse loop.
  s.glossySets = state.range(4) != 0;
  if (s.glossySets) {
    s.glossyHigh = std::min<std::size_t>(
        64, std::max<std::size_t>(8, static_cast<std::size_t>(state.range(0)) / 4));
  }
  r.render(s);  // warm: buffers, shadow layers, region table
  r.finish();
  double gpu = -1;
  for (auto _ : state) {
    const ls::render::FrameTiming t = r.render(s);
    r.finish();
    gpu = t.gpuMs;
  }
  const ls::render::FrameInfo& info = r.lastFrame();
  state.counters["gpu_ms"] = gpu;
  state.counters["maps"] = static_cast<double>(info.shadowMaps);
  state.counters["region_lights"] = static_cast<double>(info.meanRegionLights);
  state.counters["fps"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
  if (f->context->glErrors() != 0) state.SkipWithError("GL errors");
}

// Lights x shadow maps (S <= N; S > N is the same frame as S = N) x culling; clustering only
// where it changes the frame (0 < S < N).
void frameArgs(benchmark::internal::Benchmark* b) {
  for (int n : {16, 72, 216, 1024}) {
    for (int s : {0, 16, 72, 216}) {
      if (s > n) continue;
      for (int cull : {0, 1}) {
        b->Args({n, s, cull, 0, 1});
        if (s > 0 && s < n) b->Args({n, s, cull, 1, 1});
      }
    }
  }
}

BENCHMARK(BM_Frame)
    ->Apply(frameArgs)
    ->ArgNames({"lights", "maps", "cull", "cluster", "lh"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The glossy L/H sets' gain (paper 4.2): the lobe over all N lights instead of n_H, no maps.
BENCHMARK(BM_Frame)
    ->Args({216, 0, 0, 0, 0})
    ->Args({1024, 0, 0, 0, 0})
    ->ArgNames({"lights", "maps", "cull", "cluster", "lh"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Issue 19: the frame of a stream as the node sees it, the list set before every frame (a
// stream delivers one per frame): steady (the same list every frame) or moving (every light
// turned 0.25 degrees about the zenith per frame, more than the half-texel threshold of 512^2
// maps, so every map wants redrawing), with the shadow cache (cache = 1: the default budget of
// 8 redraws per frame) or without (cache = 0: every map and the light preparation every frame,
// as the renderer did before the cache). Default settings otherwise (clustered maps beyond S).
// Counters: redrawn (maps the last frame drew), stale (maps waiting), prepared (0/1).
void BM_StreamFrame(benchmark::State& state) {
  Fixture* f = fixture();
  if (!f->renderer) {
    state.SkipWithError("no GL context");
    return;
  }
  ls::render::Renderer& r = *f->renderer;
  const ls::LightSet base = skyLights(static_cast<std::size_t>(state.range(0)));
  ls::render::RenderSettings s;
  s.shadowMaps = static_cast<std::size_t>(state.range(1));
  s.cacheShadows = state.range(2) != 0;
  const bool moving = state.range(3) != 0;
  ls::LightSet l = base;
  double turn = 0.0;
  const auto next = [&] {
    if (!moving) return;
    turn += 0.25 * kPi / 180.0;
    const float c = static_cast<float>(std::cos(turn)), sn = static_cast<float>(std::sin(turn));
    for (std::size_t i = 0; i < l.size(); ++i) {
      const glm::vec3& d = base.direction[i];
      l.direction[i] = glm::vec3(c * d.x - sn * d.y, sn * d.x + c * d.y, d.z);
    }
  };
  r.setLights(l);
  r.render(s);  // warm: every map drawn once
  r.finish();
  double redrawn = 0, stale = 0, prepared = 0;
  for (auto _ : state) {
    next();
    r.setLights(l);
    r.render(s);
    r.finish();
    const ls::render::FrameInfo& info = r.lastFrame();
    redrawn += static_cast<double>(info.shadowRedrawn);
    stale = static_cast<double>(info.shadowStale);
    prepared += info.prepared ? 1.0 : 0.0;
  }
  const double frames = static_cast<double>(state.iterations());
  state.counters["redrawn"] = redrawn / frames;
  state.counters["stale"] = stale;
  state.counters["prepared"] = prepared / frames;
  state.counters["maps"] = static_cast<double>(r.lastFrame().shadowMaps);
  state.counters["fps"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
  if (f->context->glErrors() != 0) state.SkipWithError("GL errors");
}

void streamArgs(benchmark::internal::Benchmark* b) {
  for (int moving : {0, 1}) {
    for (int n : {72, 216}) {
      for (int maps : {0, 16, 72}) {
        for (int cache : {0, 1}) {
          if (maps == 0 && cache == 0) continue;  // no maps: the cache changes nothing
          b->Args({n, maps, cache, moving});
        }
      }
    }
  }
}

BENCHMARK(BM_StreamFrame)
    ->Apply(streamArgs)
    ->ArgNames({"lights", "maps", "cache", "moving"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
