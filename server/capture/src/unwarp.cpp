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

#include "ls/core/mapping.h"

namespace ls::capture {
namespace {

// Entry keys: cell | phase << cellBits in the low kSlotBits bits (so one AND gives the cell, or
// the phase-major slot of a Bayer frame), the pixel advance to the next entry above them.
constexpr int kSlotBits = 22;
constexpr int kAdvanceShift = kSlotBits;
constexpr std::uint32_t kMaxAdvance = (std::uint32_t{1} << (32 - kSlotBits)) - 1u;
constexpr std::size_t kMaxCells = std::size_t{1} << (kSlotBits - 2);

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

/// The weight of a pixel in its cell's mean direction: an RGB pixel's luminance, a mono or
/// Bayer pixel's radiance (negative counts as 0).
template <class Load>
auto rgbLuminance(const Load& load) {
  return [&load](std::uint32_t p) {
    float v[3];
    load(p, v);
    return std::max(static_cast<float>(luminance(v[0], v[1], v[2])), 0.0f);
  };
}
template <class Load>
auto monoLuminance(const Load& load) {
  return [&load](std::uint32_t p) { return std::max(load(p), 0.0f); };
}

// --- The streaming kernels ----------------------------------------------------------------------
// kBanks accumulator banks, entries dealt round-robin: consecutive entries of one cell do not
// wait on each other's read-modify-write through memory. Both paths (Image and RawFrame) run
// these same loops, so they add the same numbers in the same order.
constexpr int kBanks = 2;

/// bank[e % kBanks][key & mask] += w L (mask keeps the cell, or the cell and the Bayer phase);
/// banks `stride` apart.
template <class Load>
void accumulateMono(std::span<const std::uint32_t> key, std::span<const float> weight,
                    std::uint32_t p, const Load& load, std::uint32_t mask, float* __restrict acc,
                    std::size_t stride) {
  const std::size_t n = key.size();
  const std::uint32_t* k = key.data();
  const float* w = weight.data();
  const auto slot = [mask](std::uint32_t kk) { return kk & mask; };
  std::size_t e = 0;
  for (; e + kBanks <= n; e += kBanks) {
    for (int b = 0; b < kBanks; ++b) {
      const std::uint32_t kb = k[e + static_cast<std::size_t>(b)];
      acc[static_cast<std::size_t>(b) * stride + slot(kb)] +=
          w[e + static_cast<std::size_t>(b)] * load(p);
      p += kb >> kAdvanceShift;
    }
  }
  for (; e < n; ++e) {
    acc[slot(k[e])] += w[e] * load(p);
    p += k[e] >> kAdvanceShift;
  }
}

/// bank[e % kBanks][3 cell + c] += w L_c, cell = key & mask.
template <class Load>
void accumulateRgb(std::span<const std::uint32_t> key, std::span<const float> weight,
                   std::uint32_t p, const Load& load, std::uint32_t mask, float* __restrict acc,
                   std::size_t stride) {
  const std::size_t n = key.size();
  const std::uint32_t* k = key.data();
  const float* w = weight.data();
  float v[3];
  std::size_t e = 0;
  for (; e + kBanks <= n; e += kBanks) {
    for (int b = 0; b < kBanks; ++b) {
      const std::uint32_t kb = k[e + static_cast<std::size_t>(b)];
      const float wb = w[e + static_cast<std::size_t>(b)];
      load(p, v);
      float* a = acc + static_cast<std::size_t>(b) * stride + 3 * (kb & mask);
      a[0] += wb * v[0];
      a[1] += wb * v[1];
      a[2] += wb * v[2];
      p += kb >> kAdvanceShift;
    }
  }
  for (; e < n; ++e) {
    load(p, v);
    float* a = acc + 3 * (k[e] & mask);
    for (int c = 0; c < 3; ++c) a[c] += w[e] * v[c];
    p += k[e] >> kAdvanceShift;
  }
}

/// Sum of the banks at index i, in a fixed order.
inline float bankSum(const float* acc, std::size_t stride, std::size_t i) {
  float s = acc[i];
  for (int b = 1; b < kBanks; ++b) s += acc[static_cast<std::size_t>(b) * stride + i];
  return s;
}

/// Zeroed per-thread scratch of n floats (no allocation once it has grown).
float* scratch(std::size_t n) {
  thread_local std::vector<float> buffer;
  if (buffer.size() < n) buffer.resize(n);
  std::fill_n(buffer.begin(), n, 0.0f);
  return buffer.data();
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

  // Step 5: pack the keys; advance = next pixel - this pixel, zero-weight entries bridging gaps
  // longer than kMaxAdvance.
  cellBits_ = 0;
  while ((std::size_t{1} << cellBits_) < cells) ++cellBits_;
  const auto keyOf = [this](std::uint32_t slot) {  // 4 cell + phase -> cell | phase << cellBits
    return (slot >> 2) | ((slot & 3u) << cellBits_);
  };
  key_.reserve(entrySlot.size());
  weight_.reserve(entrySlot.size());
  firstPixel_ = entryPixel.empty() ? 0u : entryPixel.front();
  for (std::size_t e = 0; e < entrySlot.size(); ++e) {
    std::uint32_t gap = e + 1 < entrySlot.size() ? entryPixel[e + 1] - entryPixel[e] : 0u;
    std::uint32_t step = std::min(gap, kMaxAdvance);
    key_.push_back(keyOf(entrySlot[e]) | (step << kAdvanceShift));
    weight_.push_back(entryWeight[e]);
    if (meanDirections_) dir_.insert(dir_.end(), entryDir.begin() + 3 * e, entryDir.begin() + 3 * e + 3);
    for (gap -= step; gap > 0; gap -= step) {
      step = std::min(gap, kMaxAdvance);
      key_.push_back(keyOf(entrySlot[e]) | (step << kAdvanceShift));
      weight_.push_back(0.0f);
      if (meanDirections_) dir_.insert(dir_.end(), {0.0f, 0.0f, 0.0f});
    }
  }
}

const std::vector<std::uint8_t>& Unwarper::cellMask() const { return cellMask_; }
std::size_t Unwarper::maskedCells() const { return maskedCells_; }

std::vector<float> Unwarper::pixelSolidAngles() const {
  std::vector<float> omega(static_cast<std::size_t>(sensorWidth_) * sensorHeight_, 0.0f);
  std::uint32_t p = firstPixel_;
  for (std::size_t e = 0; e < key_.size(); ++e) {
    omega[p] += weight_[e];
    p += key_[e] >> kAdvanceShift;
  }
  return omega;
}

// --- Running the table --------------------------------------------------------------------------
template <class Load>
void Unwarper::runMono(const Load& load, bool bayer, PixelFormat format, PolarMap& out) const {
  const std::size_t cells = cellMask_.size();
  const std::size_t stride = std::size_t{1} << cellBits_;  // between phases of a Bayer frame
  const std::size_t slots = bayer ? 4 * stride : cells;
  float* acc = scratch(kBanks * slots);
  float* rgb = out.rgb.data();
  const std::uint32_t cellMask = static_cast<std::uint32_t>(stride - 1);
  if (!bayer) {
    accumulateMono(key_, weight_, firstPixel_, load, cellMask, acc, slots);
    // Mean = sum(w L) / sum(w), grey.
    for (std::size_t c = 0; c < cells; ++c) {
      const float v = bankSum(acc, slots, c) * invWeight_[c];
      rgb[3 * c] = v;
      rgb[3 * c + 1] = v;
      rgb[3 * c + 2] = v;
    }
    for (const BilinearFill& f : bilinear_) {
      const float v = f.weight[0] * load(f.pixel[0]) + f.weight[1] * load(f.pixel[1]) +
                      f.weight[2] * load(f.pixel[2]) + f.weight[3] * load(f.pixel[3]);
      std::fill_n(rgb + 3 * f.cell, 3, v);
    }
    return;
  }
  const std::uint32_t slotMask = (std::uint32_t{4} << cellBits_) - 1u;  // cell and phase
  accumulateMono(key_, weight_, firstPixel_, load, slotMask, acc, slots);
  // Per colour: R and B from one phase each, G from the other two.
  const BayerSites sites = bayerSites(format).value_or(BayerSites{});
  const std::size_t r = static_cast<std::size_t>(sites.red);
  const std::size_t b = static_cast<std::size_t>(sites.blue);
  const std::size_t g1 = (r == 0 || r == 3) ? 1 : 0;  // r + b == 3 in every pattern
  const std::size_t g2 = 3 - g1;
  const std::size_t gInv = g1 == 1 ? 4 : 5;
  for (std::size_t c = 0; c < cells; ++c) {
    const float* inv = invPhase_.data() + 6 * c;
    rgb[3 * c] = bankSum(acc, slots, r * stride + c) * inv[r];
    rgb[3 * c + 1] =
        (bankSum(acc, slots, g1 * stride + c) + bankSum(acc, slots, g2 * stride + c)) * inv[gInv];
    rgb[3 * c + 2] = bankSum(acc, slots, b * stride + c) * inv[b];
  }
  for (const PhaseFill& f : phaseFill_) {
    const float* inv = invPhase_.data() + 6 * static_cast<std::size_t>(f.cell);
    float* out3 = rgb + 3 * static_cast<std::size_t>(f.cell);
    if (inv[r] == 0.0f) out3[0] = load(f.pixel[r]);
    if (inv[gInv] == 0.0f) out3[1] = 0.5f * (load(f.pixel[g1]) + load(f.pixel[g2]));
    if (inv[b] == 0.0f) out3[2] = load(f.pixel[b]);
  }
}

template <class Load>
void Unwarper::runRgb(const Load& load, PolarMap& out) const {
  const std::size_t cells = cellMask_.size();
  float* acc = scratch(kBanks * 3 * cells);
  const std::uint32_t cellMask = (std::uint32_t{1} << cellBits_) - 1u;
  accumulateRgb(key_, weight_, firstPixel_, load, cellMask, acc, 3 * cells);
  float* rgb = out.rgb.data();
  for (std::size_t c = 0; c < cells; ++c) {
    const float inv = invWeight_[c];
    for (std::size_t k = 0; k < 3; ++k) rgb[3 * c + k] = bankSum(acc, 3 * cells, 3 * c + k) * inv;
  }
  for (const BilinearFill& f : bilinear_) {
    float v[4][3];
    for (int t = 0; t < 4; ++t) load(f.pixel[t], v[t]);
    for (int k = 0; k < 3; ++k) {
      rgb[3 * f.cell + static_cast<std::uint32_t>(k)] =
          f.weight[0] * v[0][k] + f.weight[1] * v[1][k] + f.weight[2] * v[2][k] +
          f.weight[3] * v[3][k];
    }
  }
}

// Mean directions: per cell Sum w Y dir / Sum w Y over the table (Y: the luminance of an RGB
// pixel, the code's radiance of a mono or Bayer one); cells without luminance (or filled from
// neighbours) get their geometric mean direction.
template <class YLoad>
void Unwarper::runMeanDirections(const YLoad& y, PolarMap& out) const {
  const std::size_t cells = cellMask_.size();
  if (!meanDirections_ || dir_.size() != 3 * key_.size()) {
    out.meanDirection.clear();  // uniform cells
    return;
  }
  out.meanDirection.resize(3 * cells);
  float* acc = scratch(4 * cells);
  const std::uint32_t cellMask = (std::uint32_t{1} << cellBits_) - 1u;
  std::uint32_t p = firstPixel_;
  const std::size_t n = key_.size();
  for (std::size_t e = 0; e < n; ++e) {
    const std::uint32_t k = key_[e];
    const float wy = weight_[e] * y(p);
    float* a = acc + 4 * (k & cellMask);
    const float* d = dir_.data() + 3 * e;
    a[0] += wy * d[0];
    a[1] += wy * d[1];
    a[2] += wy * d[2];
    a[3] += wy;
    p += k >> kAdvanceShift;
  }
  const int W = polarWidth_;
  for (std::size_t c = 0; c < cells; ++c) {
    const float* a = acc + 4 * c;
    float* m = out.meanDirection.data() + 3 * c;
    if (a[3] > 0.0f && std::isfinite(a[3])) {
      const float inv = 1.0f / a[3];
      m[0] = a[0] * inv;
      m[1] = a[1] * inv;
      m[2] = a[2] * inv;
      if (std::isfinite(m[0]) && std::isfinite(m[1]) && std::isfinite(m[2])) continue;
    }
    const glm::dvec3 g = polarCellMeanDirection(static_cast<int>(c % static_cast<std::size_t>(W)),
                                                static_cast<int>(c / static_cast<std::size_t>(W)),
                                                W, polarHeight_);
    m[0] = static_cast<float>(g.x);
    m[1] = static_cast<float>(g.y);
    m[2] = static_cast<float>(g.z);
  }
}

PolarMap Unwarper::unwarp(const Image& radiance) const {
  PolarMap out(polarWidth_, polarHeight_);
  if (radiance.width != sensorWidth_ || radiance.height != sensorHeight_ ||
      radiance.rgb.size() != 3 * static_cast<std::size_t>(sensorWidth_) * sensorHeight_ ||
      radiance.empty()) {
    return out;
  }
  const RgbImage load{radiance.rgb.data()};
  runRgb(load, out);
  runMeanDirections(rgbLuminance(load), out);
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
  // One dispatch per frame: the load runs the radiance pass, then the mean directions' pass.
  const auto mono = [&](const auto& load) {
    runMono(load, bayer, f, out);
    runMeanDirections(monoLuminance(load), out);
  };
  const auto rgb = [&](const auto& load) {
    runRgb(load, out);
    runMeanDirections(rgbLuminance(load), out);
  };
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
