// Camera -> socket: one frame from a source in memory to its messages in a sink, through the
// StreamServer's step (calibration + unwarp, FrameProcessor, StreamWriter), 1 Mpx Mono16 and
// RGB16 at 72 / 216 / 1024 lights. The design's budget: < 2 ms for 1024 lights on one core.
// Stages are reported as counters (medians of the server's own per-frame times).
#include <cstdint>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "ls/capture/synth_camera.h"
#include "ls/stream/stream_server.h"

namespace {

const std::string kPark = std::string(LS_DATA_DIR) + "/hdri/park.exr";

// A camera whose frame is already in memory: next() hands out a copy of one rendered frame with
// the next timestamp (a camera's driver hands out its buffer; the copy is that hand-over).
class MemorySource final : public ls::capture::FrameSource {
 public:
  explicit MemorySource(ls::capture::RawFrame frame) : frame_(std::move(frame)) {}
  ls::Result<std::optional<ls::capture::RawFrame>> next() override {
    ls::capture::RawFrame f = frame_;
    f.sequence = ++sequence_;
    f.capture_time_ns = sequence_ * 47'619'048ull;
    return std::optional<ls::capture::RawFrame>(std::move(f));
  }
  std::string describe() const override { return "memory"; }
  ls::capture::SourceStats stats() const override { return {}; }
  double fps() const override { return 21.0; }

 private:
  ls::capture::RawFrame frame_;
  std::uint64_t sequence_ = 0;
};

// Keeps only the byte count (a socket would not keep the messages either).
class CountingSink final : public ls::wire::MessageSink {
 public:
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t) override {
    bytes += topic.size() + payload.size();
    ++messages;
    return true;
  }
  std::uint64_t bytes = 0, messages = 0;
};

void BM_CameraToSink(benchmark::State& state) {
  ls::capture::SynthCameraOptions o;
  o.lens = ls::capture::defaultSynthLens(1024, 1024);
  o.color = state.range(1) != 0;
  auto cam = ls::capture::SynthCamera::open(kPark, o);
  if (!cam) {
    state.SkipWithError(cam.error().c_str());
    return;
  }
  auto pipeline = ls::capture::CapturePipeline::open(
      std::make_unique<MemorySource>(cam->frame(1)), cam->lens(), cam->response());
  if (!pipeline) {
    state.SkipWithError(pipeline.error().c_str());
    return;
  }
  ls::stream::StreamServerOptions so;
  so.processing.sample = {static_cast<std::size_t>(state.range(0)), ls::Method::Havran,
                          ls::Pattern::HaltonRelaxed};
  so.processing.filter.kind = ls::FilterKind::PaperFir21Hz;
  so.pace = false;
  so.logStats = false;
  CountingSink sink;
  ls::stream::StreamServer server(pipeline.value(), sink, so);
  for (int k = 0; k < 3; ++k) (void)server.step();  // warm-up
  const std::uint64_t bytes0 = sink.bytes;
  for (auto _ : state) {
    ls::Result<bool> more = server.step();
    if (!more || !more.value()) {
      state.SkipWithError("no frame");
      return;
    }
  }
  state.counters["bytes/frame"] =
      static_cast<double>(sink.bytes - bytes0) / static_cast<double>(state.iterations());
  const ls::capture::PipelineStats& ps = pipeline->stats();
  state.counters["calib+unwarp ms"] = ps.calibrateMs / static_cast<double>(ps.frames);
}
BENCHMARK(BM_CameraToSink)
    ->ArgNames({"lights", "rgb"})
    ->ArgsProduct({{72, 216, 1024}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
