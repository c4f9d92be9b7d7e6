#pragma once
// Image files without OpenCV: 8-bit RGBA PNG through libpng and linear float RGB OpenEXR.
// Pixel rows are top-down (row 0 is the top of the image), as Renderer::readLinear/readDisplay
// return them.
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "ls/core/result.h"

namespace ls::render {

/// rgba.size() must be width * height * 4. Errors: one line naming the file.
Status writePng(const std::filesystem::path& path, int width, int height,
                std::span<const std::uint8_t> rgba);
/// rgb.size() must be width * height * 3, linear radiance; written as 32-bit float R, G, B
/// (ZIP compression).
Status writeExr(const std::filesystem::path& path, int width, int height,
                std::span<const float> rgb);

struct FloatImage {
  int width = 0, height = 0;
  std::vector<float> rgb;  ///< width * height * 3, top-down
};
/// Reads R, G, B of an OpenEXR file (missing channels are 0), for tests and tools.
Result<FloatImage> readExr(const std::filesystem::path& path);
/// Reads an 8- or 16-bit RGB(A) PNG as R, G, B scaled to [0, 1] by the full range (alpha
/// dropped; no sRGB decoding: the values as stored), for tests and tools.
Result<FloatImage> readPng(const std::filesystem::path& path);

}  // namespace ls::render
