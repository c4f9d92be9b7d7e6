#pragma once
// One image file -> RawFrame reader for the capture layer (files: source, calibrate merge):
// integer files keep their codes (8-bit -> Mono8/Rgb8, 16-bit -> Mono16/Rgb16, bitDepth the
// container's), BGR(A) -> RGB with alpha dropped; float TIFFs become RgbFloat (grey spread to
// RGB). EXR/HDR/PFM go through ls::readImage instead (readFloatImageFrame). Errors are one
// line starting with the path.
#include <filesystem>

#include "ls/capture/frame_source.h"

namespace ls::capture {

/// Integer (and float TIFF) files through OpenCV's imread, codes as they are.
Result<RawFrame> readImageFrame(const std::filesystem::path& path);
/// Float radiance files (EXR, HDR, PFM) through ls_io, as an RgbFloat frame.
Result<RawFrame> readFloatImageFrame(const std::filesystem::path& path);

}  // namespace ls::capture
