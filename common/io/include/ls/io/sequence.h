#pragma once
// Sequences of environment maps: lists of files (positional, a folder, or a glob) and video
// files or devices read with OpenCV.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ls/core/image.h"
#include "ls/core/result.h"

namespace ls {

/// Image extensions a folder listing picks up (lower case).
bool isImageFile(const std::filesystem::path& path);
/// Video containers (by extension) and V4L2 device nodes (/dev/video*).
bool isVideoSource(const std::string& input);

/// Expands inputs in the given order: a folder gives its image files sorted by name, a pattern
/// with * ? or [ gives its matches sorted by name, anything else is taken as one file (it must
/// exist). An input that matches nothing is an error.
Result<std::vector<std::filesystem::path>> expandInputs(const std::vector<std::string>& inputs);

/// A video frame's codes as decoded: row-major, tightly packed, grey (1 channel) or RGB (3; the
/// order converted from OpenCV's BGR, alpha dropped), 8 or 16 bits per sample.
struct VideoCodes {
  int width = 0;
  int height = 0;
  int channels = 0;        ///< 1 or 3
  int bytesPerSample = 0;  ///< 1 or 2
  std::vector<std::uint8_t> data;
};

/// The one wrapper of OpenCV's video reading (VideoCapture), for map sequences (next(): linear
/// RGB) and the capture layer's video: source (nextCodes(): the codes). A source is a video
/// file, a V4L2 device path (/dev/...) or a device index ("0" .. "999").
class VideoReader {
 public:
  /// Errors, one line starting with the source: missing file, unopenable file or device.
  static Result<VideoReader> open(const std::string& source);
  VideoReader(VideoReader&&) noexcept;
  VideoReader& operator=(VideoReader&&) noexcept;
  ~VideoReader();

  /// The next frame as linear RGB (8-bit frames decoded from sRGB, 16-bit frames scaled to
  /// [0, 1]), std::nullopt at the end of the stream, or an error.
  Result<std::optional<Image>> next();
  /// The next frame's codes, std::nullopt at the end of the stream, or an error (a frame of
  /// another sample type or channel count).
  Result<std::optional<VideoCodes>> nextCodes();
  /// Files: back to the first frame (false when the container cannot seek).
  bool rewind();
  /// Frame rate the container declares (0 when unknown).
  double fps() const;
  /// Frame size the container or device declares (0 when unknown).
  int width() const;
  int height() const;
  /// A device (path under /dev/ or an index), not a file.
  bool isDevice() const;
  const std::string& source() const;

 private:
  struct Impl;
  explicit VideoReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls
