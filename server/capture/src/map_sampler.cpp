#include "ls/capture/map_sampler.h"

#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "ls/core/channel_check.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/core/reference.h"
#include "ls/core/temporal_filter.h"
#include "ls/io/image_io.h"
#include "ls/lightjson/light_json.h"
#include "ls/io/preview.h"
#include "ls/io/sequence.h"

namespace ls::capture {
namespace {

// Inside this file a failure unwinds to the public functions, which return it as a Status.
struct Failure : std::runtime_error {
  Failure(ErrorCode c, const std::string& what) : std::runtime_error(what), code(c) {}
  ErrorCode code;
};
[[noreturn]] void fail(const Error& e) { throw Failure(e.code, e.message); }
[[noreturn]] void fail(ErrorCode code, const std::string& what) { throw Failure(code, what); }

double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void info(const MapSamplerOptions& o, const std::string& line) {
  if (o.info) o.info(line);
}
void warn(const MapSamplerOptions& o, const std::string& line) {
  if (o.warn) o.warn(line);
}

void reportSanitized(const MapSamplerOptions& o, const std::string& name, const SanitizeReport& s) {
  if (s.total() > 0) {
    warn(o, fmt::format("{}: sanitised {} pixel values to 0 ({} NaN, {} infinite, {} negative)",
                        name, s.total(), s.nan, s.infinite, s.negative));
  }
}

// The frames of a sequence, one PolarMap at a time: a list of map files or a video.
class MapSequence {
 public:
  MapSequence(const std::vector<std::string>& inputs, PolarSize polar, const MapSamplerOptions& o)
      : polar_(polar), o_(o) {
    if (inputs.size() == 1 && isVideoSource(inputs.front())) {
      Result<VideoReader> v = VideoReader::open(inputs.front());
      if (!v) fail(v.status());
      video_ = std::make_unique<VideoReader>(std::move(v.value()));
      return;
    }
    Result<std::vector<std::filesystem::path>> files = expandInputs(inputs);
    if (!files) fail(files.status());
    files_ = std::move(files.value());
  }
  bool isVideo() const { return video_ != nullptr; }
  /// Frame count if known in advance (files), else 0.
  std::size_t knownCount() const { return files_.size(); }

  /// The next map, or nullopt at the end. `name` says where it came from.
  std::optional<PolarMap> next(std::string& name) {
    if (video_) {
      Result<std::optional<Image>> frame = video_->next();
      if (!frame) fail(frame.status());
      if (!frame.value()) return std::nullopt;
      Image& img = *frame.value();
      const SanitizeReport s = sanitizeEnvironmentImage(img, polar_.width, polar_.height);
      name = video_->source() + "#" + std::to_string(index_++);
      reportSanitized(o_, name, s);
      if (img.width == polar_.width && img.height == polar_.height) return polarFromImage(img);
      return polarFromEquirect(img, polar_.width, polar_.height);
    }
    if (index_ >= files_.size()) return std::nullopt;
    name = files_[index_++].string();
    Result<LoadedMap> loaded = loadEnvironmentMap(name, polar_.width, polar_.height);
    if (!loaded) fail(loaded.status());
    reportSanitized(o_, name, loaded->sanitized);
    wasPolar_ = loaded->wasPolar;
    return std::move(loaded->map);
  }
  bool lastWasPolar() const { return wasPolar_; }

