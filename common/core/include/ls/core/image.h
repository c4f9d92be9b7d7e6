#pragma once
// Plain linear-RGB float images and the sanitising rule for untrusted pixels.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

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

/// What sanitize() replaced.
struct SanitizeReport {
  std::uint64_t nan = 0;       ///< NaN values, set to 0
  std::uint64_t infinite = 0;  ///< +Inf or -Inf values, set to 0 (they cannot be integrated)
  std::uint64_t negative = 0;  ///< finite negative values, set to 0
  std::uint64_t total() const { return nan + infinite + negative; }
};

/// The sanitising rule, applied channel by channel to every value: NaN -> 0, +-Inf -> 0,
/// negative -> 0; finite non-negative values are kept bit for bit. Radiance is never negative,
/// and lossy codecs (DWA, JPEG-XR) leave small negative ringing around bright sources.
SanitizeReport sanitize(std::span<float> values);

}  // namespace ls
