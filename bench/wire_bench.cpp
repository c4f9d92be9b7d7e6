// Wire format: encode/decode time, bytes per light/frame/second per layer count, and the error
// the quantisation adds next to the sampling error (counters).
// Built by the bench glob in every configuration: without ls_wire (LS_BUILD_NETWORK=OFF) its
// headers are not on the include path and the executable only says so.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <span>
#include <string_view>

#if __has_include("ls/wire/frame.h")

#include "../tests/core/warp_test_maps.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/core/reference.h"
#include "ls/io/image_io.h"
#include "ls/wire/assembler.h"
#include "ls/wire/environment.h"
#include "ls/wire/frame.h"
#include "ls/wire/stream_writer.h"

namespace {

using namespace ls;

// 360 x 90 RGB half floats: what sending the map itself would cost per frame.
constexpr double kMapHalfBytes = 360.0 * 90.0 * 3.0 * 2.0;

const PolarMap& benchMap() {
  static const PolarMap map = testmaps::sunSky(1.0, 0.5, 0.05, 3000.0);
  return map;
}

LightSet benchLights(std::size_t n, Method method = Method::Havran) {
  SampleOptions opt;
  opt.count = n;
  opt.method = method;
  return sampleLights(benchMap(), opt).lights;
}

wire::FrameMeta benchMeta() {
  wire::FrameMeta m;
  m.streamId = "cam0";
  m.sequence = 123456;
  m.captureTimeNs = 1'700'000'000'000'000'000ull;
  m.publishTimeNs = 1'700'000'000'001'000'000ull;
  m.fps = 30.0f;
  m.filter = "fir";
  m.filterDelayMs = 16.7f;
  return m;
}

LightSet decodeAll(const std::vector<wire::EncodedLayer>& layers) {
  LightSet all;
  for (const wire::EncodedLayer& l : layers) {
    auto d = wire::decodeLayer(l.bytes);
    if (!d.ok()) continue;
    for (std::size_t i = 0; i < d->lights.size(); ++i) all.push(d->lights.direction[i], d->lights.rgb[i]);
  }
  return all;
}

// Quantisation error (decoded vs original E(n)) and sampling error (original vs exact).
void errorCounters(benchmark::State& state, const LightSet& lights,
                   const std::vector<wire::EncodedLayer>& layers) {
  static const IrradianceReference ref(benchMap());
  const std::vector<glm::dvec3> normals = referenceNormals();
  const LightSet decoded = decodeAll(layers);
  std::vector<glm::dvec3> eo, ed;
  for (const glm::dvec3& n : normals) {
    eo.push_back(irradiance(lights, n));
    ed.push_back(irradiance(decoded, n));
  }
  std::size_t bytes = 0;
  for (const wire::EncodedLayer& l : layers) bytes += l.bytes.size();
  state.counters["quant_err"] = relativeRmse(ed, eo);
  state.counters["sampling_err"] = diffuseError(lights, ref, normals);
  state.counters["frame_bytes"] = static_cast<double>(bytes);
  state.counters["bytes_per_light"] = static_cast<double>(bytes) / static_cast<double>(lights.size());
}

void BM_EncodeFrame(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const Method method = state.range(1) ? Method::MedianCut : Method::Havran;
  const LightSet lights = benchLights(n, method);
  const wire::FrameMeta meta = benchMeta();
  for (auto _ : state) {
    auto enc = wire::encodeFrame(lights, meta);
    benchmark::DoNotOptimize(enc);
  }
  errorCounters(state, lights, wire::encodeFrame(lights, meta).value());
  state.SetLabel(method == Method::MedianCut ? "median-cut (8 B/light)" : "havran (6 B/light)");
}
BENCHMARK(BM_EncodeFrame)->Args({256, 0})->Args({1944, 0})->Args({256, 1})->Args({1944, 1})
    ->Unit(benchmark::kMicrosecond);

void BM_LayerErrors(benchmark::State& state) {
  const LightSet lights = benchLights(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(wire::layerErrors(lights));
}
BENCHMARK(BM_LayerErrors)->Arg(256)->Arg(1944)->Unit(benchmark::kMicrosecond);

void BM_DecodeFrame(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const Method method = state.range(1) ? Method::MedianCut : Method::Havran;
  const auto layers = wire::encodeFrame(benchLights(n, method), benchMeta()).value();
  std::uint64_t seq = 0;
  wire::FrameAssembler assembler;
  for (auto _ : state) {
    // Decode every layer, assemble, take the whole frame
    for (const wire::EncodedLayer& l : layers) {
      auto d = wire::decodeLayer(l.bytes);
      d->meta.sequence = ++seq;  // a new frame each time: the assembler starts afresh
      assembler.add(std::move(d).value());
    }
    benchmark::DoNotOptimize(assembler.frame());
  }
  state.SetLabel(method == Method::MedianCut ? "median-cut" : "havran");
}
BENCHMARK(BM_DecodeFrame)->Args({256, 0})->Args({1944, 0})->Args({256, 1})->Unit(benchmark::kMicrosecond);

// Bytes on the wire for layers 0..k-1 of a 1944-light frame at a frame rate: payload plus
// the ZeroMQ topic frame; the time measured is decoding those layers.
void BM_LayerBandwidth(benchmark::State& state) {
  const auto k = static_cast<std::size_t>(state.range(0));
  const double fps = static_cast<double>(state.range(1));
  static const auto layers = wire::encodeFrame(benchLights(1944), benchMeta()).value();
  double payload = 0, topics = 0;
  for (std::size_t l = 0; l < k; ++l) {
    payload += static_cast<double>(layers[l].bytes.size());
    topics += static_cast<double>(layers[l].topic.size());
  }
  for (auto _ : state)
    for (std::size_t l = 0; l < k; ++l) benchmark::DoNotOptimize(wire::decodeLayer(layers[l].bytes));
  state.counters["lights"] = static_cast<double>(wire::layerBoundaries(1944)[k - 1]);
  state.counters["frame_bytes"] = payload + topics;
  state.counters["KB_per_s"] = (payload + topics) * fps / 1000.0;
  state.counters["map_half_KB_per_s"] = kMapHalfBytes * fps / 1000.0;
  state.counters["x_smaller_than_map"] = kMapHalfBytes / (payload + topics);
}
BENCHMARK(BM_LayerBandwidth)
    ->ArgsProduct({{1, 2, 3, 4, 5, 6}, {21, 30, 60}})
    ->Unit(benchmark::kMicrosecond);

// Light levels (schema 1.2, `serve --weights cells`): level k of a 1944-light frame is one
// complete message of n_k cell-weighted lights on its own topic. Bytes per frame of level k
// (payload + topic) next to the equal-power layers 0..k a prefix client takes for the same
// lights; the time measured is encoding that level.
struct LevelFrame {
  ls::FrameLights frame;
  std::vector<wire::EncodedLayer> levels;     // as the server sends them (1.5: with extents)
  std::vector<wire::EncodedLayer> noExtents;  // the same without light_extent (as 1.4)
  std::vector<float> errors;
  std::vector<wire::EncodedLayer> layers;
};

const LevelFrame& levelFrame() {
  static const LevelFrame lf = [] {
    LevelFrame out;
    FrameProcessorOptions po;
    po.sample.count = 1944;
    po.filter.kind = FilterKind::None;
    po.weighting = Weighting::Cells;
    po.levels = wire::layerBoundaries(1944);
    FrameProcessor proc(po);
    out.frame = proc.process(benchMap(), 0);
    std::vector<const LightSet*> lists;
    for (const LightLevel& l : out.frame.levels) lists.push_back(&l.lights);
    out.errors = wire::levelErrors(lists);
    wire::FrameMeta meta = benchMeta();
    meta.sh = out.frame.sh;
    for (std::size_t k = 0; k < out.frame.levels.size(); ++k) {
      const LightLevel& l = out.frame.levels[k];
      out.levels.push_back(
          wire::encodeLevel(l.lights, static_cast<int>(k), 1944, out.errors[k], meta, l.extent)
              .value());
      out.noExtents.push_back(
          wire::encodeLevel(l.lights, static_cast<int>(k), 1944, out.errors[k], meta).value());
    }
    out.layers = wire::encodeFrame(out.frame.lights, meta).value();
    return out;
  }();
  return lf;
}

void BM_LevelBandwidth(benchmark::State& state) {
  const auto k = static_cast<std::size_t>(state.range(0));
  const double fps = static_cast<double>(state.range(1));
  const LevelFrame& lf = levelFrame();
  const wire::EncodedLayer& level = lf.levels[k];
  const double bytes = static_cast<double>(level.bytes.size() + level.topic.size());
  double layerBytes = 0.0;
  for (std::size_t l = 0; l <= k; ++l)
    layerBytes += static_cast<double>(lf.layers[l].bytes.size() + lf.layers[l].topic.size());
  wire::FrameMeta meta = benchMeta();
  meta.sh = lf.frame.sh;
  for (auto _ : state)
    benchmark::DoNotOptimize(wire::encodeLevel(lf.frame.levels[k].lights, static_cast<int>(k),
                                               1944, lf.errors[k], meta, lf.frame.levels[k].extent));
  const double lights = static_cast<double>(lf.frame.levels[k].lights.size());
  const double bytesNoExtent =
      static_cast<double>(lf.noExtents[k].bytes.size() + lf.noExtents[k].topic.size());
  state.counters["lights"] = lights;
  state.counters["level_bytes"] = bytes;
  state.counters["bytes_per_light"] = bytes / lights;
  state.counters["bytes_per_light_no_extent"] = bytesNoExtent / lights;
  state.counters["layers_0_to_k_bytes"] = layerBytes;
  state.counters["KB_per_s"] = bytes * fps / 1000.0;
  state.counters["est_error"] = static_cast<double>(lf.errors[k]);
  state.counters["x_smaller_than_map"] = kMapHalfBytes / bytes;
}
BENCHMARK(BM_LevelBandwidth)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {21, 30, 60}})
    ->Unit(benchmark::kMicrosecond);