 private:
  PolarSize polar_;
  const MapSamplerOptions& o_;
  std::vector<std::filesystem::path> files_;
  std::unique_ptr<VideoReader> video_;
  std::size_t index_ = 0;
  bool wasPolar_ = false;
};

void writeText(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fflush(stdout);
    return;
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) fail(ErrorCode::kIoError, path + ": cannot open for writing");
  out << text;
  if (!out.flush()) fail(ErrorCode::kIoError, path + ": write failed");
}

void writePreviewOrFail(const std::string& path, const PolarMap& map, const LightSet& lights) {
  if (Status st = writePreview(path, map, lights); !st) fail(st.code(), st.error());
}

// Model only what the scene requires: the smallest Halton-friendly N whose error against the
// exact quadrature of this map is at most the target (ls_core's chooseLightCount).
// With cells the candidates are the cell-integrated lists (what sample then writes).
std::size_t chooseCount(const PolarMap& map, const std::string& name, const MapSamplerOptions& o) {
  const FrameProcessorOptions po = frameProcessorOptions(o.processing);
  const LightCountChoice c = chooseLightCount(map, po, o.metric, o.targetError, o.maxLights);
  const std::string weights(weightingName(po.weighting));
  const std::string metric(errorMetricName(o.metric));
  if (c.reached && c.previous > 0) {
    info(o, fmt::format("{}: target {} error {:.4g} (against the exact quadrature) reached with "
                        "N = {} {} lights (error {:.4g}); N = {}, the next smaller "
                        "Halton-friendly count, misses it (error {:.4g})",
                        name, metric, o.targetError, c.count, weights, c.error, c.previous,
                        c.previousError));
  } else if (c.reached) {
    info(o, fmt::format("{}: target {} error {:.4g} (against the exact quadrature) reached with "
                        "N = {} {} lights (error {:.4g}), the smallest count",
                        name, metric, o.targetError, c.count, weights, c.error));
  } else {
    warn(o, fmt::format("{}: target {} error {:.4g} not reached up to N = {}; using N = {} "
                        "(error {:.4g})",
                        name, metric, o.targetError, o.maxLights, c.count, c.error));
  }
  return c.count;
}

// A hot region whose power is in one channel (ls/core/channel_check.h): a warning when it
// appears (for one map: if it has one), a line when it clears in a sequence.
void reportChannels(const MapSamplerOptions& o, SingleChannelMonitor& monitor,
                    const PolarMap& map, const std::string& name) {
  switch (monitor.update(map)) {
    case SingleChannelMonitor::Event::Appeared:
      warn(o, name + ": " + monitor.describe());
      break;
    case SingleChannelMonitor::Event::Cleared:
      info(o, name + ": no single-channel hot region any more");
      break;
    case SingleChannelMonitor::Event::None: break;
  }
}

// One map: a single-frame light list.
void sampleOne(const PolarMap& map, const std::string& name, bool wasPolar,
               const MapSamplerOptions& o) {
  // The per-frame path every command shares; a single map has no temporal filter.
  FrameProcessorOptions po = frameProcessorOptions(o.processing);
  po.filter.kind = FilterKind::None;
  FrameProcessor processor(singleListOptions(po));
  SingleChannelMonitor channels;
  reportChannels(o, channels, map, name);
  const double t0 = nowSeconds();
  const FrameLights& result = processor.process(map, 0);
  const double ms = 1e3 * (nowSeconds() - t0);
  const LightSet& lights = singleList(result, po.weighting);

  Result<std::string> json =
      lightsToJson(lights, nullptr, &result.sh, singleListExtent(result, po.weighting));
  if (!json) fail(json.status());
  writeText(o.jsonPath, json.value());

  const IrradianceReference ref(map);
  const double diffuse = diffuseError(lights, ref, referenceNormals());
  info(o, fmt::format("{}: {} lights ({}, {}, {} weights, {}x{}{}), power rgb ({:.6g}, {:.6g}, "
                      "{:.6g}) Y {:.6g}, diffuse error {:.4g}, {:.3f} ms",
                      name, lights.size(), methodName(po.sample.method),
                      patternName(po.sample.pattern), weightingName(po.weighting), map.width,
                      map.height, wasPolar ? ", read as polar map" : "", result.mapPower.x,
                      result.mapPower.y, result.mapPower.z, result.mapLuminance, diffuse, ms));
  if (!o.previewPath.empty()) {
    writePreviewOrFail(o.previewPath, map, lights);
    info(o, "preview written to " + o.previewPath);
  }
}

// One input frame of a sequence: the map, and its capture time when the source knows it.
struct InputFrame {
  PolarMap map;
  std::optional<std::uint64_t> capture_time_ns;
};
using FrameProvider = std::function<std::optional<InputFrame>()>;

// A sequence: sample every frame, filter in time, and write entry k aligned with input k. The
// filter's output after frame t estimates frame t - D (D = its delay, rounded to frames), so
// entry k is the output after frame k + D; past the last frame the stream is held (the last
// lights are fed D more times, as a camera holding its picture would).
void sampleSequence(const FrameProvider& nextFrame, InputFrame first, const MapSamplerOptions& o) {
  const double fps = o.processing.fps;
  // Cells: each frame's cell list of N, filtered as one level.
  const FrameProcessorOptions po = singleListOptions(frameProcessorOptions(o.processing));
  FrameProcessor processor(po);
  const TemporalFilter& filter = processor.filter();
  const std::size_t delay = static_cast<std::size_t>(std::lround(filter.delayFrames()));
  const double periodNs = 1e9 / fps;

  std::vector<LightFrame> frames;
  std::vector<ShCoefficients> sh;  // per input frame (entry k is aligned with input k)
  std::deque<PolarMap> pendingMaps;  // maps whose aligned output is not out yet (for previews)
  const bool perFramePreview = o.previewPath.find('%') != std::string::npos;
  auto emit = [&](const LightSet& lights, std::span<const float> extent) {
    const std::size_t k = frames.size();
    if (!o.previewPath.empty() && !pendingMaps.empty()) {
      if (perFramePreview || k == 0) {
        char path[4096];
        std::snprintf(path, sizeof path, o.previewPath.c_str(), static_cast<int>(k));
        writePreviewOrFail(perFramePreview ? path : o.previewPath, pendingMaps.front(), lights);
      }
      pendingMaps.pop_front();
    }
    frames.push_back({k, lights, std::vector<float>(extent.begin(), extent.end())});
  };

  SingleChannelMonitor channels;
  std::optional<InputFrame> input = std::move(first);
  std::size_t t = 0;
  std::uint64_t lastTimeNs = 0;
  double sampleMs = 0.0;
  while (input && (o.maxFrames == 0 || t < o.maxFrames)) {
    reportChannels(o, channels, input->map, "frame " + std::to_string(t));
    const double t0 = nowSeconds();
    // Capture times drive the filter's gap detection; files have none, so frames are regular.
    lastTimeNs = input->capture_time_ns.value_or(
        static_cast<std::uint64_t>(std::llround(static_cast<double>(t) * periodNs)));
    const FrameLights& out = processor.process(input->map, lastTimeNs);
    sampleMs += 1e3 * (nowSeconds() - t0);
    sh.push_back(out.sh);
    if (!o.previewPath.empty()) pendingMaps.push_back(std::move(input->map));
    if (t >= delay) emit(singleList(out, po.weighting), singleListExtent(out, po.weighting));
    if ((t + 1) % 100 == 0) info(o, fmt::format("{} frames", t + 1));
    ++t;
    input = (o.maxFrames != 0 && t >= o.maxFrames) ? std::nullopt : nextFrame();
  }
  // Past the last frame the stream is held, so entry k exists for every input k.
  const std::size_t inputFrames = t;
  for (; frames.size() < inputFrames; ++t) {
    lastTimeNs += static_cast<std::uint64_t>(std::llround(periodNs));
    const FrameLights& out = processor.hold(lastTimeNs);
    if (t >= delay) emit(singleList(out, po.weighting), singleListExtent(out, po.weighting));
  }

  const std::string filterName(filterChoiceName(o.processing.filter));
  JsonMeta meta;
  meta.set("fps", fps)
      .set("filter", filterName)
      .set("filter_delay_frames", filter.delayFrames())
      .set("filter_delay_ms", filter.delayMs())
      .set("aligned_by_frames", static_cast<std::int64_t>(delay))
      .set("method", std::string(methodName(po.sample.method)))
      .set("pattern", std::string(patternName(po.sample.pattern)))
      .set("weights", std::string(weightingName(po.weighting)))
      .set("lights", static_cast<std::int64_t>(po.sample.count))
      .set("polar", polarSizeName(o.processing.polar));
  sh.resize(frames.size());
  Result<std::string> json = sequenceToJson(frames, &meta, sh);
  if (!json) fail(json.status());
  writeText(o.jsonPath, json.value());
  info(o, fmt::format("{} frames, {} lights each ({}, {}), filter {} (delay {:.3g} frames = "
                      "{:.4g} ms at {:g} fps), {:.3f} ms per frame",
                      inputFrames, po.sample.count, methodName(po.sample.method),
                      patternName(po.sample.pattern), filterName, filter.delayFrames(),
                      filter.delayMs(), fps,
                      sampleMs / static_cast<double>(std::max<std::size_t>(1, inputFrames))));
  if (channels.framesSeen() > 0) {
    warn(o, fmt::format("{} of {} frames had a single-channel hot region", channels.framesSeen(),
                        inputFrames));
  }
}

template <class Fn>
Status guarded(const MapSamplerOptions& o, Fn&& fn) {
  if (Status s = checkSamplerOptions(o); !s) return s;
  try {
    fn();
  } catch (const Failure& f) {
    return makeError(f.code, f.what());
  }
  return {};
}

}  // namespace

