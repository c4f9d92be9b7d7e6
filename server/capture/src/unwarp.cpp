#include "ls/capture/unwarp.h"

#include "ls/core/sanitize.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <glm/geometric.hpp>
#include <optional>
#include <span>
#include <string>
#include <utility>

#if defined(__SSE2__)
#include <immintrin.h>
#elif defined(__aarch64__)
#include <arm_neon.h>
#endif

#include "ls/core/mapping.h"

namespace ls::capture {
namespace {

// At most 2^20 cells (the options' documented limit).
constexpr std::size_t kMaxCells = std::size_t{1} << 20;

/// The sanitising rule (ls/core/sanitize.h): NaN, +-Inf and negative radiance count as 0.
inline float clean(float v) { return sanitizeRadiance(v); }

/// Solid angle of a small geodesic triangle (Van Oosterom-Strackee):
/// tan(Omega/2) = |a . (b x c)| / (1 + a.b + b.c + c.a), the triple product taken on edge
/// vectors to keep its digits for pixel-sized triangles.
double triangleSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const double num = std::abs(glm::dot(a, glm::cross(b - a, c - a)));
  const double den = 1.0 + glm::dot(a, b) + glm::dot(b, c) + glm::dot(c, a);
  return 2.0 * std::atan2(num, den);
}

/// Geodesic quadrilateral a b c d (in order around it) as two triangles.
double quadSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                      const glm::dvec3& d) {
  return triangleSolidAngle(a, b, c) + triangleSolidAngle(a, c, d);
}

/// Solid angle per unit pixel area at q: |dw/dx x dw/dy| by central differences of step h,
/// one-sided where one side leaves the image circle.
double solidAngleDensity(const FisheyeLens& lens, const glm::dvec2& q, const glm::dvec3& w,
                         double h) {
  const auto derivative = [&](const glm::dvec2& step) -> std::optional<glm::dvec3> {
    const std::optional<glm::dvec3> plus = lens.unproject(q + step);
    const std::optional<glm::dvec3> minus = lens.unproject(q - step);
    if (plus && minus) return (*plus - *minus) / (2.0 * h);
    if (plus) return (*plus - w) / h;
    if (minus) return (w - *minus) / h;
    return std::nullopt;
  };
  const std::optional<glm::dvec3> dx = derivative({h, 0.0});
  const std::optional<glm::dvec3> dy = derivative({0.0, h});
  if (!dx || !dy) return 0.0;
  return glm::length(glm::cross(*dx, *dy));
}

/// A corner of the pixel grid: its direction and cell (-1 outside the circle or below the
/// horizon).
struct Corner {
  glm::dvec3 dir{0.0};
  int cell = -1;
  bool valid = false;
};

std::uint16_t loadU16(const std::uint8_t* data, std::size_t i) {
  std::uint16_t v;
  std::memcpy(&v, data + 2 * i, sizeof v);
  return v;
}
float loadF32(const std::uint8_t* data, std::size_t i) {
  float v;
  std::memcpy(&v, data + 4 * i, sizeof v);
  return v;
}

// --- Loaders: pixel offset -> radiance ---------------------------------------------------------
/// Integer codes through a table that covers every code of the container (lutForCodes).
template <bool kWide>
struct MonoLut {
  const std::uint8_t* data;
  const float* lut;
  float operator()(std::uint32_t p) const { return lut[kWide ? loadU16(data, p) : data[p]]; }
};
template <bool kWide>
struct MonoIdentity {
  const std::uint8_t* data;
  float operator()(std::uint32_t p) const {
    return static_cast<float>(kWide ? loadU16(data, p) : data[p]);
  }
};
template <bool kWide>
struct RgbLut {
  const std::uint8_t* data;
  const float* lut;
  void operator()(std::uint32_t p, float* v) const {
    const std::size_t i = 3 * static_cast<std::size_t>(p);
    for (std::size_t c = 0; c < 3; ++c) v[c] = lut[kWide ? loadU16(data, i + c) : data[i + c]];
  }
};
template <bool kWide>
struct RgbIdentity {
  const std::uint8_t* data;
  void operator()(std::uint32_t p, float* v) const {
    const std::size_t i = 3 * static_cast<std::size_t>(p);
    for (std::size_t c = 0; c < 3; ++c) {
      v[c] = static_cast<float>(kWide ? loadU16(data, i + c) : data[i + c]);
    }
  }
};
/// Float RGB bytes (RgbFloat frames), sanitised.
struct RgbFloatBytes {
  const std::uint8_t* data;
  void operator()(std::uint32_t p, float* v) const {
    const std::size_t i = 3 * static_cast<std::size_t>(p);
    for (std::size_t c = 0; c < 3; ++c) v[c] = clean(loadF32(data, i + c));
  }
};
/// A float RGB Image, sanitised.
struct RgbImage {
  const float* rgb;
  void operator()(std::uint32_t p, float* v) const {
    const std::size_t i = 3 * static_cast<std::size_t>(p);
    for (std::size_t c = 0; c < 3; ++c) v[c] = clean(rgb[i + c]);
  }
};