// All levels of a 1944-light frame through the StreamWriter (levelErrors + six encodes), as
// `serve --weights cells` does per frame.
void BM_WriteAllLevels(benchmark::State& state) {
  const LevelFrame& lf = levelFrame();
  wire::MemorySink sink;
  wire::StreamWriterOptions o;
  o.info.streamId = "cam0";
  o.info.fps = 30.0f;
  o.layers = state.range(0) != 0;
  o.levels = true;
  o.infoIntervalNs = 0;
  wire::StreamWriter w(sink, o);
  for (auto _ : state) {
    sink.messages.clear();
    benchmark::DoNotOptimize(w.writeFrame(lf.frame));
  }
  std::size_t bytes = 0;
  for (const wire::MemorySink::Message& m : sink.messages) bytes += m.topic.size() + m.payload.size();
  state.counters["frame_bytes"] = static_cast<double>(bytes);
  state.SetLabel(o.layers ? "layers + levels (--weights both)" : "levels (--weights cells)");
}
BENCHMARK(BM_WriteAllLevels)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The serve defaults (issue 18): N lights with cell weights, --weights both (the progressive
// layers of the whole list plus the levels of layerBoundaries(N)), written through the
// StreamWriter into a sink that keeps only the last message of each topic (reusing its
// storage, so the sink itself allocates nothing), next to the frame's sample stage
// (BM_SampleStage: LightSampler at N, standard, sobol, on the same map) in the same run.
class LastMessageSink final : public wire::MessageSink {
 public:
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t) override {
    for (Slot& s : slots_)
      if (s.topic == topic) {
        s.payload.assign(payload.begin(), payload.end());
        bytes_ += topic.size() + payload.size();
        return true;
      }
    slots_.push_back({std::string(topic), {payload.begin(), payload.end()}});
    bytes_ += topic.size() + payload.size();
    return true;
  }
  std::size_t bytes() const { return bytes_; }

 private:
  struct Slot {
    std::string topic;
    std::vector<std::uint8_t> payload;
  };
  std::vector<Slot> slots_;
  std::size_t bytes_ = 0;
};

