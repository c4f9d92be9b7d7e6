// Recording cost: McapWriter throughput (messages/s, with and without zstd) on a real stream's
// messages (StreamWriter at 30 Hz: StreamInfo, layers, heartbeat, Stats), and the file size per
// hour at 30 Hz for 72 / 256 / 1944 lights (counter "MB_per_hour"), and the reader's scan rate.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <unistd.h>

#include <benchmark/benchmark.h>

#include "ls/core/mapping.h"
#include "ls/record/mcap.h"
#include "ls/wire/stream_writer.h"

namespace {

namespace fs = std::filesystem;

// A minute of a 30 Hz stream of n lights whose power varies over time (as a sky does).
const std::vector<ls::wire::MemorySink::Message>& minuteOf(std::size_t n) {
  static std::map<std::size_t, ls::wire::MemorySink> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second.messages;
  ls::wire::MemorySink& sink = cache[n];
  std::uint64_t clock = 1'000'000'000;
  ls::wire::StreamWriterOptions o;
  o.info.streamId = "bench";
  o.info.fps = 30.0f;
  o.clock = [&clock] { return clock; };
  ls::wire::StreamWriter w(sink, o);
  for (int f = 0; f < 30 * 60; ++f) {
    ls::LightSet s;
    for (std::size_t i = 0; i < n; ++i) {
      const double u = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
      const double drift = 0.002 * f;
      s.push(glm::vec3(ls::squareToUniformHemisphere({u, std::fmod(u * 7.31 + drift, 1.0)})),
             glm::vec3(0.5f + 0.1f * static_cast<float>(std::sin(0.1 * f + static_cast<double>(i))), 1.0f, 0.25f));
    }
    (void)w.writeFrame(s, clock);
    if (f % 30 == 29) (void)w.writeStats({});
    clock += 33'333'333;
  }
  return sink.messages;
}

fs::path benchPath() {
  return fs::temp_directory_path() / ("ls-record-bench-" + std::to_string(::getpid()) + ".mcap");
}

void BM_Record(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const bool zstd = state.range(1) != 0;
  const auto& messages = minuteOf(n);
  const fs::path p = benchPath();
  std::uint64_t fileBytes = 0, count = 0, iterations = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    ls::record::McapWriterOptions o;
    o.zstd = zstd;
    auto w = ls::record::McapWriter::open(p, o);
    if (!w) {
      state.SkipWithError(w.error().c_str());
      return;
    }
    for (const auto& m : messages) {
      w.value()->write(m.topic, ls::wire::bytesOf(m.payload), m.logTimeNs);
    }
    (void)w.value()->close();
    fileBytes = w.value()->counters().fileBytes;
    count += messages.size();
    ++iterations;
  }
  const double wallS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Recording cost on the server's frame time: wall time per frame (30 * 60 frames a minute).
  state.counters["us_per_frame"] =
      iterations > 0 ? wallS * 1e6 / (static_cast<double>(iterations) * 1800.0) : 0.0;
  fs::remove(p);
  state.counters["msgs_per_s"] = benchmark::Counter(static_cast<double>(count), benchmark::Counter::kIsRate);
  state.counters["MB_per_hour"] = static_cast<double>(fileBytes) * 60.0 / 1e6;
  state.counters["lights"] = static_cast<double>(n);
  std::uint64_t payload = 0;
  for (const auto& m : messages) payload += m.payload.size() + m.topic.size();
  state.counters["wire_MB_per_hour"] = static_cast<double>(payload) * 60.0 / 1e6;
}
BENCHMARK(BM_Record)
    ->ArgsProduct({{72, 256, 1944}, {0, 1}})
    ->ArgNames({"lights", "zstd"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_ReadScan(benchmark::State& state) {
  const bool zstd = state.range(0) != 0;
  const auto& messages = minuteOf(256);
  const fs::path p = benchPath();
  {
    ls::record::McapWriterOptions o;
    o.zstd = zstd;
    auto w = ls::record::McapWriter::open(p, o);
    for (const auto& m : messages) w.value()->write(m.topic, ls::wire::bytesOf(m.payload), m.logTimeNs);
    (void)w.value()->close();
  }
  std::uint64_t count = 0;
  for (auto _ : state) {
    auto r = ls::record::McapReader::open(p);
    const auto res = r.value()->read([](const ls::record::McapMessageView&) { return true; });
    count += res.messages;
  }
  fs::remove(p);
  state.counters["msgs_per_s"] = benchmark::Counter(static_cast<double>(count), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReadScan)->Arg(0)->Arg(1)->ArgNames({"zstd"})->UseRealTime()->Unit(benchmark::kMillisecond);

// `inspect --quick` on a 1-hour take (72 lights, zstd, ~76 MB): opening the file reads the
// footer and the summary only, so its time does not grow with the take; the full scan (what
// `inspect` does for its CRC check) for comparison.
const fs::path& hourTake() {
  static const fs::path p = [] {
    const fs::path path = fs::temp_directory_path() /
                          ("ls-record-bench-hour-" + std::to_string(::getpid()) + ".mcap");
    const auto& minute = minuteOf(72);
    auto w = ls::record::McapWriter::open(path, {});
    const std::uint64_t span = minute.back().logTimeNs - minute.front().logTimeNs + 33'333'333;
    for (std::uint64_t k = 0; k < 60; ++k) {
      for (const auto& m : minute) {
        w.value()->write(m.topic, ls::wire::bytesOf(m.payload), m.logTimeNs + k * span);
      }
    }
    (void)w.value()->close();
    return path;
  }();
  return p;
}

void BM_InspectHourSummary(benchmark::State& state) {
  const fs::path& p = hourTake();
  std::uint64_t messages = 0;
  for (auto _ : state) {
    auto r = ls::record::McapReader::open(p);
    messages = r.value()->statistics() ? r.value()->statistics()->messageCount : 0;
    benchmark::DoNotOptimize(messages);
  }
  state.counters["messages"] = static_cast<double>(messages);
  state.counters["file_MB"] = static_cast<double>(fs::file_size(p)) / 1e6;
}
BENCHMARK(BM_InspectHourSummary)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_InspectHourScan(benchmark::State& state) {
  const fs::path& p = hourTake();
  std::uint64_t messages = 0;
  for (auto _ : state) {
    auto r = ls::record::McapReader::open(p);
    messages = r.value()->read([](const ls::record::McapMessageView&) { return true; }).messages;
  }
  state.counters["messages"] = static_cast<double>(messages);
  fs::remove(p);
}
BENCHMARK(BM_InspectHourScan)->UseRealTime()->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