// --- The kernels --------------------------------------------------------------------------------
// The table is in cell order (then Bayer phase, then pixel), so a cell's sums build up in
// registers and are written once: no read-modify-write through memory per entry. Four lanes
// per quantity (GCC/Clang vector extensions: SSE on x86-64, NEON on arm64): entry e goes to
// lane e % 4, so consecutive entries do not wait on each other's adds, and the weights and
// directions are read as vectors. Both paths (Image and RawFrame) run these same loops, so they
// add the same numbers in the same order.
using V4 = float __attribute__((vector_size(16)));

inline V4 load4(const float* p) {
  V4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
/// {sum a, sum b, sum c, sum d}: lanes added pairwise ((0 + 2) + (1 + 3)).
inline V4 sums(V4 a, V4 b, V4 c, V4 d) {
  const V4 ab = __builtin_shufflevector(a, b, 0, 4, 1, 5) + __builtin_shufflevector(a, b, 2, 6, 3, 7);
  const V4 cd = __builtin_shufflevector(c, d, 0, 4, 1, 5) + __builtin_shufflevector(c, d, 2, 6, 3, 7);
  return __builtin_shufflevector(ab, cd, 0, 1, 4, 5) + __builtin_shufflevector(ab, cd, 2, 3, 6, 7);
}

using V4s = std::int16_t __attribute__((vector_size(8)));

/// 4 int16 at p as floats.
inline V4 loadShorts4(const std::int16_t* p) {
#if defined(__SSE2__)
  const __m128i v = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
  return reinterpret_cast<V4>(_mm_cvtepi32_ps(_mm_srai_epi32(_mm_unpacklo_epi16(v, v), 16)));
#elif defined(__aarch64__)
  return reinterpret_cast<V4>(vcvtq_f32_s32(vmovl_s16(vld1_s16(p))));
#else
  return V4{static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]),
            static_cast<float>(p[3])};
#endif
}
/// The table's entries (SoA): source pixel, weight, and the direction in its cell's tangent
/// frame as two int16 (qa, qb) = round((d . t1, d . t2) / cell scale); d . c0 = sqrt(1 - r^2).
struct Entries {
  const std::uint32_t* src;
  const float* w;
  const std::int16_t* qa;
  const std::int16_t* qb;
};

/// The direction's sums in the cell's frame over entries [i, i + 4), in int16 units:
/// x += wy qa, y += wy qb, z += wy (qa^2 + qb^2) (the normal component follows per cell).
inline void addDirections(const Entries& t, std::size_t i, V4 wy, V4& x, V4& y, V4& z) {
  const V4 a = loadShorts4(t.qa + i);
  const V4 b = loadShorts4(t.qb + i);
  x += wy * a;
  y += wy * b;
  z += wy * (a * a + b * b);
}

/// Mono (or one Bayer phase) over entries [b, e): {sum w L, sum w L d (in the cell's frame)}.
/// The loaders give L >= 0 (sanitised tables, codes), so sum w L is also the mean direction's
/// luminance weight.
template <bool kDirs, class Load>
inline V4 monoSums(const Entries& t, std::size_t b, std::size_t e, const Load& load) {
  V4 s{}, x{}, y{}, z{};
  for (std::size_t i = b; i < e; i += 4) {  // runs are whole vectors (padded)
    const std::uint32_t* p = t.src + i;
    const V4 L = {load(p[0]), load(p[1]), load(p[2]), load(p[3])};
    const V4 wl = load4(t.w + i) * L;
    s += wl;
    if constexpr (kDirs) addDirections(t, i, wl, x, y, z);
  }
  return sums(s, x, y, z);
}

/// RGB over entries [b, e): rgb = {sum w R, sum w G, sum w B, sum w Y}, dir = {sum w Y d, 0}
/// (in the cell's frame).
template <bool kDirs, class Load>
inline void rgbSums(const Entries& t, std::size_t b, std::size_t e, const Load& load, V4& rgb,
                    V4& dir) {
  V4 r{}, g{}, bl{}, sy{}, x{}, y{}, z{};
  constexpr float kR = static_cast<float>(luminance(1.0, 0.0, 0.0));
  constexpr float kG = static_cast<float>(luminance(0.0, 1.0, 0.0));
  constexpr float kB = static_cast<float>(luminance(0.0, 0.0, 1.0));
  const auto add = [&](const float (*v)[3], V4 w, std::size_t i) {
    const V4 R = {v[0][0], v[1][0], v[2][0], v[3][0]};
    const V4 G = {v[0][1], v[1][1], v[2][1], v[3][1]};
    const V4 B = {v[0][2], v[1][2], v[2][2], v[3][2]};
    r += w * R;
    g += w * G;
    bl += w * B;
    if constexpr (kDirs) {
      const V4 wy = w * (kR * R + kG * G + kB * B);  // >= 0: the loaders sanitise
      sy += wy;
      addDirections(t, i, wy, x, y, z);
    }
  };
  float v[4][3];
  for (std::size_t i = b; i < e; i += 4) {  // runs are whole vectors (padded)
    const std::uint32_t* p = t.src + i;
    for (std::size_t l = 0; l < 4; ++l) load(p[l], v[l]);
    add(v, load4(t.w + i), i);
  }
  rgb = sums(r, g, bl, sy);
  if constexpr (kDirs) dir = sums(x, y, z, V4{});
}