ls::FrameLights cellFrame(std::size_t n) {
  FrameProcessorOptions po;
  po.sample.count = n;
  po.filter.kind = FilterKind::None;
  po.weighting = Weighting::Cells;
  po.levels = wire::layerBoundaries(n);
  FrameProcessor proc(po);
  return proc.process(benchMap(), 0);
}

void BM_WriteFrame(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const ls::FrameLights frame = cellFrame(n);
  LastMessageSink sink;
  wire::StreamWriterOptions o;
  o.info.streamId = "cam0";
  o.info.fps = 30.0f;
  o.layers = true;
  o.levels = true;
  o.infoIntervalNs = 0;
  wire::StreamWriter w(sink, o);
  const std::size_t before = sink.bytes();
  for (auto _ : state) benchmark::DoNotOptimize(w.writeFrame(frame));
  state.counters["frame_bytes"] = static_cast<double>(sink.bytes() - before) /
                                  static_cast<double>(std::max<std::int64_t>(1, state.iterations()));
  state.SetLabel("layers + levels (--weights both)");
}
BENCHMARK(BM_WriteFrame)->Arg(648)->Unit(benchmark::kMicrosecond);

void BM_SampleStage(benchmark::State& state) {
  SampleOptions opt;
  opt.count = static_cast<std::size_t>(state.range(0));
  LightSampler sampler(opt);
  SampleResult r;
  sampler.sample(benchMap(), r);
  for (auto _ : state) {
    sampler.sample(benchMap(), r);
    benchmark::DoNotOptimize(r.lights.rgb.data());
  }
}
BENCHMARK(BM_SampleStage)->Arg(648)->Unit(benchmark::kMicrosecond);

