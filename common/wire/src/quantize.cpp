#include "ls/wire/quantize.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/packing.hpp>

#include "ls/core/polar_map.h"

namespace ls::wire {
namespace {

constexpr double kOctScale = 32767.0;

double signNotZero(double x) { return x < 0.0 ? -1.0 : 1.0; }

// Unfolded-square point (x, y) in [-1,1]^2 -> unit direction (upper half: z = 1 - |x| - |y|,
// lower half folded back over the diagonals).
glm::dvec3 octToDirection(double x, double y) {
  double z = 1.0 - std::abs(x) - std::abs(y);
  if (z < 0.0) {
    const double fx = (1.0 - std::abs(y)) * signNotZero(x);
    const double fy = (1.0 - std::abs(x)) * signNotZero(y);
    x = fx;
    y = fy;
  }
  const double len = std::sqrt(x * x + y * y + z * z);
  return {x / len, y / len, z / len};
}

double codeToSnorm(std::uint16_t c) {
  const int q = std::min<int>(c, kOctMaxCode) - 32767;
  return static_cast<double>(q) / kOctScale;
}

}  // namespace

OctCode octEncode(const glm::vec3& dIn) {
  glm::dvec3 d(dIn);
  const double l1 = std::abs(d.x) + std::abs(d.y) + std::abs(d.z);
  if (!std::isfinite(l1) || l1 <= 0.0) return OctCode{};
  // Project onto the octahedron |x| + |y| + |z| = 1, unfold the lower half
  d /= l1;
  double x = d.x;
  double y = d.y;
  if (d.z < 0.0) {
    x = (1.0 - std::abs(d.y)) * signNotZero(d.x);
    y = (1.0 - std::abs(d.x)) * signNotZero(d.y);
  }
  // Precise rounding: of the 4 surrounding grid codes keep the one closest in angle to d
  const glm::dvec3 unit = glm::normalize(glm::dvec3(dIn));
  const double fx = std::floor(x * kOctScale);
  const double fy = std::floor(y * kOctScale);
  OctCode best;
  double bestDot = -2.0;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      const double qx = std::clamp(fx + i, -kOctScale, kOctScale);
      const double qy = std::clamp(fy + j, -kOctScale, kOctScale);
      const glm::dvec3 w = octToDirection(qx / kOctScale, qy / kOctScale);
      const double dot = w.x * unit.x + w.y * unit.y + w.z * unit.z;
      if (dot > bestDot) {
        bestDot = dot;
        best.u = static_cast<std::uint16_t>(qx + kOctScale);
        best.v = static_cast<std::uint16_t>(qy + kOctScale);
      }
    }
  return best;
}

glm::vec3 octDecode(OctCode c) { return glm::vec3(octToDirection(codeToSnorm(c.u), codeToSnorm(c.v))); }

glm::dvec2 chromaticity(const glm::dvec3& rgb) {
  const double s = rgb.x + rgb.y + rgb.z;
  if (!(s > 0.0) || !std::isfinite(s)) return {1.0 / 3.0, 1.0 / 3.0};
  return {rgb.x / s, rgb.y / s};
}

glm::dvec3 colourFromChromaticity(const glm::dvec2& c, double y) {
  // b = 1 - r - g, then scale to luminance y (luminance >= 0.0722 on the simplex)
  const double r = std::clamp(c.x, 0.0, 1.0);
  const double g = std::clamp(c.y, 0.0, 1.0);
  const double b = std::max(0.0, 1.0 - r - g);
  const double l = luminance(r, g, b);
  if (!(l > 0.0)) return glm::dvec3(0.0);
  return glm::dvec3(r, g, b) * (y / l);
}

double ditherOffset(std::size_t index, int dim) {
  // R3 sequence: alpha = 1/g, 1/g^2, 1/g^3 with g^4 = g + 1
  constexpr double kAlpha[3] = {0.8191725133961645, 0.6710436067037893, 0.5497004779019703};
  const double x = 0.5 + static_cast<double>(index % (1u << 24)) * kAlpha[dim % 3];
  return x - std::floor(x) - 0.5;
}

std::uint8_t chromaEncode(double c, ChromaRange r, double dither) {
  const double span = static_cast<double>(r.hi) - r.lo;
  if (!(span > 0.0)) return 0;
  const double t = std::round((c - r.lo) / span * 255.0 + dither);
  return static_cast<std::uint8_t>(std::clamp(t, 0.0, 255.0));
}

double chromaDecode(std::uint8_t code, ChromaRange r, double dither) {
  const double span = static_cast<double>(r.hi) - r.lo;
  if (!(span > 0.0)) return r.lo;
  return std::clamp(r.lo + span * ((code - dither) / 255.0), static_cast<double>(r.lo),
                    static_cast<double>(r.hi));
}

std::uint16_t logLumEncode(double y, double yMax, double dither) {
  if (!(y > 0.0) || !(yMax > 0.0)) return kLogLumZero;
  // q = round(-1024 log2(y / yMax) + dither), 65535 reserved for 0
  const double q = std::round(-kLogLumStepsPerOctave * std::log2(y / yMax) + dither);
  if (!(q < 65535.0)) return kLogLumZero;
  return static_cast<std::uint16_t>(std::max(q, 0.0));
}

double logLumDecode(std::uint16_t q, double yMax, double dither) {
  if (q == kLogLumZero) return 0.0;
  return yMax * std::exp2(-std::max(0.0, q - dither) / kLogLumStepsPerOctave);
}

ShHalves shEncode(const std::array<glm::dvec3, 9>& sh) {
  ShHalves out;
  std::array<double, kShValues> v{};
  double m = 0.0;
  for (std::size_t k = 0; k < kShValues; ++k) {
    const double c = sh[k / 3][static_cast<int>(k % 3)];
    v[k] = std::isfinite(c) ? c : 0.0;
    m = std::max(m, std::abs(v[k]));
  }
  // scale = 2^(e - 14) with m = f 2^e, f in [0.5, 1): m / scale in [2^13, 2^14)
  int e = 0;
  if (m > 0.0) (void)std::frexp(m, &e);
  e = std::clamp(e - 14, -149, 100);
  if (m == 0.0) e = 0;
  const double scale = std::ldexp(1.0, e);
  out.scale = static_cast<float>(scale);
  for (std::size_t k = 0; k < kShValues; ++k) {
    const double q = std::clamp(v[k] / scale, -65504.0, 65504.0);
    out.half[k] = static_cast<std::uint16_t>(glm::packHalf1x16(static_cast<float>(q)));
  }
  return out;
}

std::optional<std::array<glm::dvec3, 9>> shDecode(const ShHalves& halves) {
  const double scale = halves.scale;
  int e = 0;
  if (!(std::isfinite(scale) && scale >= 0x1p-149 && scale <= kMaxShScale) ||
      std::frexp(scale, &e) != 0.5)
    return std::nullopt;
  std::array<glm::dvec3, 9> out{};
  for (std::size_t k = 0; k < kShValues; ++k) {
    // exponent bits all ones: Inf or NaN
    if ((halves.half[k] & 0x7c00u) == 0x7c00u) return std::nullopt;
    out[k / 3][static_cast<int>(k % 3)] =
        static_cast<double>(glm::unpackHalf1x16(halves.half[k])) * scale;
  }
  return out;
}

}  // namespace ls::wire