/// The response's table made safe to index with any code of the frame's container: entries
/// sanitised, codes above the table mapped to its top entry, so the kernels index it without a
/// clamp. Cached per thread: rebuilt only when the response's table changes (one memcmp/frame).
const float* lutForCodes(std::span<const float> lut, int containerBits) {
  struct Cache {
    std::vector<float> source;
    std::vector<float> table;
  };
  thread_local Cache cache;
  const std::size_t codes = std::size_t{1} << containerBits;
  if (cache.table.size() != codes || cache.source.size() != lut.size() ||
      std::memcmp(cache.source.data(), lut.data(), lut.size_bytes()) != 0) {
    cache.source.assign(lut.begin(), lut.end());
    cache.table.resize(codes);
    for (std::size_t c = 0; c < codes; ++c)
      cache.table[c] = clean(lut[std::min(c, lut.size() - 1)]);
  }
  return cache.table.data();
}

/// Mosaic phase (x & 1) + 2 (y & 1) of the red and blue sites of a Bayer format.
struct BayerSites {
  int red = 0;
  int blue = 3;
};
std::optional<BayerSites> bayerSites(PixelFormat f) {
  switch (f) {
    case PixelFormat::BayerRG8:
    case PixelFormat::BayerRG16: return BayerSites{0, 3};
    case PixelFormat::BayerGR8:
    case PixelFormat::BayerGR16: return BayerSites{1, 2};
    case PixelFormat::BayerGB8:
    case PixelFormat::BayerGB16: return BayerSites{2, 1};
    case PixelFormat::BayerBG8:
    case PixelFormat::BayerBG16: return BayerSites{3, 0};
    default: return std::nullopt;
  }
}

/// Index of the pixel of parity `parity` along one axis whose centre is nearest to coordinate
/// q, kept inside [0, n).
int nearestOfParity(double q, int parity, int n) {
  int x = 2 * static_cast<int>(std::lround((q - 0.5 - parity) / 2.0)) + parity;
  while (x < 0) x += 2;
  while (x > n - 1) x -= 2;
  return std::max(x, 0);
}

}  // namespace

