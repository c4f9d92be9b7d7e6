// lightstream-server sample: environment map(s) -> ordered light list JSON (+ preview).
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <functional>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "capture_cli.h"
#include "cli_common.h"
#include "ls/capture/pipeline.h"
#include "ls/core/channel_check.h"
#include "ls/core/lights.h"
#include "ls/core/reference.h"
#include "ls/core/frame_processor.h"
#include "ls/core/light_count.h"
#include "ls/core/temporal_filter.h"
#include "ls/io/image_io.h"
#include "ls/io/light_json.h"
#include "ls/io/preview.h"
#include "ls/io/sequence.h"

namespace ls::cli {
namespace {

struct SampleCommandOptions {
  std::vector<std::string> inputs;
  SampleOptions sample;  // count, method, pattern
  // Defaults chosen on the bench's tuning half (issue 11; docs/results.md "Defaults").
  std::string method = "standard";
  std::string pattern = "sobol";
  std::string weights = "cells";
  std::string cellDirection = "centroid";
  FrameProcessorOptions processing;  // weighting and cell options, from weights / cellDirection
  std::string polar = "360x90";
  std::string jsonPath;     // empty: stdout
  std::string previewPath;  // empty: none
  double targetError = 0.0; // 0: off
  std::string metric = "diffuse";
  std::size_t maxLights = 16384;
  double fps = 21.0;
  std::string filter = "fir";
  std::size_t maxFrames = 0;  // 0: all
  CaptureCliOptions capture;  // --source KIND:ARG instead of maps, and its calibration
};

// The frames of a sequence, one PolarMap at a time: a list of map files or a video.
class MapSequence {
 public:
  MapSequence(const std::vector<std::string>& inputs, Size2 polar) : polar_(polar) {
    if (inputs.size() == 1 && isVideoSource(inputs.front())) {
      Result<VideoReader> v = VideoReader::open(inputs.front());
      if (!v) throw UserError(v.error());
      video_ = std::make_unique<VideoReader>(std::move(v.value()));
      return;
    }
    Result<std::vector<std::filesystem::path>> files = expandInputs(inputs);
    if (!files) throw UserError(files.error());
    files_ = std::move(files.value());
  }
  bool isVideo() const { return video_ != nullptr; }
  /// Frame count if known in advance (files), else 0.
  std::size_t knownCount() const { return files_.size(); }
  double videoFps() const { return video_ ? video_->fps() : 0.0; }

  /// The next map, or nullopt at the end. `name` says where it came from.
  std::optional<PolarMap> next(std::string& name) {
    if (video_) {
      Result<std::optional<Image>> frame = video_->next();
      if (!frame) throw UserError(frame.error());
      if (!frame.value()) return std::nullopt;
      Image& img = *frame.value();
      const SanitizeReport s = sanitizeEnvironmentImage(img, polar_.width, polar_.height);
      name = video_->source() + "#" + std::to_string(index_++);
      report(name, s);
      if (img.width == polar_.width && img.height == polar_.height) return polarFromImage(img);
      return polarFromEquirect(img, polar_.width, polar_.height);
    }
    if (index_ >= files_.size()) return std::nullopt;
    name = files_[index_++].string();
    Result<LoadedMap> loaded = loadEnvironmentMap(name, polar_.width, polar_.height);
    if (!loaded) throw UserError(loaded.error());
    report(name, loaded->sanitized);
    wasPolar_ = loaded->wasPolar;
    return std::move(loaded->map);
  }
  bool lastWasPolar() const { return wasPolar_; }