// --target-error on the bundled maps: what a client given a target diffuse error E takes from a
// 1944-light stream, by the server's estimates (cells: StreamInfo's level_error, against the
// largest level; equal: layer 0's layer_error, against the whole list), and that choice's exact
// diffuse error against the map's quadrature. Arguments: map index, E in 1e-4.
const char* const kBundledMaps[] = {"apartment", "forest", "night", "park", "studio", "sunset"};

void BM_TargetErrorLevels(benchmark::State& state) {
  const char* name = kBundledMaps[state.range(0)];
  const double target = static_cast<double>(state.range(1)) * 1e-4;
  const auto loaded = loadEnvironmentMap(std::string(LS_DATA_DIR) + "/hdri/" + name + ".exr");
  if (!loaded.ok()) {
    state.SkipWithError(loaded.error().c_str());
    return;
  }
  const PolarMap& map = loaded.value().map;
  FrameProcessorOptions po;
  po.sample.count = 1944;
  po.filter.kind = FilterKind::None;
  po.weighting = Weighting::Cells;
  po.levels = wire::layerBoundaries(1944);
  FrameProcessor proc(po);
  const FrameLights& f = proc.process(map, 0);
  std::vector<const LightSet*> lists;
  for (const LightLevel& l : f.levels) lists.push_back(&l.lights);
  const std::vector<float> levelErr = wire::levelErrors(lists);
  const std::vector<float> layerErr = wire::layerErrors(f.lights);
  const std::vector<std::size_t> ends = wire::layerBoundaries(1944);
  std::size_t level = 0, layers = 1;
  while (level + 1 < ends.size() && levelErr[level] > target) ++level;
  while (layers < ends.size() && layerErr[layers - 1] > target) ++layers;
  const IrradianceReference ref(map);
  const std::vector<glm::dvec3> normals = referenceNormals();
  for (auto _ : state) benchmark::DoNotOptimize(wire::levelErrors(lists));
  const LightSet prefix = f.lights.prefix(ends[layers - 1]);
  state.counters["cells_lights"] = static_cast<double>(ends[level]);
  state.counters["cells_exact_err"] = diffuseError(f.levels[level].lights, ref, normals);
  state.counters["equal_lights"] = static_cast<double>(ends[layers - 1]);
  state.counters["equal_exact_err"] = diffuseError(prefix, ref, normals);
  state.SetLabel(std::string(name) + " E=" + std::to_string(target).substr(0, 6));
}
BENCHMARK(BM_TargetErrorLevels)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {200, 100, 50}})
    ->Iterations(1)
    ->Unit(benchmark::kMicrosecond);

// The environment image of a bundled map (serve --backdrop-hz: resample, RGB9E5, zstd, the
// message), at most twice a second on the server's frame thread. Counters: bytes and the
// resolution that fitted the 16 KB bound. Argument: map index.
void BM_EnvironmentImage(benchmark::State& state) {
  const char* name = kBundledMaps[state.range(0)];
  const auto loaded = loadEnvironmentMap(std::string(LS_DATA_DIR) + "/hdri/" + name + ".exr");
  if (!loaded.ok()) {
    state.SkipWithError(loaded.error().c_str());
    return;
  }
  wire::EnvironmentImageData meta;
  std::size_t bytes = 0;
  int width = 0;
  for (auto _ : state) {
    Result<wire::EncodedEnvironment> e = wire::encodeEnvironment(loaded.value().map, meta);
    bytes = e.ok() ? e->message.size() : 0;
    width = e.ok() ? e->width : 0;
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
  state.counters["width"] = width;
  state.SetLabel(name);
}
BENCHMARK(BM_EnvironmentImage)->DenseRange(0, 5)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
#else
int main() {
  std::puts("wire_bench: ls_wire is not built (LS_BUILD_NETWORK=OFF)");
  return 0;
}
#endif
