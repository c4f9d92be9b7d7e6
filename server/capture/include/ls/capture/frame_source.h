#pragma once
// Camera sources behind one small interface. A source yields RawFrames (sensor codes, not yet
// radiance); photometric calibration (response.h) turns them into radiance, the unwarp
// (unwarp.h) into a PolarMap. Sources are selected by "KIND:ARG" (openSource).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ls/core/result.h"

namespace ls::capture {

struct FisheyeLens;
class Response;

enum class PixelFormat {
  Mono8,
  Mono16,     ///< 16-bit container; the code range is RawFrame::bitDepth bits (e.g. 12)
  Rgb8,
  Rgb16,
  BayerRG8,   ///< Bayer mosaics, demosaiced to RGB by toFloatRgb()
  BayerGR8,
  BayerGB8,
  BayerBG8,
  BayerRG16,
  BayerGR16,
  BayerGB16,
  BayerBG16,
  RgbFloat,   ///< linear float RGB already (HDR files): the response is the identity
};

const char* pixelFormatName(PixelFormat f);
int bytesPerPixel(PixelFormat f);
int channelCount(PixelFormat f);  ///< 1 for mono and Bayer, 3 for RGB

/// One frame as the sensor delivered it.
struct RawFrame {
  int width = 0;
  int height = 0;
  PixelFormat format = PixelFormat::Mono16;
  int bitDepth = 16;               ///< significant bits of integer codes
  std::vector<std::uint8_t> data;  ///< width * height * bytesPerPixel, row-major, tightly packed
  std::uint64_t sequence = 0;          ///< frame counter of the source
  std::uint64_t capture_time_ns = 0;   ///< monotonic clock of the capture host
  /// Exposure time of this frame, microseconds; 0 when unknown. The pipeline divides radiance
  /// by it (relative to the response's reference exposure, see pipeline.h), so a source must
  /// report the exposure the frame was taken with, not the one last set.
  double exposure_us = 0.0;
  /// Sensor gain of this frame, dB of amplitude (linear factor 10^(gain_db / 20)); 0 = unity
  /// (also when unknown).
  double gain_db = 0.0;

  /// Checks that data matches width, height and format: an error names the mismatch.
  Status validate() const;
};

/// What FrameSource::nextInto() delivered: a frame, or the end of the stream.
enum class Delivery { Frame, Ended };

/// Counters every source keeps (what a user sees in the server's statistics).
struct SourceStats {
  std::uint64_t delivered = 0;    ///< frames handed to the pipeline
  std::uint64_t completed = 0;    ///< complete buffers received from the device
  std::uint64_t failures = 0;     ///< buffers that failed (timeouts, errors)
  std::uint64_t incomplete = 0;   ///< partial buffers rejected (missing packets)
  std::uint64_t missingPackets = 0;
  std::uint64_t underruns = 0;    ///< no free buffer when a frame arrived
  std::uint64_t stale = 0;        ///< complete frames passed over for a newer one (never queued)
  std::uint64_t skipped = 0;      ///< frames rejected by checks (size, format, black, ...)
  std::uint64_t reconnects = 0;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Blocks until the next frame. std::nullopt: the stream ended (files without --loop). An
  /// error: this frame failed; the caller may call next() again (the stream goes on) unless
  /// the error is fatal (fatal() then returns true).
  virtual Result<std::optional<RawFrame>> next() = 0;
  /// The same into a caller's frame whose storage is reused when the size repeats (the
  /// per-frame path of CapturePipeline: no allocation per frame). Delivery::Ended when the
  /// stream ended; on error `out` is unspecified. The default moves next()'s frame in; sources
  /// that copy out of a device buffer (Aravis) override it to copy into out.data instead.
  virtual Result<Delivery> nextInto(RawFrame& out);
  virtual bool fatal() const { return false; }
  /// "KIND:ARG" plus what was found (camera model, file count, ...), one line.
  virtual std::string describe() const = 0;
  virtual SourceStats stats() const = 0;
  /// Nominal frame rate, Hz (0 when unknown).
  virtual double fps() const = 0;
  /// A source that knows its own calibration (the synthetic camera) returns it here; the
  /// pipeline uses it when no lens / response file is given. nullptr: none.
  virtual const FisheyeLens* ownLens() const { return nullptr; }
  virtual const Response* ownResponse() const { return nullptr; }
};

struct SourceOptions {
  double fps = 21.0;            ///< frame rate for file sequences and the synthetic camera
  bool loop = false;            ///< files: start again after the last
  double exposure_us = 0.0;     ///< cameras: 0 keeps the device's setting
  double gain_db = -1.0;        ///< cameras: < 0 keeps the device's setting
  std::string animation;        ///< synth: animation name (animation.h), empty = static
  std::uint64_t seed = 1;       ///< synth: noise stream
  /// files and video files: sleep until each frame's time (frame k at k / fps after the first;
  /// a video file uses its own rate). Live serving wants this; offline runs (sample --source)
  /// set false to read frames as fast as they load.
  bool pace = true;
  /// synth: stamp capture_time_ns with the host's monotonic clock (steady_clock, the clock of
  /// every camera source and of publish times) when next() has produced the frame, as a camera
  /// stamps it; false: frame t at t / fps from 0 (SynthCamera's own times: offline runs and
  /// tests whose results must not depend on how fast the machine renders).
  bool hostClock = true;
  /// cameras: pixel format to select. Aravis: a GenICam name ("Mono16", "BayerRG12"), empty keeps
  /// the device's. libcamera: "raw" for the sensor's Bayer stream, else a libcamera format
  /// name, empty = BGR888.
  std::string pixelFormat;
  double cameraFps = 0.0;            ///< Aravis: AcquisitionFrameRate to set, Hz; 0 keeps it
  double reconnectTimeout_s = 30.0;  ///< Aravis: fatal once the camera has been lost this long
  int packetSize = 0;           ///< GigE cameras: GVSP packet size, bytes; 0 = negotiate the largest
  /// files: significant bits of 16-bit codes (12 for the synth camera's PNGs; set it to the
  /// response's bits). 0: a PNG's sBIT chunk when it has one, else the container's 16.
  int codeBits = 0;
};

/// Opens "files:GLOB", "video:PATH|DEVICE", "aravis:ID", "libcamera:ID", "synth:MAP". Kinds
/// that were not built say so.
Result<std::unique_ptr<FrameSource>> openSource(const std::string& spec,
                                                const SourceOptions& options);

}  // namespace ls::capture
