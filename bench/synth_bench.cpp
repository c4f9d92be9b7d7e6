// The synthetic HDR fisheye camera (server/capture/src/synth_camera.cpp): building the sample
// table once, a frame of a static scene (what `serve --source synth:MAP` renders 21 times a
// second), and a frame of an animation (Animator fine map + render), RGB16 and Mono16.
#include <cstdint>
#include <string>

#include <benchmark/benchmark.h>

#include "ls/capture/synth_camera.h"

namespace {

const std::string kPark = std::string(LS_DATA_DIR) + "/hdri/park.exr";

ls::capture::SynthCameraOptions optionsFor(const benchmark::State& state) {
  ls::capture::SynthCameraOptions o;
  const int size = static_cast<int>(state.range(0));
  o.lens = ls::capture::defaultSynthLens(size, size);
  o.color = state.range(1) != 0;
  return o;
}

void BM_SynthCameraBuild(benchmark::State& state) {
  const ls::capture::SynthCameraOptions o = optionsFor(state);
  for (auto _ : state) {
    auto cam = ls::capture::SynthCamera::open(kPark, o);
    benchmark::DoNotOptimize(cam.ok());
  }
}
BENCHMARK(BM_SynthCameraBuild)->Args({512, 1})->Args({1024, 1})->Unit(benchmark::kMillisecond);

// Frames 1, 2, 3, ... of a camera through frame(t): scene(t) + render.
void runFrames(benchmark::State& state, ls::AnimationKind kind) {
  ls::capture::SynthCameraOptions o = optionsFor(state);
  o.animation.kind = kind;
  auto cam = ls::capture::SynthCamera::open(kPark, o);
  if (!cam) {
    state.SkipWithError(cam.error().c_str());
    return;
  }
  std::uint64_t t = 1;
  for (auto _ : state) {
    ls::capture::RawFrame f = cam->frame(t++);
    benchmark::DoNotOptimize(f.data.data());
  }
  state.counters["Mpx/s"] = benchmark::Counter(
      static_cast<double>(state.range(0) * state.range(0)) * 1e-6 *
          static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

void BM_SynthStaticFrame(benchmark::State& state) { runFrames(state, ls::AnimationKind::Static); }
void BM_SynthRotateFrame(benchmark::State& state) { runFrames(state, ls::AnimationKind::Rotate); }
void BM_SynthSeamSunFrame(benchmark::State& state) { runFrames(state, ls::AnimationKind::SeamSun); }

#define LS_SYNTH_SIZES Args({512, 1})->Args({512, 0})->Args({1024, 1})->Args({1024, 0})
BENCHMARK(BM_SynthStaticFrame)->LS_SYNTH_SIZES->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SynthRotateFrame)->LS_SYNTH_SIZES->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SynthSeamSunFrame)->LS_SYNTH_SIZES->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