Status checkSamplerOptions(const MapSamplerOptions& o) {
  const auto bad = [](const std::string& what) {
    return Status(makeError(ErrorCode::kInvalidArgument, what));
  };
  if (o.targetError < 0.0 || !std::isfinite(o.targetError)) {
    return bad("--target-error must be a positive relative error, e.g. 0.05");
  }
  const double fps = o.processing.fps;
  if (!(fps > 0.0) || !std::isfinite(fps) || fps > 1000.0) return bad("--fps must be in (0, 1000]");
  if (o.processing.lights < 1) return bad("--lights must be at least 1");
  if (o.maxLights < 1) return bad("--max-lights must be at least 1");
  return {};
}

Status sampleMaps(const std::vector<std::string>& inputs, const MapSamplerOptions& options) {
  return guarded(options, [&] {
    if (inputs.empty()) {
      fail(ErrorCode::kInvalidArgument, "no input: give a map (or several) or --source KIND:ARG");
    }
    MapSamplerOptions o = options;
    MapSequence sequence(inputs, o.processing.polar, o);
    const bool isSequence = sequence.isVideo() || sequence.knownCount() > 1 ||
                            inputs.size() > 1 || std::filesystem::is_directory(inputs.front());
    std::string name;
    std::optional<PolarMap> first = sequence.next(name);
    if (!first) fail(ErrorCode::kEmpty, inputs.front() + ": no frames");
    if (o.targetError > 0.0) o.processing.lights = chooseCount(*first, name, o);
    if (!isSequence) {
      sampleOne(*first, name, sequence.lastWasPolar(), o);
      return;
    }
    const FrameProvider next = [&]() -> std::optional<InputFrame> {
      std::optional<PolarMap> m = sequence.next(name);
      if (!m) return std::nullopt;
      return InputFrame{std::move(*m), std::nullopt};
    };
    sampleSequence(next, InputFrame{std::move(*first), std::nullopt}, o);
  });
}

Status samplePipeline(CapturePipeline& pipeline, const std::string& described,
                      const MapSamplerOptions& options) {
  return guarded(options, [&] {
    const FrameProvider next = [&]() -> std::optional<InputFrame> {
      std::optional<CapturedFrame> f = pipeline.next();
      if (!f) return std::nullopt;
      return InputFrame{std::move(f->map), f->capture_time_ns};
    };
    std::optional<InputFrame> first = next();
    if (!first) {
      fail(ErrorCode::kEmpty,
           described + ": no usable frame" +
               (pipeline.finalError().empty() ? "" : " (" + pipeline.finalError() + ")"));
    }
    MapSamplerOptions o = options;
    if (o.targetError > 0.0) o.processing.lights = chooseCount(first->map, described, o);
    sampleSequence(next, std::move(*first), o);
  });
}

}  // namespace ls::capture
