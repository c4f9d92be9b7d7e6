// Fisheye unwarp (server/capture/src/unwarp.cpp): the fused RawFrame -> LUT -> PolarMap pass
// against one plain read of the same frame (the memory-bandwidth limit), at 1 and 4 Mpx.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "ls/capture/unwarp.h"

namespace {

using ls::capture::FisheyeLens;
using ls::capture::PixelFormat;
using ls::capture::RawFrame;
using ls::capture::Response;
using ls::capture::Unwarper;

/// An ideal 180-degree lens whose circle fills an n x n sensor.
FisheyeLens lensOf(int n) {
  return FisheyeLens::equidistant(n, n, 0.5 * n, 0.5 * n, 0.5 * n - 1.0, 180.0);
}

/// The table of an n x n lens, built once per size.
const Unwarper& unwarperOf(int n) {
  static std::map<int, std::unique_ptr<Unwarper>> cache;
  auto& u = cache[n];
  if (!u) u = std::make_unique<Unwarper>(lensOf(n));
  return *u;
}

/// A frame of codes: a smooth gradient plus noise, `bits` significant bits.
RawFrame frameOf(int n, PixelFormat format, int bits) {
  RawFrame f;
  f.width = n;
  f.height = n;
  f.format = format;
  f.bitDepth = bits;
  const std::size_t values =
      static_cast<std::size_t>(n) * n * static_cast<std::size_t>(ls::capture::channelCount(format));
  const int bytes = ls::capture::bytesPerPixel(format) / ls::capture::channelCount(format);
  f.data.resize(values * static_cast<std::size_t>(bytes));
  std::mt19937 rng(3);
  const std::uint32_t top = (1u << bits) - 1u;
  for (std::size_t i = 0; i < values; ++i) {
    const std::uint32_t code =
        std::min(top, static_cast<std::uint32_t>((i % 4093) * top / 4093 + (rng() & 63u)));
    if (bytes == 2) {
      const auto c16 = static_cast<std::uint16_t>(code);
      std::memcpy(f.data.data() + 2 * i, &c16, 2);
    } else {
      f.data[i] = static_cast<std::uint8_t>(code);
    }
  }
  return f;
}

void setCounters(benchmark::State& state, int n, const Unwarper* u) {
  state.counters["Mpx/s"] = benchmark::Counter(
      static_cast<double>(n) * n * 1e-6 * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
  if (u != nullptr) {
    state.counters["entries"] = static_cast<double>(u->entryCount());
    state.counters["split_px"] = static_cast<double>(u->splitPixels());
  }
}

// The steady state of a stream: `f` unwarped into one reused map per iteration, then the
// counters of an n x n frame.
void unwarpIntoLoop(benchmark::State& state, const Unwarper& u, const RawFrame& f,
                    const Response& r, int n) {
  ls::PolarMap m;
  for (auto _ : state) {
    ls::Status s = u.unwarpInto(f, r, m);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(m.rgb.data());
  }
  setCounters(state, n, &u);
}

/// One plain read of a frame: the sum of all its codes (one per pixel for Mono16, three for
/// RGB16), the reference the unwarp is measured against.
void plainRead(benchmark::State& state, PixelFormat format) {
  const int n = static_cast<int>(state.range(0));
  const RawFrame f = frameOf(n, format, 12);
  std::vector<std::uint16_t> codes(f.data.size() / 2);
  std::memcpy(codes.data(), f.data.data(), f.data.size());
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (std::uint16_t c : codes) sum += c;
    benchmark::DoNotOptimize(sum);
  }
  setCounters(state, n, nullptr);
}
void BM_PlainReadMono16(benchmark::State& state) { plainRead(state, PixelFormat::Mono16); }
void BM_PlainReadRgb16(benchmark::State& state) { plainRead(state, PixelFormat::Rgb16); }
BENCHMARK(BM_PlainReadMono16)->Arg(1024)->Arg(2048)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PlainReadRgb16)->Arg(1024)->Unit(benchmark::kMicrosecond);

