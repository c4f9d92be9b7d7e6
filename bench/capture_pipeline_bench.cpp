// CapturePipeline::next (server/capture/src/pipeline.cpp) per frame: checks, the black /
// saturated count, the fused calibrate + unwarp pass and the exposure rescale, on a 1 Mpx
// frame of the synthetic camera (park.exr, 12-bit log codes), Mono16 and RGB16. The source
// hands out a stored frame the way a camera source does: Allocating copies it into a new
// RawFrame per frame (what next() does), InPlace copies it into the pipeline's reused frame
// (nextInto, as the Aravis source does) and the pipeline unwarps into the caller's map.
// The unwarp alone (unwarp_bench) is the floor.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "ls/capture/pipeline.h"
#include "ls/capture/synth_camera.h"

namespace {

using namespace ls::capture;

/// One camera frame replayed forever; every call copies it out, as a camera source copies
/// its buffer. The exposure alternates so that the rescale runs.
class ReplaySource final : public FrameSource {
 public:
  explicit ReplaySource(RawFrame frame) : frame_(std::move(frame)) {}
  ls::Result<std::optional<RawFrame>> next() override {
    RawFrame f = frame_;  // a new vector per frame
    stamp(f);
    return std::optional<RawFrame>(std::move(f));
  }
  ls::Result<Delivery> nextInto(RawFrame& out) override {
    out.width = frame_.width;
    out.height = frame_.height;
    out.format = frame_.format;
    out.bitDepth = frame_.bitDepth;
    out.data.resize(frame_.data.size());  // same size each frame: storage reused
    std::memcpy(out.data.data(), frame_.data.data(), frame_.data.size());
    stamp(out);
    return Delivery::Frame;
  }
  std::string describe() const override { return "replay"; }
  SourceStats stats() const override { return {}; }
  double fps() const override { return 0.0; }

 private:
  void stamp(RawFrame& f) {
    f.sequence = n_++;
    f.exposure_us = (f.sequence & 1u) != 0 ? 2000.0 : 1000.0;
  }
  RawFrame frame_;
  std::uint64_t n_ = 0;
};

struct Setup {
  std::optional<SynthCamera> camera;
  RawFrame frame;
};

const Setup& setupOf(bool color) {
  static Setup mono, rgb;
  Setup& s = color ? rgb : mono;
  if (!s.camera) {
    SynthCameraOptions o;  // 1024 x 1024, 12-bit log codes
    o.color = color;
    auto cam = SynthCamera::open(std::string(LS_DATA_DIR) + "/hdri/park.exr", o);
    if (!cam) throw std::runtime_error(cam.error());
    s.camera = std::move(cam.value());
    s.frame = s.camera->frame(0);
  }
  return s;
}

CapturePipeline pipelineOf(bool color) {
  const Setup& s = setupOf(color);
  auto p = CapturePipeline::open(std::make_unique<ReplaySource>(s.frame), s.camera->lens(),
                                 s.camera->response());
  if (!p) throw std::runtime_error(p.error());
  return std::move(p.value());
}

/// The pipeline's own split (what serve reports): time in the source's next(), and in checks +
/// calibrate + unwarp + rescale, microseconds per frame.
void report(benchmark::State& state, const CapturePipeline& p) {
  const PipelineStats& s = p.stats();
  const double n = static_cast<double>(std::max<std::uint64_t>(1, s.frames));
  state.counters["capture_us"] = 1e3 * s.captureMs / n;
  state.counters["calibrate_us"] = 1e3 * s.calibrateMs / n;
  state.SetLabel(state.range(0) != 0 ? "RGB16 1 Mpx" : "Mono16 1 Mpx");
}

void BM_PipelineNextAllocating(benchmark::State& state) {
  CapturePipeline p = pipelineOf(state.range(0) != 0);
  for (auto _ : state) {
    std::optional<CapturedFrame> f = p.next();
    benchmark::DoNotOptimize(f->map.rgb.data());
  }
  report(state, p);
}
BENCHMARK(BM_PipelineNextAllocating)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_PipelineNextInPlace(benchmark::State& state) {
  CapturePipeline p = pipelineOf(state.range(0) != 0);
  CapturedFrame f;
  for (auto _ : state) {
    if (!p.next(f)) state.SkipWithError("pipeline ended");
    benchmark::DoNotOptimize(f.map.rgb.data());
  }
  report(state, p);
}
BENCHMARK(BM_PipelineNextInPlace)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

/// The unwarp alone into a reused map: the floor of the per-frame cost.
void BM_UnwarpOnly(benchmark::State& state) {
  const Setup& s = setupOf(state.range(0) != 0);
  const Unwarper u(s.camera->lens());
  ls::PolarMap map;
  for (auto _ : state) {
    if (!u.unwarpInto(s.frame, s.camera->response(), map)) state.SkipWithError("unwarp failed");
    benchmark::DoNotOptimize(map.rgb.data());
  }
  state.SetLabel(state.range(0) != 0 ? "RGB16 1 Mpx" : "Mono16 1 Mpx");
}
BENCHMARK(BM_UnwarpOnly)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