// --- Building the table ---------------------------------------------------------------------
Unwarper::Unwarper(const FisheyeLens& lens, const UnwarpOptions& options) {
  sensorWidth_ = std::max(lens.width, 0);
  sensorHeight_ = std::max(lens.height, 0);
  polarWidth_ = std::clamp(options.polarWidth, 1, static_cast<int>(kMaxCells));
  polarHeight_ = std::clamp(options.polarHeight, 1,
                            static_cast<int>(kMaxCells / static_cast<std::size_t>(polarWidth_)));
  const int s = std::max(options.subsamples, 1);
  const int PW = polarWidth_;
  const int PH = polarHeight_;
  const std::size_t cells = static_cast<std::size_t>(PW) * static_cast<std::size_t>(PH);
  // A lens that cannot be used gives an empty table: every cell masked.
  lensStatus_ = validateLens(lens);
  if (lensStatus_.ok() &&
      static_cast<std::uint64_t>(lens.width) * static_cast<std::uint64_t>(lens.height) >
          std::uint64_t{0xffffffffu}) {
    lensStatus_ = Error{"unwarp: a sensor of more than 2^32 - 1 pixels"};
  }
  const int W = lensStatus_.ok() ? sensorWidth_ : 0;
  const int H = lensStatus_.ok() ? sensorHeight_ : 0;

  // Step 1: the mask. A cell is covered when its centre projects inside the circle and onto the
  // sensor; keep the projection for the cells that get no sample.
  cellMask_.assign(cells, 0);
  std::vector<glm::dvec2> centrePixel(cells, glm::dvec2(0.0));
  for (int i = 0; i < PH; ++i) {
    for (int j = 0; j < PW; ++j) {
      const std::size_t c = static_cast<std::size_t>(i) * PW + j;
      const glm::dvec3 d = polarToDirection({j + 0.5, i + 0.5}, PW, PH);
      const std::optional<glm::dvec2> q = lens.project(d);
      if (!q || !(q->x >= 0.0 && q->x < W && q->y >= 0.0 && q->y < H)) continue;
      if (!lens.unproject(*q)) continue;
      cellMask_[c] = 1;
      centrePixel[c] = *q;
    }
  }
  maskedCells_ = static_cast<std::size_t>(std::count(cellMask_.begin(), cellMask_.end(), 0));

  const auto cellOf = [&](const glm::dvec3& d) -> int {
    if (d.z < 0.0) return -1;  // below the horizon
    const Cell cell = directionToPolarCell(d, PW, PH);
    return cell.i * PW + cell.j;
  };

  // Step 2: the samples, row by row over the grid of pixel corners.
  std::vector<std::uint32_t> entryPixel;
  std::vector<std::uint32_t> entrySlot;
  std::vector<float> entryWeight;
  std::vector<float> entryDir;  // 3 per entry
  meanDirections_ = options.meanDirections;
  entryPixel.reserve(static_cast<std::size_t>(W) * H * 3 / 2);
  entrySlot.reserve(entryPixel.capacity());
  entryWeight.reserve(entryPixel.capacity());
  const auto cornerRow = [&](int y, std::vector<Corner>& row) {
    row.assign(static_cast<std::size_t>(W) + 1, Corner{});
    for (int x = 0; x <= W; ++x) {
      const std::optional<glm::dvec3> d = lens.unproject({static_cast<double>(x), y});
      if (!d) continue;
      row[static_cast<std::size_t>(x)] = Corner{*d, cellOf(*d), true};
    }
  };
  std::vector<Corner> top;
  std::vector<Corner> bottom;
  if (W > 0 && H > 0) cornerRow(0, top);
  struct Part {
    int cell;
    double weight;   // samples, then solid angle
    glm::dvec3 dir;  // sum of the samples' directions
  };
  std::vector<Part> parts;  // the cells of one split pixel
  for (int y = 0; y < H; ++y) {
    cornerRow(y + 1, bottom);
    for (int x = 0; x < W; ++x) {
      const Corner& a = top[static_cast<std::size_t>(x)];
      const Corner& b = top[static_cast<std::size_t>(x) + 1];
      const Corner& c = bottom[static_cast<std::size_t>(x) + 1];
      const Corner& d = bottom[static_cast<std::size_t>(x)];
      const int validCorners = a.valid + b.valid + c.valid + d.valid;
      if (validCorners == 0) continue;  // outside the circle (a rim sliver < 1/(8 R) px is lost)
      const std::uint32_t pixel = static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(W) +
                                  static_cast<std::uint32_t>(x);
      const std::uint32_t phase = static_cast<std::uint32_t>((x & 1) + 2 * (y & 1));
      const auto emit = [&](int cell, double omega, const glm::dvec3& dir) {
        entryPixel.push_back(pixel);
        entrySlot.push_back(4u * static_cast<std::uint32_t>(cell) + phase);
        entryWeight.push_back(static_cast<float>(omega));
        if (!meanDirections_) return;
        const glm::dvec3 u = glm::normalize(dir);
        entryDir.insert(entryDir.end(), {static_cast<float>(u.x), static_cast<float>(u.y),
                                         static_cast<float>(u.z)});
      };
      // One cell: one entry, weight = the quadrilateral's solid angle.
      if (validCorners == 4 && a.cell >= 0 && a.cell == b.cell && a.cell == c.cell &&
          a.cell == d.cell) {
        const double omega = quadSolidAngle(a.dir, b.dir, c.dir, d.dir);
        sampledSolidAngle_ += omega;
        if (cellMask_[static_cast<std::size_t>(a.cell)]) {
          emit(a.cell, omega, a.dir + b.dir + c.dir + d.dir);
        }
        continue;
      }
      // Several cells, the rim or the horizon: s x s sub-pixel samples. A rim pixel (a corner
      // beyond the circle) is used when its centre is inside: its whole solid angle (density at
      // the centre x 1 px^2, the midpoint rule, so rim slivers cancel) is shared by its samples
      // inside the circle; a pixel whose centre is outside mixes in the dark beyond and is left
      // out.
      const bool inside = validCorners == 4;
      double pixelOmega = 0.0;
      if (inside) {
        pixelOmega = quadSolidAngle(a.dir, b.dir, c.dir, d.dir);
      } else {
        const glm::dvec2 q{x + 0.5, y + 0.5};
        const std::optional<glm::dvec3> w = lens.unproject(q);
        if (!w) continue;
        pixelOmega = solidAngleDensity(lens, q, *w, 0.25);
      }
      ++splitPixels_;
      sampledSolidAngle_ += pixelOmega;
      parts.clear();
      int samples = 0;
      for (int v = 0; v < s; ++v) {
        for (int u = 0; u < s; ++u) {
          const double fu = (u + 0.5) / s;
          const double fv = (v + 0.5) / s;
          glm::dvec3 dir;
          if (inside) {
            // The sub-pixel centre by bilinear interpolation of the corner directions (error
            // second order in the pixel size).
            dir = glm::normalize((1.0 - fv) * ((1.0 - fu) * a.dir + fu * b.dir) +
                                 fv * ((1.0 - fu) * d.dir + fu * c.dir));
          } else {
            const std::optional<glm::dvec3> w = lens.unproject({x + fu, y + fv});
            if (!w) continue;
            dir = *w;
          }
          ++samples;
          const int cell = cellOf(dir);
          if (cell < 0 || !cellMask_[static_cast<std::size_t>(cell)]) continue;
          auto it = std::find_if(parts.begin(), parts.end(),
                                 [cell](const Part& e) { return e.cell == cell; });
          if (it == parts.end()) {
            parts.push_back(Part{cell, 1.0, dir});
          } else {
            it->weight += 1.0;
            it->dir += dir;
          }
        }
      }
      if (samples == 0) {
        // No sample centre inside (a rim pixel at a tip of the circle): all at the centre's cell.
        const std::optional<glm::dvec3> w = lens.unproject({x + 0.5, y + 0.5});
        const int cell = w ? cellOf(*w) : -1;
        if (cell >= 0 && cellMask_[static_cast<std::size_t>(cell)]) {
          parts.push_back(Part{cell, 1.0, *w});
        }
        samples = 1;
      }
      // Equal shares of the pixel's solid angle per sample inside the circle.
      for (Part& part : parts) part.weight *= pixelOmega / samples;
      for (const Part& part : parts) emit(part.cell, part.weight, part.dir);
    }
    std::swap(top, bottom);
  }

  const auto centreInside = [&](int x, int y) {
    return lens.unproject({x + 0.5, y + 0.5}).has_value();
  };

  // Step 3: per-cell sums of the stored (float) weights, per cell and per mosaic phase.
  std::vector<double> phaseSum(4 * cells, 0.0);
  for (std::size_t e = 0; e < entrySlot.size(); ++e) phaseSum[entrySlot[e]] += entryWeight[e];
  cellWeight_.assign(cells, 0.0f);
  invWeight_.assign(cells, 0.0f);
  invPhase_.assign(6 * cells, 0.0f);
  const auto inverse = [](double sum) { return sum > 0.0 ? static_cast<float>(1.0 / sum) : 0.0f; };
  for (std::size_t c = 0; c < cells; ++c) {
    const double* ps = &phaseSum[4 * c];
    const double total = ps[0] + ps[1] + ps[2] + ps[3];
    cellWeight_[c] = static_cast<float>(total);
    invWeight_[c] = inverse(total);
    for (int k = 0; k < 4; ++k) invPhase_[6 * c + static_cast<std::size_t>(k)] = inverse(ps[k]);
    invPhase_[6 * c + 4] = inverse(ps[1] + ps[2]);
    invPhase_[6 * c + 5] = inverse(ps[0] + ps[3]);
    if (!cellMask_[c]) continue;
    const glm::dvec2 q = centrePixel[c];
    if (total <= 0.0) {
      // Step 4: a covered cell without samples: bilinear taps at its centre's projection.
      BilinearFill f;
      f.cell = static_cast<std::uint32_t>(c);
      const double gx = q.x - 0.5;
      const double gy = q.y - 0.5;
      const double x0 = std::floor(gx);
      const double y0 = std::floor(gy);
      const double tx = gx - x0;
      const double ty = gy - y0;
      const auto clampX = [W](double v) {
        return static_cast<std::uint32_t>(std::clamp(static_cast<int>(v), 0, W - 1));
      };
      const auto clampY = [H](double v) {
        return static_cast<std::uint32_t>(std::clamp(static_cast<int>(v), 0, H - 1));
      };
      const std::uint32_t xs[2] = {clampX(x0), clampX(x0 + 1.0)};
      const std::uint32_t ys[2] = {clampY(y0), clampY(y0 + 1.0)};
      const double wx[2] = {1.0 - tx, tx};
      const double wy[2] = {1.0 - ty, ty};
      // Taps whose centre lies beyond the circle (dark rim pixels) are left out, the others
      // renormalised; with none inside, the pixel under the centre alone.
      double sum = 0.0;
      double tapWeight[4];
      for (int t = 0; t < 4; ++t) {
        const int ix = t & 1;
        const int iy = t >> 1;
        f.pixel[t] = ys[iy] * static_cast<std::uint32_t>(W) + xs[ix];
        tapWeight[t] = centreInside(static_cast<int>(xs[ix]), static_cast<int>(ys[iy]))
                           ? wx[ix] * wy[iy]
                           : 0.0;
        sum += tapWeight[t];
      }
      for (int t = 0; t < 4; ++t) {
        f.weight[t] = sum > 0.0 ? static_cast<float>(tapWeight[t] / sum) : 0.0f;
      }
      if (sum <= 0.0) {
        f.pixel[0] =
            clampY(std::floor(q.y)) * static_cast<std::uint32_t>(W) + clampX(std::floor(q.x));
        f.weight[0] = 1.0f;
      }
      bilinear_.push_back(f);
    }
    if (ps[0] <= 0.0 || ps[1] <= 0.0 || ps[2] <= 0.0 || ps[3] <= 0.0) {
      // A Bayer phase without samples: the nearest pixel of each phase.
      PhaseFill f;
      f.cell = static_cast<std::uint32_t>(c);
      for (int k = 0; k < 4; ++k) {
        // The nearest of the phase; if its centre is beyond the circle, the nearest of its
        // same-phase neighbours whose centre is inside.
        int px = nearestOfParity(q.x, k & 1, W);
        int py = nearestOfParity(q.y, k >> 1, H);
        if (!centreInside(px, py)) {
          double best = 1e300;
          const int x0 = px;
          const int y0 = py;
          for (int dy = -2; dy <= 2; dy += 2) {
            for (int dx = -2; dx <= 2; dx += 2) {
              const int cx = x0 + dx;
              const int cy = y0 + dy;
              if (cx < 0 || cx >= W || cy < 0 || cy >= H || !centreInside(cx, cy)) continue;
              const double d2 =
                  (cx + 0.5 - q.x) * (cx + 0.5 - q.x) + (cy + 0.5 - q.y) * (cy + 0.5 - q.y);
              if (d2 < best) {
                best = d2;
                px = cx;
                py = cy;
              }
            }
          }
        }
        f.pixel[k] = static_cast<std::uint32_t>(py) * static_cast<std::uint32_t>(W) +
                     static_cast<std::uint32_t>(px);
      }
      phaseFill_.push_back(f);
    }
  }

  // Step 5: the entries in slot order (cell, then Bayer phase), pixel order within a slot (a
  // stable counting sort), so each cell's entries are one run; the geometric mean direction of
  // every cell for cells without luminance.
  if (entrySlot.size() > std::size_t{0xffffffffu}) {  // the runs' bounds are 32-bit
    lensStatus_ = Error{"unwarp: more than 2^32 - 1 table entries"};
    entrySlot.clear();
    entryPixel.clear();
    entryWeight.clear();
    entryDir.clear();
  }
  // Every slot's run is padded to a multiple of 4 entries (weight 0, the run's last pixel), so
  // the kernels read whole vectors with no tail.
  constexpr std::uint32_t kPad = 0xffffffffu;
  slotStart_.assign(4 * cells + 1, 0u);
  for (const std::uint32_t slot : entrySlot) ++slotStart_[slot + 1];
  for (std::size_t k = 0; k < 4 * cells; ++k) {
    slotStart_[k + 1] = slotStart_[k] + ((slotStart_[k + 1] + 3u) & ~3u);
  }
  const std::size_t n = slotStart_.back();
  src_.assign(n, 0u);
  weight_.assign(n, 0.0f);
  if (meanDirections_) {
    qa_.assign(n, 0);
    qb_.assign(n, 0);
  }
  std::vector<std::uint32_t> order(n, kPad);  // table index -> build entry (kPad: padding)
  {
    std::vector<std::uint32_t> next(slotStart_.begin(), slotStart_.end() - 1);
    for (std::size_t e = 0; e < entrySlot.size(); ++e) {
      const std::uint32_t i = next[entrySlot[e]]++;
      order[i] = static_cast<std::uint32_t>(e);
      src_[i] = entryPixel[e];
      weight_[i] = entryWeight[e];
    }
    for (std::size_t k = 0; k < 4 * cells; ++k) {
      for (std::uint32_t i = next[k]; i < slotStart_[k + 1]; ++i) src_[i] = src_[i - 1];
    }
  }
  realEntries_ = entrySlot.size();
  if (meanDirections_) {
    // Per cell a tangent frame (t1, t2, c0) at its geometric mean direction, and the entries'
    // directions in it: (a, b) as int16 in units of the cell's scale (its largest |a|, |b| /
    // 32767, so the step is that / 32767: 2.7e-7 rad for a 1-degree cell).
    geometricDir_.resize(3 * cells);
    frame_.resize(9 * cells);
    dirScale_.assign(cells, 0.0f);
    for (std::size_t c = 0; c < cells; ++c) {
      const glm::dvec3 g = polarCellMeanDirection(static_cast<int>(c % static_cast<std::size_t>(PW)),
                                                  static_cast<int>(c / static_cast<std::size_t>(PW)),
                                                  PW, PH);
      geometricDir_[3 * c] = static_cast<float>(g.x);
      geometricDir_[3 * c + 1] = static_cast<float>(g.y);
      geometricDir_[3 * c + 2] = static_cast<float>(g.z);
      const glm::dvec3 c0 = glm::normalize(g);
      const glm::dvec3 axis = std::abs(c0.z) < 0.9 ? glm::dvec3(0.0, 0.0, 1.0) : glm::dvec3(1.0, 0.0, 0.0);
      const glm::dvec3 t1 = glm::normalize(glm::cross(axis, c0));
      const glm::dvec3 t2 = glm::cross(c0, t1);
      const std::uint32_t b = slotStart_[4 * c];
      const std::uint32_t e = slotStart_[4 * c + 4];
      const auto dirOf = [&](std::uint32_t i) {
        const float* d = &entryDir[3 * static_cast<std::size_t>(order[i])];
        return glm::dvec3(d[0], d[1], d[2]);
      };
      double extent = 0.0;
      for (std::uint32_t i = b; i < e; ++i) {
        if (order[i] == kPad) continue;
        const glm::dvec3 d = dirOf(i);
        extent = std::max({extent, std::abs(glm::dot(d, t1)), std::abs(glm::dot(d, t2))});
      }
      const double scale = extent > 0.0 ? extent / 32767.0 : 1.0;
      dirScale_[c] = static_cast<float>(scale);
      const double step = static_cast<double>(dirScale_[c]);
      for (std::uint32_t i = b; i < e; ++i) {
        if (order[i] == kPad) continue;
        const glm::dvec3 d = dirOf(i);
        const auto quantise = [step](double v) {
          return static_cast<std::int16_t>(std::clamp(std::lround(v / step), -32767L, 32767L));
        };
        qa_[i] = quantise(glm::dot(d, t1));
        qb_[i] = quantise(glm::dot(d, t2));
      }
      const glm::dvec3 basis[3] = {t1, t2, c0};
      for (int k = 0; k < 3; ++k) {
        for (int q = 0; q < 3; ++q) frame_[9 * c + static_cast<std::size_t>(3 * k + q)] = static_cast<float>(basis[k][q]);
      }
    }
  }
}

