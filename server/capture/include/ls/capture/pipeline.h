#pragma once
// The capture pipeline: source -> checks -> photometric calibration + unwarp (one fused pass)
// -> calibrated PolarMap. `sample --source` runs it offline; the streaming server runs the
// same object live. Bad frames never reach the light computation: each is skipped, counted
// by reason, and reported once through the warning callback; the stream goes on.
//
// Exposure and gain. Every source reports each frame's exposure_us and gain_db (RawFrame); the
// pipeline divides the calibrated radiance by them, whatever the source:
//   L = response.radiance(code) * (E_ref / exposure_us) / 10^((gain_db - G_ref) / 20)
// E_ref, G_ref: the response's reference_exposure_us / reference_gain_db when it states them
// (the synthetic camera's response does: 1000 us, 0 dB), else the first frame with a known
// exposure (said once through the note callback), so a constant-exposure source gives the
// response's own values. Radiance keeps the response's unit (relative radiance at the
// reference exposure). A frame with exposure_us = 0 (unknown) is not rescaled (said once).
//
// Codes need a response: integer frames with the identity response (no --response) end the
// stream with an error naming --response (they are sensor codes, not radiance); a response
// given for float frames (EXR/HDR: radiance already) is not applied, said once as a warning.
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
  double exposure_us = 0.0;          ///< the frame's exposure (0: unknown, not rescaled)
  double gain_db = 0.0;
  double radianceScale = 1.0;        ///< the factor the exposure and gain applied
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
  /// The same into a caller's frame: its map's storage (and the pipeline's frame buffer) are
  /// reused, so a stream allocates nothing per frame. False when the stream ended or failed for
  /// good (finalError()); `out` is then unspecified.
  bool next(CapturedFrame& out);
  const PipelineStats& stats() const;
  const std::string& finalError() const;
  const FrameSource& source() const;
  const Unwarper& unwarper() const;
  /// Called with one line for every skipped frame, and once for a response that float frames
  /// do not use.
  void setWarningHandler(std::function<void(const std::string&)> handler);
  /// Called once each with a line on how radiance is scaled (the exposure reference taken,
  /// exposure unknown).
  void setNoteHandler(std::function<void(const std::string&)> handler);

 private:
  struct Impl;
  explicit CapturePipeline(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::capture
