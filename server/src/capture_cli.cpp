#include "capture_cli.h"

#include "ls/cli/options.h"
#include "ls/core/animation.h"

#include <algorithm>
#include <optional>

#include <spdlog/spdlog.h>

#include "ls/capture/lens.h"
#include "ls/capture/response.h"

namespace ls::cli {

const std::string kAnimationChoices =
    "static | rotate | flicker | noise | blink | seam-sun | occluder";

void addCaptureOptions(CLI::App& cmd, CaptureCliOptions& o) {
  cmd.add_option("--lens", o.lensPath, "Sources: lens file (calibrate fisheye/equidistant)");
  cmd.add_option("--response", o.responsePath,
                 "Sources: sensor response file (calibrate photometric/merge)");
  cmd.add_option("--animation", o.animation, "synth source: " + kAnimationChoices)
      ->check(nameCheck([](const std::string& n) { return parseAnimation(n).has_value(); },
                        kAnimationChoices));
  cmd.add_option("--seed", o.seed, "synth source: noise seed")->capture_default_str();
  cmd.add_flag("--loop", o.loop, "files / video sources: start again after the last frame");
}

capture::CapturePipeline openCapture(const CaptureCliOptions& o, double fps, Size2 polar) {
  std::optional<capture::Response> response;
  if (!o.responsePath.empty()) {
    Result<capture::Response> r = capture::readResponse(o.responsePath);
    if (!r) throw UserError(r.error());
    response = std::move(r.value());
  }
  std::optional<capture::FisheyeLens> lens;
  if (!o.lensPath.empty()) {
    Result<capture::FisheyeLens> l = capture::readLens(o.lensPath);
    if (!l) throw UserError(l.error());
    lens = l.value();
  }
  capture::SourceOptions so;
  so.fps = fps;
  so.pace = false;  // the caller paces (offline: not at all)
  so.animation = o.animation;
  so.seed = o.seed;
  so.loop = o.loop;
  so.hostClock = o.hostClock;
  if (response && response->model() != capture::Response::Model::Identity) {
    so.codeBits = response->bits();
  }
  Result<std::unique_ptr<capture::FrameSource>> source = capture::openSource(o.source, so);
  if (!source) throw UserError(source.error());
  capture::PipelineOptions po;
  po.unwarp.polarWidth = polar.width;
  po.unwarp.polarHeight = polar.height;
  Result<capture::CapturePipeline> opened =
      capture::CapturePipeline::open(std::move(source.value()), lens, response, po);
  if (!opened) throw UserError(opened.error());
  capture::CapturePipeline pipeline = std::move(opened.value());
  pipeline.setWarningHandler([](const std::string& line) { spdlog::warn("{}", line); });
  pipeline.setNoteHandler([](const std::string& line) { spdlog::info("{}", line); });
  spdlog::info("{}: lens covers {} of {} polar cells", pipeline.source().describe(),
               pipeline.unwarper().cellMask().size() - pipeline.unwarper().maskedCells(),
               pipeline.unwarper().cellMask().size());
  return pipeline;
}

std::string describeStats(const capture::PipelineStats& s) {
  const double n = static_cast<double>(std::max<std::uint64_t>(1, s.frames));
  return fmt::format(
      "{} frames calibrated, {} skipped ({} source errors, {} invalid, {} black, {} saturated); "
      "capture {:.3f} ms, calibrate + unwarp {:.3f} ms per frame",
      s.frames, s.skipped(), s.sourceErrors, s.invalid, s.black, s.saturated, s.captureMs / n,
      s.calibrateMs / n);
}

}  // namespace ls::cli