const std::vector<std::uint8_t>& Unwarper::cellMask() const { return cellMask_; }
std::size_t Unwarper::maskedCells() const { return maskedCells_; }

std::vector<float> Unwarper::pixelSolidAngles() const {
  std::vector<float> omega(static_cast<std::size_t>(sensorWidth_) * sensorHeight_, 0.0f);
  for (std::size_t e = 0; e < src_.size(); ++e) omega[src_[e]] += weight_[e];
  return omega;
}

// --- Running the table --------------------------------------------------------------------------
namespace {
/// A cell's mean direction sum w Y d / sum w Y from its sums in the cell's frame t1, t2, c0
/// (frame: 9 floats) in int16 steps of `scale`: dir = {sum wY qa, sum wY qb, sum wY q^2}; the
/// normal component sum wY sqrt(1 - r^2) = sum wY - scale^2 / 2 sum wY q^2 (the r^4 / 8 left out:
/// 1e-8 relative for 1-degree cells). Where the cell has no (finite) luminance, its geometric
/// mean direction.
inline void meanDirectionOf(V4 dir, float sumWY, float scale, const float* frame,
                            const float* geometric, float* m) {
  if (sumWY > 0.0f && std::isfinite(sumWY)) {
    const float inv = 1.0f / sumWY;
    const float a = dir[0] * scale;
    const float b = dir[1] * scale;
    const float n = sumWY - 0.5f * scale * scale * dir[2];
    for (int q = 0; q < 3; ++q) m[q] = (a * frame[q] + b * frame[3 + q] + n * frame[6 + q]) * inv;
    if (std::isfinite(m[0]) && std::isfinite(m[1]) && std::isfinite(m[2])) return;
  }
  m[0] = geometric[0];
  m[1] = geometric[1];
  m[2] = geometric[2];
}
}  // namespace

