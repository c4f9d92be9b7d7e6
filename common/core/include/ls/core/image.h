#pragma once
// Plain linear-RGB float images.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "ls/core/sanitize.h"

namespace ls {

/// An interleaved linear RGB float image, row-major, row 0 at the top (the zenith for an
/// equirectangular map). Values are radiance in the caller's units.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<float> rgb;  ///< 3 * width * height values

  float* pixel(int x, int y) { return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x); }
  const float* pixel(int x, int y) const {
    return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x);
  }
  bool empty() const { return width <= 0 || height <= 0; }
};

// The sanitising rule (sanitize(), sanitizeConservingEnergy(), SanitizeReport) is in
// ls/core/sanitize.h, included here for the readers of images.

}  // namespace ls
