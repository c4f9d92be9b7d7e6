#include "ls/core/angular_regions.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <glm/geometric.hpp>

#include "ls/core/mapping.h"

namespace ls {
namespace {

// Angle added to the measured radius for rounding in the table lookup and the float dots.
constexpr double kRadiusMargin = 1e-5;

// Face f is the axis f/2 with sign + for even f; its (u, v) are the next two axes in turn.
struct FaceAxes {
  int axis;
  int uAxis;
  int vAxis;
  double sign;
};
FaceAxes faceAxes(int face) {
  const int a = face / 2;
  return {a, (a + 1) % 3, (a + 2) % 3, (face % 2 == 0) ? 1.0 : -1.0};
}

double angleBetween(const glm::dvec3& a, const glm::dvec3& b) {
  return std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0));
}

}  // namespace

glm::dvec3 cubeFaceDirection(int face, double u, double v) {
  const FaceAxes f = faceAxes(face);
  glm::dvec3 p(0.0);
  p[f.axis] = f.sign;
  p[f.uAxis] = u;
  p[f.vAxis] = v;
  return glm::normalize(p);
}

std::vector<glm::vec3> sphericalFibonacci(std::size_t count) {
  // Golden angle pi (3 - sqrt 5); z uniform in (-1, 1) at cell centres.
  const double goldenAngle = kPi * (3.0 - std::sqrt(5.0));
  std::vector<glm::vec3> out(count);
  const double k = static_cast<double>(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double z = 1.0 - (2.0 * static_cast<double>(i) + 1.0) / k;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = goldenAngle * static_cast<double>(i);
    out[i] = glm::vec3(glm::normalize(glm::dvec3(r * std::cos(phi), r * std::sin(phi), z)));
  }
  return out;
}

AngularRegions::AngularRegions(const RegionOptions& options)
    : centres_(sphericalFibonacci(std::clamp<std::size_t>(options.count, 1, 65535))),
      cubeSize_(std::max(1, options.cubeSize)) {
  // Table: each texel's centre direction -> exactly nearest centre; radius: the largest angle
  // from a texel corner to the centre of its texel (the maximum over a texel is at a corner).
  const int s = cubeSize_;
  const double step = 2.0 / static_cast<double>(s);
  table_.resize(static_cast<std::size_t>(6 * s * s));
  double radius = 0.0;
  for (int face = 0; face < 6; ++face) {
    for (int row = 0; row < s; ++row) {
      const double v0 = -1.0 + step * row;
      for (int col = 0; col < s; ++col) {
        const double u0 = -1.0 + step * col;
        const std::uint32_t region =
            nearestRegion(cubeFaceDirection(face, u0 + 0.5 * step, v0 + 0.5 * step));
        table_[static_cast<std::size_t>((face * s + row) * s + col)] =
            static_cast<std::uint16_t>(region);
        const glm::dvec3 c(centres_[region]);
        for (int corner = 0; corner < 4; ++corner) {
          const double u = u0 + ((corner & 1) ? step : 0.0);
          const double v = v0 + ((corner & 2) ? step : 0.0);
          radius = std::max(radius, angleBetween(cubeFaceDirection(face, u, v), c));
        }
      }
    }
  }
  // The corner maximum holds while every corner lies within pi/2 of its centre (the texel is
  // then inside the open hemisphere around it, where the angle is convex); else bound by pi.
  radius_ = radius < kHalfPi ? std::min(radius + kRadiusMargin, kPi) : kPi;
  beta_ = std::min(radius_ + kHalfPi, kPi);
}