/// The fused path of the brief: Mono16 12-bit codes, log response, a new PolarMap per frame.
void BM_UnwarpMono16Log12(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Unwarper& u = unwarperOf(n);
  const RawFrame f = frameOf(n, PixelFormat::Mono16, 12);
  const Response r = Response::logarithmic(180.0, 1900.0, 12);
  for (auto _ : state) {
    ls::Result<ls::PolarMap> m = u.unwarp(f, r);
    benchmark::DoNotOptimize(m.value().rgb.data());
  }
  setCounters(state, n, &u);
}
BENCHMARK(BM_UnwarpMono16Log12)->Arg(1024)->Arg(2048)->Unit(benchmark::kMicrosecond);

/// The same into a reused map (a stream's steady state).
void BM_UnwarpIntoMono16Log12(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Unwarper& u = unwarperOf(n);
  const RawFrame f = frameOf(n, PixelFormat::Mono16, 12);
  const Response r = Response::logarithmic(180.0, 1900.0, 12);
  unwarpIntoLoop(state, u, f, r, n);
}
BENCHMARK(BM_UnwarpIntoMono16Log12)
    ->Arg(256)
    ->Arg(512)
    ->Arg(1024)
    ->Arg(2048)
    ->Unit(benchmark::kMicrosecond);

/// The cost of the cells' mean directions (UnwarpOptions::meanDirections, on in serve's
/// defaults): 1 Mpx Mono16 and RGB16 into a reused map, with (1) and without (0) them. Goal:
/// <= 3x BM_PlainReadMono16 / BM_PlainReadRgb16 of the same run.
void BM_UnwarpMeanDirections(benchmark::State& state) {
  const bool rgb = state.range(0) != 0;
  ls::capture::UnwarpOptions o;
  o.meanDirections = state.range(1) != 0;
  const Unwarper u(lensOf(1024), o);
  const RawFrame f = frameOf(1024, rgb ? PixelFormat::Rgb16 : PixelFormat::Mono16, 12);
  const Response r = Response::logarithmic(180.0, 1900.0, 12);
  unwarpIntoLoop(state, u, f, r, 1024);
}
BENCHMARK(BM_UnwarpMeanDirections)
    ->ArgNames({"rgb", "mean_dirs"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMicrosecond);

/// Other formats at 1 Mpx: Bayer 12-bit (per-phase sums), RGB8 (three codes per pixel).
void BM_UnwarpBayerRG16(benchmark::State& state) {
  const Unwarper& u = unwarperOf(1024);
  const RawFrame f = frameOf(1024, PixelFormat::BayerRG16, 12);
  const Response r = Response::logarithmic(180.0, 1900.0, 12);
  unwarpIntoLoop(state, u, f, r, 1024);
}
BENCHMARK(BM_UnwarpBayerRG16)->Unit(benchmark::kMicrosecond);

void BM_UnwarpRgb8(benchmark::State& state) {
  const Unwarper& u = unwarperOf(1024);
  const RawFrame f = frameOf(1024, PixelFormat::Rgb8, 8);
  const Response r = Response::linear(1.0, 8);
  unwarpIntoLoop(state, u, f, r, 1024);
}
BENCHMARK(BM_UnwarpRgb8)->Unit(benchmark::kMicrosecond);

/// A float RGB radiance image (the non-fused path).
void BM_UnwarpImage(benchmark::State& state) {
  const Unwarper& u = unwarperOf(1024);
  ls::Image img{1024, 1024, std::vector<float>(3u * 1024u * 1024u)};
  std::mt19937 rng(5);
  for (float& v : img.rgb) v = std::exp(std::uniform_real_distribution<float>(-5.0f, 5.0f)(rng));
  for (auto _ : state) {
    ls::PolarMap m = u.unwarp(img);
    benchmark::DoNotOptimize(m.rgb.data());
  }
  setCounters(state, 1024, &u);
}
BENCHMARK(BM_UnwarpImage)->Unit(benchmark::kMicrosecond);

/// Building the table once per lens.
void BM_BuildTable(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  for (auto _ : state) {
    Unwarper u(lensOf(n));
    benchmark::DoNotOptimize(u.entryCount());
  }
  setCounters(state, n, nullptr);
}
BENCHMARK(BM_BuildTable)->Arg(1024)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