 private:
  static void report(const std::string& name, const SanitizeReport& s) {
    if (s.total() > 0) {
      spdlog::warn("{}: sanitised {} pixel values to 0 ({} NaN, {} infinite, {} negative)", name,
                   s.total(), s.nan, s.infinite, s.negative);
    }
  }
  Size2 polar_;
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
  if (!out) throw UserError(path + ": cannot open for writing");
  out << text;
  if (!out.flush()) throw UserError(path + ": write failed");
}

// Model only what the scene requires: the smallest Halton-friendly N whose error against the
// exact quadrature of this map is at most the target (ls_core's chooseLightCount).
// With --weights cells the candidates are the cell-integrated lists (what sample then writes).
std::size_t chooseCount(const PolarMap& map, const std::string& name,
                        const SampleCommandOptions& o) {
  const ErrorMetric metric = parseErrorMetric(o.metric).value_or(ErrorMetric::Diffuse);
  FrameProcessorOptions po = o.processing;
  po.sample = o.sample;
  const LightCountChoice c = chooseLightCount(map, po, metric, o.targetError, o.maxLights);
  const std::string weights(weightingName(po.weighting));
  if (c.reached && c.previous > 0) {
    spdlog::info("{}: target {} error {:.4g} (against the exact quadrature) reached with N = {} "
                 "{} lights (error {:.4g}); N = {}, the next smaller Halton-friendly count, "
                 "misses it (error {:.4g})",
                 name, o.metric, o.targetError, c.count, weights, c.error, c.previous,
                 c.previousError);
  } else if (c.reached) {
    spdlog::info("{}: target {} error {:.4g} (against the exact quadrature) reached with N = {} "
                 "{} lights (error {:.4g}), the smallest count", name, o.metric, o.targetError,
                 c.count, weights, c.error);
  } else {
    spdlog::warn("{}: target {} error {:.4g} not reached up to N = {}; using N = {} (error {:.4g})",
                 name, o.metric, o.targetError, o.maxLights, c.count, c.error);
  }
  return c.count;
}

// A hot region whose power is in one channel (ls/core/channel_check.h): a warning when it
// appears (for one map: if it has one), a line when it clears in a sequence.
void reportChannels(SingleChannelMonitor& monitor, const PolarMap& map, const std::string& name) {
  switch (monitor.update(map)) {
    case SingleChannelMonitor::Event::Appeared:
      spdlog::warn("{}: {}", name, monitor.describe());
      break;
    case SingleChannelMonitor::Event::Cleared:
      spdlog::info("{}: no single-channel hot region any more", name);
      break;
    case SingleChannelMonitor::Event::None: break;
  }
}

void writePreviewOrThrow(const std::string& path, const PolarMap& map, const LightSet& lights) {
  if (Status st = writePreview(path, map, lights); !st) throw UserError(st.error());
}

// One map: a single-frame light list.
void sampleOne(const PolarMap& map, const std::string& name, bool wasPolar,
               const SampleCommandOptions& o) {
  // The per-frame path every command shares; a single map has no temporal filter.
  FrameProcessorOptions po = o.processing;
  po.sample = o.sample;
  po.filter.kind = FilterKind::None;
  FrameProcessor processor(singleListOptions(po));
  SingleChannelMonitor channels;
  reportChannels(channels, map, name);
  const double t0 = nowSeconds();
  const FrameLights& result = processor.process(map, 0);
  const double ms = 1e3 * (nowSeconds() - t0);
  const LightSet& lights = singleList(result, po.weighting);

  Result<std::string> json =
      lightsToJson(lights, nullptr, &result.sh, singleListExtent(result, po.weighting));
  if (!json) throw UserError(json.error());
  writeText(o.jsonPath, json.value());

  const IrradianceReference ref(map);
  const double diffuse = diffuseError(lights, ref, referenceNormals());
  spdlog::info("{}: {} lights ({}, {}, {} weights, {}x{}{}), power rgb ({:.6g}, {:.6g}, {:.6g}) "
               "Y {:.6g}, diffuse error {:.4g}, {:.3f} ms",
               name, lights.size(), methodName(o.sample.method), patternName(o.sample.pattern),
               weightingName(po.weighting), map.width, map.height,
               wasPolar ? ", read as polar map" : "", result.mapPower.x, result.mapPower.y,
               result.mapPower.z, result.mapLuminance, diffuse, ms);
  if (!o.previewPath.empty()) {
    writePreviewOrThrow(o.previewPath, map, lights);
    spdlog::info("preview written to {}", o.previewPath);
  }
}


// A sequence: sample every frame, filter in time, and write entry k aligned with input k. The
// filter's output after frame t estimates frame t - D (D = its delay, rounded to frames), so
// entry k is the output after frame k + D; past the last frame the stream is held (the last
// lights are fed D more times, as a camera holding its picture would).
// One input frame of a sequence: the map, and its capture time when the source knows it.
struct InputFrame {
  PolarMap map;
  std::optional<std::uint64_t> capture_time_ns;
};
using FrameProvider = std::function<std::optional<InputFrame>()>;

void sampleSequence(const FrameProvider& nextFrame, InputFrame first,
                    const SampleCommandOptions& o) {
  FrameProcessorOptions po = o.processing;
  po.sample = o.sample;
  po.filter.fps = o.fps;
  po.filter.kind = filterFromName(o.filter, o.fps);
  po = singleListOptions(po);  // Cells: each frame's cell list of N, filtered as one level
  FrameProcessor processor(po);
  const TemporalFilter& filter = processor.filter();
  const std::size_t delay = static_cast<std::size_t>(std::lround(filter.delayFrames()));
  const double periodNs = 1e9 / o.fps;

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
        writePreviewOrThrow(perFramePreview ? path : o.previewPath, pendingMaps.front(), lights);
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
    reportChannels(channels, input->map, "frame " + std::to_string(t));
    const double t0 = nowSeconds();
    // Capture times drive the filter's gap detection; files have none, so frames are regular.
    lastTimeNs = input->capture_time_ns.value_or(
        static_cast<std::uint64_t>(std::llround(static_cast<double>(t) * periodNs)));
    const FrameLights& out = processor.process(input->map, lastTimeNs);
    sampleMs += 1e3 * (nowSeconds() - t0);
    sh.push_back(out.sh);
    if (!o.previewPath.empty()) pendingMaps.push_back(std::move(input->map));
    if (t >= delay) emit(singleList(out, po.weighting), singleListExtent(out, po.weighting));
    if ((t + 1) % 100 == 0) spdlog::info("{} frames", t + 1);
    ++t;
    input = (o.maxFrames != 0 && t >= o.maxFrames) ? std::nullopt : nextFrame();
  }
  // Past the last frame the stream is held (the last lights are fed D more times, as a camera
  // holding its picture would), so entry k exists for every input k.
  const std::size_t inputFrames = t;
  for (; frames.size() < inputFrames; ++t) {
    lastTimeNs += static_cast<std::uint64_t>(std::llround(periodNs));
    const FrameLights& out = processor.hold(lastTimeNs);
    if (t >= delay) emit(singleList(out, po.weighting), singleListExtent(out, po.weighting));
  }

