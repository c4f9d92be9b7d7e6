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
  /// Negative values whose energy the neighbourhood could not fully absorb (energy-conserving
  /// rule only); the rest of their energy is dropped.
  std::uint64_t unabsorbed = 0;
  std::uint64_t total() const { return nan + infinite + negative; }
};

/// The sanitising rule, applied channel by channel to every value: NaN -> 0, +-Inf -> 0,
/// negative -> 0; finite non-negative values are kept bit for bit. Radiance is never negative,
/// and lossy codecs (DWA, JPEG-XR) leave small negative ringing around bright sources.
SanitizeReport sanitize(std::span<float> values);

/// The energy-conserving rule for images whose negative values are a lossy codec's ringing
/// (DWA/PIZ-lossy EXR, JPEG-XR): NaN and +-Inf -> 0 as above; a finite negative value is set to
/// 0 and its (negative) energy, value x solid angle, is taken from the positive values of the
/// same channel in its 5 x 5 neighbourhood (wrapping in x, clamped in y), in proportion to
/// their energy, so the image's integral is unchanged. Energy that the neighbourhood cannot
/// absorb (too few positive neighbours) is dropped and the value counted in `unabsorbed`.
/// Negatives are processed in raster order, channel by channel: the result is deterministic.
/// `rowSolidAngle` holds each row's per-pixel solid angle (any common scale); its size must be
/// image.height (an empty span means equal weights).
SanitizeReport sanitizeConservingEnergy(Image& image, std::span<const double> rowSolidAngle);

}  // namespace ls