template <bool kDirs, class Load>
void Unwarper::runMono(const Load& load, bool bayer, PixelFormat format, PolarMap& out) const {
  const std::size_t cells = cellMask_.size();
  const Entries t{src_.data(), weight_.data(), qa_.data(), qb_.data()};
  float* rgb = out.rgb.data();
  float* md = kDirs ? out.meanDirection.data() : nullptr;
  const std::uint32_t* start = slotStart_.data();
  if (!bayer) {
    // Mean = sum(w L) / sum(w), grey.
    for (std::size_t c = 0; c < cells; ++c) {
      const V4 s = monoSums<kDirs>(t, start[4 * c], start[4 * c + 4], load);
      const float v = s[0] * invWeight_[c];
      rgb[3 * c] = v;
      rgb[3 * c + 1] = v;
      rgb[3 * c + 2] = v;
      if constexpr (kDirs) meanDirectionOf(V4{s[1], s[2], s[3], 0.0f}, s[0], dirScale_[c], &frame_[9 * c], &geometricDir_[3 * c], md + 3 * c);
    }
    for (const BilinearFill& f : bilinear_) {
      const float v = f.weight[0] * load(f.pixel[0]) + f.weight[1] * load(f.pixel[1]) +
                      f.weight[2] * load(f.pixel[2]) + f.weight[3] * load(f.pixel[3]);
      std::fill_n(rgb + 3 * f.cell, 3, v);
    }
    return;
  }
  // Per colour: R and B from one phase each, G from the other two; the mean direction over
  // all four (each mosaic pixel weighted by its own radiance).
  const BayerSites sites = bayerSites(format).value_or(BayerSites{});
  const std::size_t r = static_cast<std::size_t>(sites.red);
  const std::size_t b = static_cast<std::size_t>(sites.blue);
  const std::size_t g1 = (r == 0 || r == 3) ? 1 : 0;  // r + b == 3 in every pattern
  const std::size_t g2 = 3 - g1;
  const std::size_t gInv = g1 == 1 ? 4 : 5;
  for (std::size_t c = 0; c < cells; ++c) {
    V4 s[4];
    for (std::size_t k = 0; k < 4; ++k) {
      s[k] = monoSums<kDirs>(t, start[4 * c + k], start[4 * c + k + 1], load);
    }
    const float* inv = invPhase_.data() + 6 * c;
    rgb[3 * c] = s[r][0] * inv[r];
    rgb[3 * c + 1] = (s[g1][0] + s[g2][0]) * inv[gInv];
    rgb[3 * c + 2] = s[b][0] * inv[b];
    if constexpr (kDirs) {
      const V4 all = (s[0] + s[1]) + (s[2] + s[3]);
      meanDirectionOf(V4{all[1], all[2], all[3], 0.0f}, all[0], dirScale_[c], &frame_[9 * c], &geometricDir_[3 * c], md + 3 * c);
    }
  }
  for (const PhaseFill& f : phaseFill_) {
    const float* inv = invPhase_.data() + 6 * static_cast<std::size_t>(f.cell);
    float* out3 = rgb + 3 * static_cast<std::size_t>(f.cell);
    if (inv[r] == 0.0f) out3[0] = load(f.pixel[r]);
    if (inv[gInv] == 0.0f) out3[1] = 0.5f * (load(f.pixel[g1]) + load(f.pixel[g2]));
    if (inv[b] == 0.0f) out3[2] = load(f.pixel[b]);
  }
}

