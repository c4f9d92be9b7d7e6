#pragma once
// The sanitising rule for radiance and everything made of it (irradiance, light rgb, power):
//
//   a value is valid when it is finite and >= 0 (-0 included); NaN, +-Inf and negative values
//   are replaced by 0, channel by channel. Valid values are kept bit for bit.
//
// Radiance is never negative and an infinite or NaN value cannot be integrated, so either is a
// defect of the input (a lossy codec's ringing, a broken pixel, a division by a zero exposure),
// never information. Every layer applies this one rule: the maths core when it reads a map or
// a light list, the image reader (with the energy-conserving variant below for codec ringing),
// the wire format before it quantises. Values that are checked rather than repaired (untrusted
// bytes, JSON input) are refused with an error where the rule says "invalid".
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include <glm/vec3.hpp>

namespace ls {

/// The rule as a predicate: finite and >= 0. Written with & so loops over it vectorise.
constexpr bool isValidRadiance(float v) {
  return (v >= 0.0f) & (v <= std::numeric_limits<float>::max());
}
constexpr bool isValidRadiance(double v) {
  return (v >= 0.0) & (v <= std::numeric_limits<double>::max());
}

/// The rule applied to one value: v if valid, else 0.
constexpr float sanitizeRadiance(float v) { return isValidRadiance(v) ? v : 0.0f; }
constexpr double sanitizeRadiance(double v) { return isValidRadiance(v) ? v : 0.0; }
/// Channel by channel.
constexpr glm::vec3 sanitizeRadiance(const glm::vec3& c) {
  return {sanitizeRadiance(c.x), sanitizeRadiance(c.y), sanitizeRadiance(c.z)};
}
constexpr glm::dvec3 sanitizeRadiance(const glm::dvec3& c) {
  return {sanitizeRadiance(c.x), sanitizeRadiance(c.y), sanitizeRadiance(c.z)};
}
/// A float radiance read in double (the precision the integrals use).
constexpr glm::dvec3 sanitizedRadiance(const float* rgb) {
  return {sanitizeRadiance(static_cast<double>(rgb[0])),
          sanitizeRadiance(static_cast<double>(rgb[1])),
          sanitizeRadiance(static_cast<double>(rgb[2]))};
}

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

/// The rule over a buffer (interleaved RGB or anything else), in place, counting what it
/// replaced by kind.
SanitizeReport sanitize(std::span<float> values);
/// The number of values of a buffer that the rule would replace (the buffer is not changed).
std::size_t countInvalidRadiance(std::span<const float> values);

struct Image;
/// The energy-conserving variant for images whose negative values are a lossy codec's ringing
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
