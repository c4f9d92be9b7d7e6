#pragma once
// Quantisation of one light: octahedral directions (2 x 16 bits), chromaticity (2 x 8 bits over
// a per-frame range), log-luminance (16 bits below a per-frame maximum).
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace ls::wire {

/// Octahedral code of a direction: each coordinate of the octahedron's unfolded square
/// [-1,1]^2 as a 16-bit snorm, stored offset as q + 32767 in [0, 65534]; 65535 is invalid.
struct OctCode {
  std::uint16_t u = 32767;
  std::uint16_t v = 32767;
};
inline constexpr std::uint16_t kOctMaxCode = 65534;

/// Direction -> code: the nearest-grid candidates (floor/ceil of both coordinates, 4 codes) are
/// decoded and the one whose direction is closest in angle to d wins (precise rounding). d need
/// not be unit; non-finite or zero d gives the code of +z.
OctCode octEncode(const glm::vec3& d);
/// Code -> unit direction (normalised in double, then rounded to float). Codes above
/// kOctMaxCode are clamped (decodeLayer rejects them before).
glm::vec3 octDecode(OctCode c);

/// Chromaticity (r, g) / (r + g + b) of a non-negative colour; (1/3, 1/3) for black.
glm::dvec2 chromaticity(const glm::dvec3& rgb);
/// Colour of luminance y with chromaticity c: b = 1 - c.r - c.g (clamped to >= 0), scaled so that
/// luminance(rgb) = y. Finite for every c in [0,1]^2 and finite y.
glm::dvec3 colourFromChromaticity(const glm::dvec2& c, double y);

/// A per-frame range [lo, hi] of one chromaticity coordinate mapped linearly onto codes 0..255.
struct ChromaRange {
  float lo = 0.0f;
  float hi = 1.0f;
};
/// Subtractive dither: the encoder rounds c * 255 + offset, the decoder subtracts the same
/// offset, so the rounding errors of neighbouring lights (similar colours) are decorrelated and
/// cancel in E(n) instead of adding up; the error stays within half a step.
std::uint8_t chromaEncode(double c, ChromaRange r, double dither = 0.0);
double chromaDecode(std::uint8_t code, ChromaRange r, double dither = 0.0);

/// Dither offset in [-0.5, 0.5) for light `index` and coordinate dim (0, 1: chromaticity r, g;
/// 2: log-luminance): the R3 low-discrepancy sequence, fract(0.5 + index * alpha_dim) - 0.5.
/// Inline: the encoder calls it three times per light. x >= 0.5 is below 2^25, so its integer
/// part by truncation is floor(x) exactly.
inline double ditherOffset(std::size_t index, int dim) {
  // R3 sequence: alpha = 1/g, 1/g^2, 1/g^3 with g^4 = g + 1
  constexpr double kAlpha[3] = {0.8191725133961645, 0.6710436067037893, 0.5497004779019703};
  const double x = 0.5 + static_cast<double>(index % (1u << 24)) * kAlpha[dim % 3];
  return x - static_cast<double>(static_cast<std::int64_t>(x)) - 0.5;
}

/// Log-luminance below a per-frame maximum: Y = yMax * 2^(-q / 1024); q = 65535 means 0
/// (and every Y below yMax * 2^-64). Relative step 2^(1/1024) - 1 = 0.068%.
inline constexpr std::uint16_t kLogLumZero = 65535;
inline constexpr double kLogLumStepsPerOctave = 1024.0;
std::uint16_t logLumEncode(double y, double yMax, double dither = 0.0);
double logLumDecode(std::uint16_t q, double yMax, double dither = 0.0);

/// SH ambient on the wire: 27 IEEE binary16 values (the nine rgb coefficients in order, r g b
/// each) times one power-of-two scale, chosen per frame so that the largest magnitude m lands
/// in [2^13, 2^14) (far below the half maximum 65504). Error bound per coefficient c: half of a
/// half-float step, |c' - c| <= max(2^-11 |c|, 2^-25 scale) with scale <= m 2^-13, i.e. at most
/// 2^-11 relative for every coefficient above 2^-27 m (half normals) and 2^-38 m absolute below.
inline constexpr std::size_t kShValues = 27;
inline constexpr std::size_t kShBytes = 2 * kShValues;
/// Largest scale a decoder accepts (decoded values stay finite floats).
inline constexpr double kMaxShScale = 0x1p100;
struct ShHalves {
  std::array<std::uint16_t, kShValues> half{};
  float scale = 1.0f;  ///< a power of two
};
/// Non-finite coefficients are encoded as 0; magnitudes beyond 65504 * kMaxShScale saturate.
ShHalves shEncode(const std::array<glm::dvec3, 9>& sh);
/// nullopt when a half is Inf or NaN, or the scale is not a finite power of two in
/// [2^-149, kMaxShScale].
std::optional<std::array<glm::dvec3, 9>> shDecode(const ShHalves& halves);

/// A level light's angular extent on the wire (LightFrame light_extent, 1.5): one u8 q,
/// alpha = (pi / 2) (q / 255)^2 radians; q = round(255 sqrt(alpha / (pi / 2))) clamped to
/// [0, 255] (NaN and alpha <= 0: 0, a point light); below pi / 2 the error |alpha' - alpha| is
/// at most (pi / 2) (q + 0.75) / 255^2, about alpha / q.
inline constexpr double kMaxExtent = 1.5707963267948966;  ///< pi / 2, q = 255
std::uint8_t extentEncode(float alpha);
float extentDecode(std::uint8_t q);

}  // namespace ls::wire