template <bool kDirs, class Load>
void Unwarper::runRgb(const Load& load, PolarMap& out) const {
  const std::size_t cells = cellMask_.size();
  const Entries t{src_.data(), weight_.data(), qa_.data(), qb_.data()};
  float* rgb = out.rgb.data();
  float* md = kDirs ? out.meanDirection.data() : nullptr;
  const std::uint32_t* start = slotStart_.data();
  for (std::size_t c = 0; c < cells; ++c) {
    V4 s;
    V4 d;
    rgbSums<kDirs>(t, start[4 * c], start[4 * c + 4], load, s, d);
    const float inv = invWeight_[c];
    rgb[3 * c] = s[0] * inv;
    rgb[3 * c + 1] = s[1] * inv;
    rgb[3 * c + 2] = s[2] * inv;
    if constexpr (kDirs) meanDirectionOf(d, s[3], dirScale_[c], &frame_[9 * c], &geometricDir_[3 * c], md + 3 * c);
  }
  for (const BilinearFill& f : bilinear_) {
    float v[4][3];
    for (int k = 0; k < 4; ++k) load(f.pixel[k], v[k]);
    for (int k = 0; k < 3; ++k) {
      rgb[3 * f.cell + static_cast<std::uint32_t>(k)] =
          f.weight[0] * v[0][k] + f.weight[1] * v[1][k] + f.weight[2] * v[2][k] +
          f.weight[3] * v[3][k];
    }
  }
}