  JsonMeta meta;
  meta.set("fps", o.fps)
      .set("filter", std::string(o.filter))
      .set("filter_delay_frames", filter.delayFrames())
      .set("filter_delay_ms", filter.delayMs())
      .set("aligned_by_frames", static_cast<std::int64_t>(delay))
      .set("method", std::string(methodName(o.sample.method)))
      .set("pattern", std::string(patternName(o.sample.pattern)))
      .set("weights", std::string(weightingName(po.weighting)))
      .set("lights", static_cast<std::int64_t>(o.sample.count))
      .set("polar", o.polar);
  sh.resize(frames.size());
  Result<std::string> json = sequenceToJson(frames, &meta, sh);
  if (!json) throw UserError(json.error());
  writeText(o.jsonPath, json.value());
  spdlog::info("{} frames, {} lights each ({}, {}), filter {} (delay {:.3g} frames = {:.4g} ms at "
               "{:g} fps), {:.3f} ms per frame",
               inputFrames, o.sample.count, methodName(o.sample.method),
               patternName(o.sample.pattern), o.filter, filter.delayFrames(), filter.delayMs(),
               o.fps, sampleMs / static_cast<double>(std::max<std::size_t>(1, inputFrames)));
  if (channels.framesSeen() > 0) {
    spdlog::warn("{} of {} frames had a single-channel hot region", channels.framesSeen(),
                 inputFrames);
  }
}

// A camera source through the capture pipeline (calibration, unwarp), then as a sequence.
void sampleSource(const SampleCommandOptions& o, Size2 polar) {
  // Offline: the synthetic camera's frame times (t / fps), so that the temporal filter sees the
  // same steps however fast this machine renders.
  CaptureCliOptions capture = o.capture;
  capture.hostClock = false;
  capture::CapturePipeline pipeline = openCapture(capture, o.fps, polar);
  const std::string described = pipeline.source().describe();
  const FrameProvider next = [&]() -> std::optional<InputFrame> {
    std::optional<capture::CapturedFrame> f = pipeline.next();
    if (!f) return std::nullopt;
    return InputFrame{std::move(f->map), f->capture_time_ns};
  };
  std::optional<InputFrame> first = next();
  if (!first) {
    throw UserError(described + ": no usable frame" +
                    (pipeline.finalError().empty() ? "" : " (" + pipeline.finalError() + ")"));
  }
  SampleCommandOptions chosen = o;
  if (o.targetError > 0.0) chosen.sample.count = chooseCount(first->map, described, o);
  sampleSequence(next, std::move(*first), chosen);
  spdlog::info("{}: {}", described, describeStats(pipeline.stats()));
  if (!pipeline.finalError().empty()) {
    spdlog::warn("{}: stopped: {}", described, pipeline.finalError());
  }
}

void runSample(SampleCommandOptions& o) {
  const Size2 polar = parseSize(o.polar);
  o.sample.method = methodFromName(o.method);
  o.sample.pattern = patternFromName(o.pattern);
  const Result<Weighting> weighting = weightingFromName(o.weights);
  if (!weighting) throw UserError("--weights: " + weighting.error());
  o.processing.weighting = weighting.value();
  const std::optional<CellDirection> direction = parseCellDirection(o.cellDirection);
  if (!direction) {
    throw UserError("unknown --cell-direction '" + o.cellDirection + "' (centroid, sampled)");
  }
  o.processing.cells.direction = *direction;
  if (!parseErrorMetric(o.metric)) {
    throw UserError("unknown --metric '" + o.metric + "' (diffuse, shadow)");
  }
  if (o.targetError < 0.0 || !std::isfinite(o.targetError)) {
    throw UserError("--target-error must be a positive relative error, e.g. 0.05");
  }
  if (!(o.fps > 0.0) || !std::isfinite(o.fps) || o.fps > 1000.0) {
    throw UserError("--fps must be in (0, 1000]");
  }
  filterFromName(o.filter, o.fps);  // checked before any work

  if (!o.capture.source.empty()) {
    if (!o.inputs.empty()) throw UserError("give either maps or --source, not both");
    sampleSource(o, polar);
    return;
  }
  if (o.inputs.empty()) throw UserError("no input: give a map (or several) or --source KIND:ARG");
  MapSequence sequence(o.inputs, polar);
  const bool isSequence = sequence.isVideo() || sequence.knownCount() > 1 ||
                          o.inputs.size() > 1 ||
                          std::filesystem::is_directory(o.inputs.front());
  std::string name;
  std::optional<PolarMap> first = sequence.next(name);
  if (!first) throw UserError(o.inputs.front() + ": no frames");

  if (o.targetError > 0.0) o.sample.count = chooseCount(*first, name, o);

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
}

}  // namespace

