// The synthetic HDR fisheye camera (server/capture/src/synth_camera.cpp): building the sample
// table once, rendering a frame, and a frame of an animation (scene + render).
#include <string>

#include <benchmark/benchmark.h>

#include "ls/capture/synth_camera.h"

namespace {

const std::string kPark = std::string(LS_DATA_DIR) + "/hdri/park.exr";

ls::capture::SynthCameraOptions optionsFor(int size) {
  ls::capture::SynthCameraOptions o;
  o.lens = ls::capture::defaultSynthLens(size, size);
  return o;
}

void BM_SynthCameraBuild(benchmark::State& state) {
  const ls::capture::SynthCameraOptions o = optionsFor(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto cam = ls::capture::SynthCamera::open(kPark, o);
    benchmark::DoNotOptimize(cam.ok());
  }
}
BENCHMARK(BM_SynthCameraBuild)->Arg(512)->Arg(1024)->Unit(benchmark::kMillisecond);

void BM_SynthFrame(benchmark::State& state) {
  ls::capture::SynthCameraOptions o = optionsFor(static_cast<int>(state.range(0)));
  o.color = state.range(1) != 0;
  auto cam = ls::capture::SynthCamera::open(kPark, o);
  if (!cam) {
    state.SkipWithError(cam.error().c_str());
    return;
  }
  const ls::PolarMap scene = cam->scene(0);
  std::uint64_t t = 0;
  for (auto _ : state) {
    ls::capture::RawFrame f = cam->render(scene, t++);
    benchmark::DoNotOptimize(f.data.data());
  }
  state.counters["Mpx/s"] = benchmark::Counter(
      static_cast<double>(state.range(0) * state.range(0)) * 1e-6 *
          static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SynthFrame)->Args({1024, 1})->Args({1024, 0})->Unit(benchmark::kMillisecond);

void BM_SynthAnimatedFrame(benchmark::State& state) {
  ls::capture::SynthCameraOptions o = optionsFor(1024);
  o.animation.kind = ls::AnimationKind::SeamSun;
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
}
BENCHMARK(BM_SynthAnimatedFrame)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
