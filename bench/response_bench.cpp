// Photometric response per frame (LUT, demosaic) and the calibration fits. Needs ls_capture
// (LS_BUILD_SERVER=ON); without it this executable has no benchmarks.
#include <benchmark/benchmark.h>

#if __has_include("ls/capture/photometric_calibration.h")
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "ls/capture/photometric_calibration.h"
#include "ls/capture/response.h"

namespace ls::capture {
namespace {

RawFrame randomFrame(int w, int h, PixelFormat f, int bits, unsigned seed) {
  RawFrame frame;
  frame.width = w;
  frame.height = h;
  frame.format = f;
  frame.bitDepth = bits;
  frame.data.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(bytesPerPixel(f)));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> code(0, (1 << bits) - 1);
  const bool wide = bytesPerPixel(f) / channelCount(f) == 2;
  const std::size_t values = frame.data.size() / (wide ? 2 : 1);
  for (std::size_t i = 0; i < values; ++i) {
    if (wide) {
      const auto v = static_cast<std::uint16_t>(code(rng));
      std::memcpy(frame.data.data() + 2 * i, &v, 2);
    } else {
      frame.data[i] = static_cast<std::uint8_t>(code(rng));
    }
  }
  return frame;
}

// A 2048 x 1536 frame (3.1 MP) through the LUT to a new float RGB image.
void applyBench(benchmark::State& state, PixelFormat f, int bits) {
  const RawFrame frame = randomFrame(2048, 1536, f, bits, 1);
  const Response r = Response::logarithmic(200.0, 1581.55, bits);
  for (auto _ : state) {
    Result<Image> img = applyResponse(frame, r);
    benchmark::DoNotOptimize(img.value().rgb.data());
  }
  state.SetItemsProcessed(state.iterations() * frame.width * frame.height);
}
// The per-frame path: into the same image every frame.
void applyIntoBench(benchmark::State& state, PixelFormat f, int bits) {
  const RawFrame frame = randomFrame(2048, 1536, f, bits, 1);
  const Response r = Response::logarithmic(200.0, 1581.55, bits);
  Image out;
  for (auto _ : state) {
    Status s = applyResponse(frame, r, out);
    benchmark::DoNotOptimize(s.ok());
    benchmark::DoNotOptimize(out.rgb.data());
  }
  state.SetItemsProcessed(state.iterations() * frame.width * frame.height);
}
void BM_ApplyIntoMono16(benchmark::State& s) { applyIntoBench(s, PixelFormat::Mono16, 12); }
void BM_ApplyIntoRgb8(benchmark::State& s) { applyIntoBench(s, PixelFormat::Rgb8, 8); }
void BM_ApplyIntoBayerRG16(benchmark::State& s) { applyIntoBench(s, PixelFormat::BayerRG16, 12); }
BENCHMARK(BM_ApplyIntoMono16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ApplyIntoRgb8)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ApplyIntoBayerRG16)->Unit(benchmark::kMillisecond);

void BM_ApplyResponseMono16(benchmark::State& s) { applyBench(s, PixelFormat::Mono16, 12); }
void BM_ApplyResponseRgb8(benchmark::State& s) { applyBench(s, PixelFormat::Rgb8, 8); }
void BM_ApplyResponseBayerRG16(benchmark::State& s) { applyBench(s, PixelFormat::BayerRG16, 12); }
BENCHMARK(BM_ApplyResponseMono16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ApplyResponseRgb8)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ApplyResponseBayerRG16)->Unit(benchmark::kMillisecond);

void BM_LogarithmicLut16(benchmark::State& state) {
  for (auto _ : state) {
    const Response r = Response::logarithmic(200.0, 30000.0, 16);
    benchmark::DoNotOptimize(r.lut().data());
  }
}
BENCHMARK(BM_LogarithmicLut16)->Unit(benchmark::kMicrosecond);

// Five 8-bit 640 x 480 exposures (1, 4, 16, 64, 256 us) of a gamma-2.2 camera.
const std::vector<double> kDt = {1, 4, 16, 64, 256};
std::vector<RawFrame> makeStack() {
  const int w = 640, h = 480;
  std::vector<double> E(static_cast<std::size_t>(w * h));
  for (std::size_t i = 0; i < E.size(); ++i) {
    E[i] = std::pow(10.0, -5.0 + 4.7 * static_cast<double>((i * 7919) % E.size()) / static_cast<double>(E.size()));
  }
  std::vector<RawFrame> frames(kDt.size());
  for (std::size_t j = 0; j < kDt.size(); ++j) {
    RawFrame& f = frames[j];
    f.width = w;
    f.height = h;
    f.format = PixelFormat::Mono8;
    f.bitDepth = 8;
    f.data.resize(E.size());
    for (std::size_t i = 0; i < E.size(); ++i) {
      f.data[i] = static_cast<std::uint8_t>(std::lround(255.0 * std::pow(std::min(1.0, E[i] * kDt[j]), 1.0 / 2.2)));
    }
  }
  return frames;
}

// Debevec-Malik curve recovery: 256 knots, 512 samples (the defaults).
void BM_FitDebevecMalik8(benchmark::State& state) {
  const std::vector<RawFrame> frames = makeStack();
  for (auto _ : state) {
    Result<DebevecFit> fit = fitDebevecMalik(frames, kDt);
    benchmark::DoNotOptimize(fit.value().g.data());
  }
}
BENCHMARK(BM_FitDebevecMalik8)->Unit(benchmark::kMillisecond);

void BM_MergeExposures8(benchmark::State& state) {
  const std::vector<RawFrame> frames = makeStack();
  const Response r = fitDebevecMalik(frames, kDt).value().response;
  for (auto _ : state) {
    Result<Image> img = mergeExposures(frames, kDt, r);
    benchmark::DoNotOptimize(img.value().rgb.data());
  }
  state.SetItemsProcessed(state.iterations() * 640 * 480);
}
BENCHMARK(BM_MergeExposures8)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ls::capture
#endif

BENCHMARK_MAIN();