void addSampleCommand(CLI::App& app) {
  auto o = std::make_shared<SampleCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "sample", "Sample an HDR environment map into an ordered list of directional lights");
  cmd->add_option("maps", o->inputs,
                  "Environment map (.exr/.hdr): a full-sphere equirect map, or a map of exactly "
                  "the --polar size read as a PolarMap. Several maps, a folder (sorted by name), "
                  "a glob or a video file make a sequence: {\"frames\": [...]}");
  cmd->add_option("-n,--lights", o->sample.count, "Number of lights N")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 20));
  cmd->add_option("--method", o->method, "havran | standard | median-cut")->capture_default_str();
  cmd->add_option("--pattern", o->pattern, "halton | halton-relaxed | sobol")
      ->capture_default_str();
  cmd->add_option("--weights", o->weights,
                  "equal: every light carries 1/N of the power (the progressive list); cells: "
                  "the first N positions, each light given the power of its spherical Voronoi "
                  "cell (power conserved exactly; the list of N is not a prefix of 2N's)")
      ->capture_default_str();
  cmd->add_option("--cell-direction", o->cellDirection,
                  "With --weights cells: centroid (the cell's power-weighted mean direction) | "
                  "sampled (keep the sampled position)")
      ->capture_default_str();
  cmd->add_option("--polar", o->polar, "PolarMap size WxH (phi x theta)")->capture_default_str();
  cmd->add_option("--json", o->jsonPath, "Write the light list JSON here (default: stdout)");
  cmd->add_option("--preview", o->previewPath,
                  "Write a PNG: the map in angular fisheye projection with the lights");
  cmd->add_option("--target-error", o->targetError,
                  "Pick the smallest Halton-friendly N whose relative error (--metric) against "
                  "the exact quadrature is at most E, for the chosen --weights (overrides "
                  "--lights); says which N and why");
  cmd->add_option("--metric", o->metric, "Error for --target-error: diffuse | shadow")
      ->capture_default_str();
  cmd->add_option("--max-lights", o->maxLights, "Largest N --target-error may pick")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--fps", o->fps, "Sequences: frame rate of the input, Hz")
      ->capture_default_str();
  cmd->add_option("--filter", o->filter,
                  "Sequences: temporal filter fir | iir | none (fir: the paper's taps at 21 "
                  "fps, a Parks-McClellan design at other rates)")
      ->capture_default_str();
  cmd->add_option("--frames", o->maxFrames, "Sequences: at most this many input frames (0: all)")
      ->capture_default_str();
  cmd->add_option("--source", o->capture.source,
                  "Camera source instead of maps: files:GLOB, video:PATH|DEVICE, aravis:ID, "
                  "libcamera:ID, synth:MAP (through calibration and unwarp)");
  addCaptureOptions(*cmd, o->capture);
  cmd->callback([o] { runSample(*o); });
}

}  // namespace ls::cli
