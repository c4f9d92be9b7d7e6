// lightstream-server sample: environment map(s) -> ordered light list JSON (+ preview).
// Option wiring only: the sampling of a map, a sequence or a camera is ls_capture's
// map_sampler.h.
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "capture_cli.h"
#include "cli_common.h"
#include "ls/capture/map_sampler.h"
#include "processing_cli.h"

namespace ls::cli {
namespace {

struct SampleCommandOptions {
  std::vector<std::string> inputs;
  capture::MapSamplerOptions sampler;
  CaptureCliOptions capture;  // --source KIND:ARG instead of maps, and its calibration
};

void runSample(SampleCommandOptions& o) {
  capture::MapSamplerOptions& s = o.sampler;
  s.info = [](const std::string& line) { spdlog::info("{}", line); };
  s.warn = [](const std::string& line) { spdlog::warn("{}", line); };
  if (Status st = capture::checkSamplerOptions(s); !st) throw UserError(st.error());
  if (o.capture.source.empty()) {
    if (Status st = capture::sampleMaps(o.inputs, s); !st) throw UserError(st.error());
    return;
  }
  if (!o.inputs.empty()) throw UserError("give either maps or --source, not both");
  // Offline: the synthetic camera's frame times (t / fps), so that the temporal filter sees the
  // same steps however fast this machine renders.
  CaptureCliOptions capture = o.capture;
  capture.hostClock = false;
  capture::CapturePipeline pipeline = openCapture(capture, s.processing.fps, s.processing.polar);
  const std::string described = pipeline.source().describe();
  if (Status st = capture::samplePipeline(pipeline, described, s); !st) {
    throw UserError(st.error());
  }
  spdlog::info("{}: {}", described, describeStats(pipeline.stats()));
  if (!pipeline.finalError().empty()) {
    spdlog::warn("{}: stopped: {}", described, pipeline.finalError());
  }
}

}  // namespace

void addSampleCommand(CLI::App& app) {
  auto o = std::make_shared<SampleCommandOptions>();
  capture::MapSamplerOptions& s = o->sampler;
  CLI::App* cmd = app.add_subcommand(
      "sample", "Sample an HDR environment map into an ordered list of directional lights");
  cmd->add_option("maps", o->inputs,
                  "Environment map (.exr/.hdr): a full-sphere equirect map, or a map of exactly "
                  "the --polar size read as a PolarMap. Several maps, a folder (sorted by name), "
                  "a glob or a video file make a sequence: {\"frames\": [...]}");
  addProcessingOptions(*cmd, s.processing);
  cmd->add_option("--json", s.jsonPath, "Write the light list JSON here (default: stdout)");
  cmd->add_option("--preview", s.previewPath,
                  "Write a PNG: the map in angular fisheye projection with the lights");
  cmd->add_option("--target-error", s.targetError,
                  "Pick the smallest Halton-friendly N whose relative error (--metric) against "
                  "the exact quadrature is at most E, for the chosen --weights (overrides "
                  "--lights); says which N and why")
      ->check(nonNegative());
  addEnumOption(*cmd, "--metric", s.metric, errorMetricNames(),
                "Error for --target-error");
  cmd->add_option("--max-lights", s.maxLights, "Largest N --target-error may pick")
      ->capture_default_str()
      ->check(integerIn(1, kMaxLights));
  cmd->add_option("--frames", s.maxFrames, "Sequences: at most this many input frames (0: all)")
      ->capture_default_str()
      ->check(integerIn(0, kMaxCount));
  cmd->add_option("--source", o->capture.source,
                  "Camera source instead of maps: files:GLOB, video:PATH|DEVICE, aravis:ID, "
                  "libcamera:ID, synth:MAP (through calibration and unwarp)");
  addCaptureOptions(*cmd, o->capture);
  cmd->callback([o] { runSample(*o); });
}

}  // namespace ls::cli
