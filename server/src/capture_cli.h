#pragma once
// The capture options shared by `sample --source` and `serve`: a source, its calibration files,
// and the synthetic camera's knobs; and the pipeline they open.
#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>

#include "cli_common.h"
#include "ls/capture/pipeline.h"

namespace ls::cli {

/// The synthetic source's animation names (ls/core/animation.h), for --help and errors.
extern const std::string kAnimationChoices;

struct CaptureCliOptions {
  std::string source;         ///< KIND:ARG
  std::string lensPath;       ///< empty: the source's own (synth) or an error
  std::string responsePath;   ///< empty: the source's own (synth) or identity (float frames)
  std::string animation;      ///< synth: animation name
  std::uint64_t seed = 1;     ///< synth: noise seed
  bool loop = false;          ///< files / video: start again after the last frame
  /// synth: capture times from the host clock (serve) or t / fps (offline sample runs)
  bool hostClock = true;
};

/// Adds --lens, --response, --animation, --seed, --loop (the caller adds --source itself, with its own
/// wording and whether it is required).
void addCaptureOptions(CLI::App& cmd, CaptureCliOptions& o);

/// Opens the source (unpaced: the caller paces) and the capture pipeline on it; user errors
/// throw UserError with one line. Warnings of skipped frames go to the log.
capture::CapturePipeline openCapture(const CaptureCliOptions& o, double fps, Size2 polar);

/// "12 frames calibrated, 1 skipped (...)": the pipeline's counters in one line.
std::string describeStats(const capture::PipelineStats& s);

}  // namespace ls::cli