std::size_t AngularRegions::texelOf(const glm::vec3& normal) const {
  // Face: the axis of the largest |component|; (u, v) = the other two over it.
  glm::vec3 n = normal;
  const glm::vec3 a = glm::abs(n);
  int axis = 2;
  if (a.x >= a.y && a.x >= a.z) {
    axis = 0;
  } else if (a.y >= a.z) {
    axis = 1;
  }
  float m = a[axis];
  if (!(m > 0.0f) || !std::isfinite(m)) {
    n = glm::vec3(0.0f, 0.0f, 1.0f);
    axis = 2;
    m = 1.0f;
  }
  const int face = 2 * axis + (n[axis] < 0.0f ? 1 : 0);
  const float u = n[(axis + 1) % 3] / m;
  const float v = n[(axis + 2) % 3] / m;
  const float half = 0.5f * static_cast<float>(cubeSize_);
  const int col = std::clamp(static_cast<int>((u + 1.0f) * half), 0, cubeSize_ - 1);
  const int row = std::clamp(static_cast<int>((v + 1.0f) * half), 0, cubeSize_ - 1);
  return static_cast<std::size_t>((face * cubeSize_ + row) * cubeSize_ + col);
}

std::uint32_t AngularRegions::regionOf(const glm::vec3& normal) const {
  return table_[texelOf(normal)];
}

std::uint32_t AngularRegions::nearestRegion(const glm::dvec3& normal) const {
  std::uint32_t best = 0;
  double bestDot = -2.0;
  for (std::size_t r = 0; r < centres_.size(); ++r) {
    const double d = glm::dot(normal, glm::dvec3(centres_[r]));
    if (d > bestDot) {
      bestDot = d;
      best = static_cast<std::uint32_t>(r);
    }
  }
  return best;
}

namespace {

// Compaction table: for each 8-bit keep mask, the positions of its set bits, packed, and their
// count; a block of 8 lights is written as 8 indices at once and the cursor advances by count.
struct PackTable {
  std::array<std::array<std::uint32_t, 8>, 256> pos{};
  std::array<std::uint32_t, 256> count{};
  PackTable() {
    for (std::uint32_t m = 0; m < 256; ++m) {
      std::uint32_t c = 0;
      for (std::uint32_t b = 0; b < 8; ++b) {
        if (m & (1u << b)) pos[m][c++] = b;
      }
      count[m] = c;
    }
  }
};
const PackTable& packTable() {
  static const PackTable table;
  return table;
}

// Eight 0/1 bytes -> the byte k in bit k (the multiply gathers each byte's low bit into the top
// byte without carries).
inline std::uint32_t gatherBits(const std::uint8_t* bytes) {
  std::uint64_t w = 0;
  std::memcpy(&w, bytes, 8);
  return static_cast<std::uint32_t>((w * 0x0102040810204080ull) >> 56);
}

}  // namespace

namespace {

// Common set-up of both builds: SoA directions, offsets, room for k n indices plus one block
// (a block writes 8 indices from the cursor); returns the float threshold cos(beta).
float prepareRegionLights(const AngularRegions& regions, const LightSet& lights,
                          RegionLights& out) {
  const std::size_t n = lights.size();
  const std::size_t k = regions.size();
  out.x.resize(n);
  out.y.resize(n);
  out.z.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    out.x[i] = lights.direction[i].x;
    out.y[i] = lights.direction[i].y;
    out.z[i] = lights.direction[i].z;
  }
  out.offsets.resize(k + 1);
  out.offsets[0] = 0;
  if (out.indices.size() < k * n + 8) out.indices.resize(k * n + 8);
  // beta = pi takes every light (a float dot of unit vectors may fall just below -1).
  return regions.beta() >= kPi ? -2.0f : static_cast<float>(std::cos(regions.beta()));
}

// The dot product both builds use, in one fixed order: (c.x x + c.y y) + c.z z.
inline float dotSoA(const glm::vec3& c, float x, float y, float z) {
  return c.x * x + c.y * y + c.z * z;
}

}  // namespace

