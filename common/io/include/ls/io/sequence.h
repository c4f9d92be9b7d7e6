#pragma once
// Sequences of environment maps: lists of files (positional, a folder, or a glob) and video
// files or devices read with OpenCV.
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

/// Frames of a video file or device as linear RGB: 8-bit frames are decoded from sRGB,
/// 16-bit frames scaled to [0, 1]. Channel order is converted from OpenCV's BGR.
class VideoReader {
 public:
  static Result<VideoReader> open(const std::string& source);
  VideoReader(VideoReader&&) noexcept;
  VideoReader& operator=(VideoReader&&) noexcept;
  ~VideoReader();

  /// The next frame, std::nullopt at the end of the stream, or an error.
  Result<std::optional<Image>> next();
  /// Frame rate the container declares (0 when unknown).
  double fps() const;
  const std::string& source() const;

 private:
  struct Impl;
  explicit VideoReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls
