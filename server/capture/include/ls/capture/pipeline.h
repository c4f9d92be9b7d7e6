#pragma once
// The capture pipeline: source -> checks -> photometric calibration + unwarp (one fused pass)
// -> calibrated PolarMap. `sample --source` runs it offline; the streaming server runs the
// same object live. Bad frames never reach the light computation: each is skipped, counted
// by reason, and reported once through the warning callback; the stream goes on.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "ls/capture/frame_source.h"
#include "ls/capture/lens.h"
#include "ls/capture/response.h"
#include "ls/capture/unwarp.h"
#include "ls/core/polar_map.h"

namespace ls::capture {

struct PipelineOptions {
  UnwarpOptions unwarp;             ///< polar size and sub-pixel sampling
  /// A frame with more than this fraction of its pixels at the top code is saturated: its
  /// brightest light is unknown, so it is skipped.
  double saturatedFraction = 0.25;
  /// Source errors in a row after which the pipeline gives up (a vanished camera that the
  /// source itself does not call fatal).
  std::uint64_t maxConsecutiveErrors = 100;
};

/// Why frames were skipped, and how long the stages took (sums, for means).
struct PipelineStats {
  std::uint64_t frames = 0;          ///< calibrated maps produced
  std::uint64_t sourceErrors = 0;    ///< next() errors (unreadable file, lost packets, ...)
  std::uint64_t invalid = 0;         ///< size / format does not match the frame's data or lens
  std::uint64_t black = 0;           ///< every code zero
  std::uint64_t saturated = 0;       ///< too many codes at the top
  double captureMs = 0.0;            ///< time in the source's next()
  double calibrateMs = 0.0;          ///< checks + response + unwarp
  std::uint64_t skipped() const { return sourceErrors + invalid + black + saturated; }
};

struct CapturedFrame {
  PolarMap map;                      ///< calibrated radiance, upper hemisphere
  std::uint64_t sequence = 0;        ///< the source's frame counter
  std::uint64_t capture_time_ns = 0;
};

class CapturePipeline {
 public:
  /// lens / response: from files, or std::nullopt to take them from the source (the synthetic
  /// camera knows its own); a source that cannot supply them is an error naming the option.
  static Result<CapturePipeline> open(std::unique_ptr<FrameSource> source,
                                      std::optional<FisheyeLens> lens,
                                      std::optional<Response> response,
                                      const PipelineOptions& options = {});
  CapturePipeline(CapturePipeline&&) noexcept;
  CapturePipeline& operator=(CapturePipeline&&) noexcept;
  ~CapturePipeline();

  /// The next good frame, or std::nullopt when the stream ended or failed for good (then
  /// finalError() says why; empty for a normal end).
  std::optional<CapturedFrame> next();
  const PipelineStats& stats() const;
  const std::string& finalError() const;
  const FrameSource& source() const;
  const Unwarper& unwarper() const;
  /// Called with one line for every skipped frame.
  void setWarningHandler(std::function<void(const std::string&)> handler);

 private:
  struct Impl;
  explicit CapturePipeline(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::capture