void buildRegionLightsPortable(const AngularRegions& regions, const LightSet& lights,
                               RegionLights& out) {
  const float t = prepareRegionLights(regions, lights, out);
  const std::size_t n = lights.size();
  const std::size_t blocks = (n + 7) / 8;
  out.keep.assign(8 * blocks, 0);  // the padding past n stays 0 (never kept)
  const PackTable& table = packTable();
  const float* xs = out.x.data();
  const float* ys = out.y.data();
  const float* zs = out.z.data();
  std::uint8_t* keep = out.keep.data();
  std::uint32_t total = 0;
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const glm::vec3 c = regions.centres()[r];
    // Dot products into 0/1 bytes (vectorised by the compiler), then 8 at a time compacted.
    for (std::size_t i = 0; i < n; ++i) {
      keep[i] = static_cast<std::uint8_t>(dotSoA(c, xs[i], ys[i], zs[i]) >= t);
    }
    std::uint32_t* list = out.indices.data() + total;
    std::uint32_t cnt = 0;
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::uint32_t m = gatherBits(keep + 8 * b);
      const std::uint32_t base = static_cast<std::uint32_t>(8 * b);
      const std::uint32_t* p = table.pos[m].data();
      std::uint32_t* o = list + cnt;
      for (int j = 0; j < 8; ++j) o[j] = base + p[j];
      cnt += table.count[m];
    }
    total += cnt;
    out.offsets[r + 1] = total;
  }
}

void buildRegionLights(const AngularRegions& regions, const LightSet& lights, RegionLights& out) {
#if defined(__SSE2__)
  // SSE2: 8 lights per step, the keep mask straight from the compares (movmskps), the
  // indices written as two 4-wide stores from the table; the tail as the portable build does.
  const float t = prepareRegionLights(regions, lights, out);
  const std::size_t n = lights.size();
  const std::size_t full = n / 8;
  const PackTable& table = packTable();
  const float* xs = out.x.data();
  const float* ys = out.y.data();
  const float* zs = out.z.data();
  const __m128 vt = _mm_set1_ps(t);
  std::uint32_t total = 0;
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const glm::vec3 c = regions.centres()[r];
    const __m128 cx = _mm_set1_ps(c.x);
    const __m128 cy = _mm_set1_ps(c.y);
    const __m128 cz = _mm_set1_ps(c.z);
    std::uint32_t* list = out.indices.data() + total;
    std::uint32_t cnt = 0;
    for (std::size_t b = 0; b < full; ++b) {
      const std::size_t i = 8 * b;
      const __m128 d0 = _mm_add_ps(
          _mm_add_ps(_mm_mul_ps(cx, _mm_loadu_ps(xs + i)), _mm_mul_ps(cy, _mm_loadu_ps(ys + i))),
          _mm_mul_ps(cz, _mm_loadu_ps(zs + i)));
      const __m128 d1 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(cx, _mm_loadu_ps(xs + i + 4)),
                                              _mm_mul_ps(cy, _mm_loadu_ps(ys + i + 4))),
                                   _mm_mul_ps(cz, _mm_loadu_ps(zs + i + 4)));
      const int m = _mm_movemask_ps(_mm_cmpge_ps(d0, vt)) |
                    (_mm_movemask_ps(_mm_cmpge_ps(d1, vt)) << 4);
      const __m128i base = _mm_set1_epi32(static_cast<int>(i));
      const std::uint32_t* p = table.pos[static_cast<std::size_t>(m)].data();
      const __m128i lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
      const __m128i hi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 4));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(list + cnt), _mm_add_epi32(lo, base));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(list + cnt + 4), _mm_add_epi32(hi, base));
      cnt += table.count[static_cast<std::size_t>(m)];
    }
    for (std::size_t i = 8 * full; i < n; ++i) {
      list[cnt] = static_cast<std::uint32_t>(i);
      cnt += dotSoA(c, xs[i], ys[i], zs[i]) >= t ? 1u : 0u;
    }
    total += cnt;
    out.offsets[r + 1] = total;
  }
#else
  buildRegionLightsPortable(regions, lights, out);
#endif
}

void lightsWithinCone(const LightSet& lights, const glm::vec3& axis, double gamma,
                      std::vector<std::uint32_t>& out) {
  out.clear();
  const double len = glm::length(glm::dvec3(axis));
  if (!(len > 0.0) || !std::isfinite(len) || !(gamma >= 0.0)) return;
  const glm::dvec3 a = glm::dvec3(axis) / len;
  const bool all = 0.5 * gamma >= kPi;
  const double t = std::cos(0.5 * gamma);
  for (std::size_t i = 0; i < lights.size(); ++i) {
    if (all || glm::dot(a, glm::dvec3(lights.direction[i])) >= t) {
      out.push_back(static_cast<std::uint32_t>(i));
    }
  }
}

}  // namespace ls