/// Runs the mono or RGB pass with or without the mean directions (one dispatch per frame).
template <class Load>
void Unwarper::runMonoFor(const Load& load, bool bayer, PixelFormat format, PolarMap& out) const {
  if (withMeanDirections(out)) {
    runMono<true>(load, bayer, format, out);
  } else {
    runMono<false>(load, bayer, format, out);
  }
}
template <class Load>
void Unwarper::runRgbFor(const Load& load, PolarMap& out) const {
  if (withMeanDirections(out)) {
    runRgb<true>(load, out);
  } else {
    runRgb<false>(load, out);
  }
}

bool Unwarper::withMeanDirections(PolarMap& out) const {
  if (!meanDirections_ || qa_.size() != src_.size()) {
    out.meanDirection.clear();  // uniform cells
    return false;
  }
  out.meanDirection.resize(3 * cellMask_.size());
  return true;
}

PolarMap Unwarper::unwarp(const Image& radiance) const {
  PolarMap out(polarWidth_, polarHeight_);
  if (radiance.width != sensorWidth_ || radiance.height != sensorHeight_ ||
      radiance.rgb.size() != 3 * static_cast<std::size_t>(sensorWidth_) * sensorHeight_ ||
      radiance.empty()) {
    return out;
  }
  runRgbFor(RgbImage{radiance.rgb.data()}, out);
  return out;
}

Result<PolarMap> Unwarper::unwarp(const RawFrame& frame, const Response& response) const {
  PolarMap out(polarWidth_, polarHeight_);
  if (Status s = unwarpInto(frame, response, out); !s) return Error{s.error()};
  return out;
}

Status Unwarper::unwarpInto(const RawFrame& frame, const Response& response, PolarMap& out) const {
  if (Status v = frame.validate(); !v) return Error{"unwarp: " + v.error()};
  if (frame.width != sensorWidth_ || frame.height != sensorHeight_) {
    return Error{"unwarp: frame " + std::to_string(frame.sequence) + " is " +
                 std::to_string(frame.width) + "x" + std::to_string(frame.height) +
                 ", the lens is " + std::to_string(sensorWidth_) + "x" +
                 std::to_string(sensorHeight_)};
  }
  if (out.width != polarWidth_ || out.height != polarHeight_ ||
      out.rgb.size() != 3 * cellMask_.size()) {
    out = PolarMap(polarWidth_, polarHeight_);
  }
  if (!lensStatus_.ok()) return Error{"unwarp: unusable lens: " + lensStatus_.error()};
  const bool integer = frame.format != PixelFormat::RgbFloat;
  if (integer && response.model() != Response::Model::Identity &&
      frame.bitDepth != response.bits()) {
    return Error{"unwarp: frame " + std::to_string(frame.sequence) + " has " +
                 std::to_string(frame.bitDepth) + "-bit codes, the response is for " +
                 std::to_string(response.bits()) + " bits"};
  }
  const std::uint8_t* data = frame.data.data();
  const PixelFormat f = frame.format;
  const std::span<const float> lut = response.lut();
  const bool identity = lut.empty();
  const int containerBits = 8 * bytesPerPixel(f) / channelCount(f);
  const float* table = identity || !integer ? nullptr : lutForCodes(lut, containerBits);
  const bool bayer = bayerSites(f).has_value();
  const auto mono = [&](const auto& load) { runMonoFor(load, bayer, f, out); };
  const auto rgb = [&](const auto& load) { runRgbFor(load, out); };
  switch (f) {
    case PixelFormat::Mono8:
    case PixelFormat::BayerRG8:
    case PixelFormat::BayerGR8:
    case PixelFormat::BayerGB8:
    case PixelFormat::BayerBG8:
      if (identity) {
        mono(MonoIdentity<false>{data});
      } else {
        mono(MonoLut<false>{data, table});
      }
      break;
    case PixelFormat::Mono16:
    case PixelFormat::BayerRG16:
    case PixelFormat::BayerGR16:
    case PixelFormat::BayerGB16:
    case PixelFormat::BayerBG16:
      if (identity) {
        mono(MonoIdentity<true>{data});
      } else {
        mono(MonoLut<true>{data, table});
      }
      break;
    case PixelFormat::Rgb8:
      if (identity) {
        rgb(RgbIdentity<false>{data});
      } else {
        rgb(RgbLut<false>{data, table});
      }
      break;
    case PixelFormat::Rgb16:
      if (identity) {
        rgb(RgbIdentity<true>{data});
      } else {
        rgb(RgbLut<true>{data, table});
      }
      break;
    case PixelFormat::RgbFloat: rgb(RgbFloatBytes{data}); break;
  }
  return {};
}


}  // namespace ls::capture
