#include "ls/wire/quantize.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/packing.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

// floor(v) for |v| <= 32767 by truncation (no library call without SSE4.1); it may give +0
// where floor gives -0, which the caller only ever adds 0 or 1 to (the same sum either way).
inline double floorSmall(double v) {
  const double t = static_cast<double>(static_cast<std::int64_t>(v));
  return v < t ? t - 1.0 : t;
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
  const double fx = floorSmall(x * kOctScale);
  const double fy = floorSmall(y * kOctScale);
  double qxs[4], qys[4], dots[4];
#if defined(__SSE2__)
  // The four candidates two at a time (j = 0, 1 in the lanes), each lane the scalar
  // octToDirection and dot product operation for operation (bit for bit the same values).
  const __m128d scale = _mm_set1_pd(kOctScale), lo = _mm_set1_pd(-kOctScale), one = _mm_set1_pd(1.0);
  const __m128d signMask = _mm_set1_pd(-0.0), zero = _mm_setzero_pd(), minusOne = _mm_set1_pd(-1.0);
  const __m128d ux = _mm_set1_pd(unit.x), uy = _mm_set1_pd(unit.y), uz = _mm_set1_pd(unit.z);
  const __m128d qy = _mm_min_pd(_mm_max_pd(_mm_add_pd(_mm_set1_pd(fy), _mm_set_pd(1.0, 0.0)), lo), scale);
  for (int i = 0; i < 2; ++i) {
    const __m128d qx = _mm_min_pd(_mm_max_pd(_mm_set1_pd(fx + i), lo), scale);
    __m128d px = _mm_div_pd(qx, scale), py = _mm_div_pd(qy, scale);
    const __m128d ax = _mm_andnot_pd(signMask, px), ay = _mm_andnot_pd(signMask, py);
    const __m128d z = _mm_sub_pd(_mm_sub_pd(one, ax), ay);
    // z < 0: fold over the diagonals, (1 - |y|) signNotZero(x), (1 - |x|) signNotZero(y)
    const __m128d fold = _mm_cmplt_pd(z, zero);
    const __m128d sx = _mm_or_pd(_mm_and_pd(_mm_cmplt_pd(px, zero), minusOne),
                                 _mm_andnot_pd(_mm_cmplt_pd(px, zero), one));
    const __m128d sy = _mm_or_pd(_mm_and_pd(_mm_cmplt_pd(py, zero), minusOne),
                                 _mm_andnot_pd(_mm_cmplt_pd(py, zero), one));
    const __m128d gx = _mm_mul_pd(_mm_sub_pd(one, ay), sx);
    const __m128d gy = _mm_mul_pd(_mm_sub_pd(one, ax), sy);
    px = _mm_or_pd(_mm_and_pd(fold, gx), _mm_andnot_pd(fold, px));
    py = _mm_or_pd(_mm_and_pd(fold, gy), _mm_andnot_pd(fold, py));
    const __m128d len = _mm_sqrt_pd(
        _mm_add_pd(_mm_add_pd(_mm_mul_pd(px, px), _mm_mul_pd(py, py)), _mm_mul_pd(z, z)));
    const __m128d wx = _mm_div_pd(px, len), wy = _mm_div_pd(py, len), wz = _mm_div_pd(z, len);
    const __m128d dot =
        _mm_add_pd(_mm_add_pd(_mm_mul_pd(wx, ux), _mm_mul_pd(wy, uy)), _mm_mul_pd(wz, uz));
    _mm_storeu_pd(qxs + 2 * i, qx);
    _mm_storeu_pd(qys + 2 * i, qy);
    _mm_storeu_pd(dots + 2 * i, dot);
  }
#else
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      const double qx = std::clamp(fx + i, -kOctScale, kOctScale);
      const double qy = std::clamp(fy + j, -kOctScale, kOctScale);
      const glm::dvec3 w = octToDirection(qx / kOctScale, qy / kOctScale);
      qxs[2 * i + j] = qx;
      qys[2 * i + j] = qy;
      dots[2 * i + j] = w.x * unit.x + w.y * unit.y + w.z * unit.z;
    }
#endif
  OctCode best;
  double bestDot = -2.0;
  for (int c = 0; c < 4; ++c)
    if (dots[c] > bestDot) {
      bestDot = dots[c];
      best.u = static_cast<std::uint16_t>(qxs[c] + kOctScale);
      best.v = static_cast<std::uint16_t>(qys[c] + kOctScale);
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

std::uint8_t extentEncode(float alpha) {
  if (!(alpha > 0.0f)) return 0;
  const double q = std::round(255.0 * std::sqrt(std::min(static_cast<double>(alpha), kMaxExtent) /
                                                kMaxExtent));
  return static_cast<std::uint8_t>(std::clamp(q, 0.0, 255.0));
}

float extentDecode(std::uint8_t q) {
  const double t = q / 255.0;
  return static_cast<float>(kMaxExtent * t * t);
}

}  // namespace ls::wire
