#include "ls/core/warp.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "ls/core/check.h"
#include "ls/core/fast_trig.h"
#include "ls/core/mapping.h"
#include "ls/core/sanitize.h"

namespace ls {
namespace {

constexpr double kInvTwoPi = 1.0 / kTwoPi;
constexpr double kUniformPdf = 1.0 / kTwoPi;
constexpr double kMaxFinite = std::numeric_limits<double>::max();

// Luminance of a cell in double; a luminance that is negative or not finite counts as black
// (the sanitising rule applied to Y of the raw channels).
inline double cellLuminance(const float* c) {
  return sanitizeRadiance(luminance(static_cast<double>(c[0]), static_cast<double>(c[1]),
                                    static_cast<double>(c[2])));
}

// Two doubles as one SSE2 / NEON register (GCC and Clang vector extensions; scalar elsewhere).
using Double2 = double __attribute__((vector_size(16)));
using Mask2 = long long __attribute__((vector_size(16)));
inline Double2 load2(const double* p) {
  Double2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// cellLuminance of each cell of a row into cdf[j + 1] (the running sums are taken in place
// afterwards) and the row's radiance copied unchanged into dst. With SSE2, four cells (12
// floats) per step: the same double operations in the same order as the scalar path, so the
// values are bit for bit those of cellLuminance.
void luminanceRow(const float* src, int w, float* dst, double* cdf) {
  int j = 0;
#if defined(__SSE2__)
  const __m128d kr = _mm_set1_pd(0.2126), kg = _mm_set1_pd(0.7152), kb = _mm_set1_pd(0.0722);
  const __m128d zero = _mm_setzero_pd(), maxFinite = _mm_set1_pd(kMaxFinite);
  const auto lum2 = [&](__m128d r, __m128d g, __m128d b) {
    const __m128d y = _mm_add_pd(_mm_add_pd(_mm_mul_pd(kr, r), _mm_mul_pd(kg, g)), _mm_mul_pd(kb, b));
    return _mm_and_pd(y, _mm_and_pd(_mm_cmpge_pd(y, zero), _mm_cmple_pd(y, maxFinite)));
  };
  for (; j + 4 <= w; j += 4) {
    const __m128 a = _mm_loadu_ps(src + 3 * j);      // r0 g0 b0 r1
    const __m128 b = _mm_loadu_ps(src + 3 * j + 4);  // g1 b1 r2 g2
    const __m128 c = _mm_loadu_ps(src + 3 * j + 8);  // b2 r3 g3 b3
    _mm_storeu_ps(dst + 3 * j, a);
    _mm_storeu_ps(dst + 3 * j + 4, b);
    _mm_storeu_ps(dst + 3 * j + 8, c);
    const __m128d a0 = _mm_cvtps_pd(a), a1 = _mm_cvtps_pd(_mm_movehl_ps(a, a));  // r0 g0|b0 r1
    const __m128d b0 = _mm_cvtps_pd(b), b1 = _mm_cvtps_pd(_mm_movehl_ps(b, b));  // g1 b1|r2 g2
    const __m128d c0 = _mm_cvtps_pd(c), c1 = _mm_cvtps_pd(_mm_movehl_ps(c, c));  // b2 r3|g3 b3
    _mm_storeu_pd(cdf + j + 1, lum2(_mm_shuffle_pd(a0, a1, 2), _mm_shuffle_pd(a0, b0, 1),
                                    _mm_shuffle_pd(a1, b0, 2)));
    _mm_storeu_pd(cdf + j + 3, lum2(_mm_shuffle_pd(b1, c0, 2), _mm_shuffle_pd(b1, c1, 1),
                                    _mm_shuffle_pd(c0, c1, 2)));
  }
#endif
  for (; j < w; ++j) {
    dst[3 * j] = src[3 * j];
    dst[3 * j + 1] = src[3 * j + 1];
    dst[3 * j + 2] = src[3 * j + 2];
    cdf[j + 1] = cellLuminance(src + 3 * j);
  }
}

// Running sums in place over R rows stride apart (cdf[j + 1] holds Y_j on entry, the sum of
// Y_0..Y_j on return, cdf[0] = 0): R independent addition chains, so the prefix sums are not
// bound by the latency of one chain; each row's additions are in the scalar order.
template <int R>
void prefixRows(double* cdf, std::size_t stride, int w) {
  double acc[R];
  double* row[R];
  for (int r = 0; r < R; ++r) {
    acc[r] = 0.0;
    row[r] = cdf + static_cast<std::size_t>(r) * stride;
    row[r][0] = 0.0;
  }
  for (int j = 1; j <= w; ++j)
    for (int r = 0; r < R; ++r) {
      acc[r] += row[r][j];
      row[r][j] = acc[r];
    }
}

// The map's radiance copied as it is (the warp keeps no pointer to the map: radiance() and the
// pdf read the copy, sanitising on read) and every row's unnormalised CDF over columns,
// cdf[i stride + j] = sum_{j' < j} Y_{i j'}, rows stride apart (stride >= W + 1); the padding
// past each row's W + 1 values is +infinity (never <= a search threshold). One pass over the
// map: the vectors only grow, so once warmed up to a map size a rebuild allocates nothing.
void buildRowCdfs(const PolarMap& map, std::size_t stride, std::vector<double>& cdf,
                  std::vector<float>& rgb) {
  const int h = map.height, w = map.width;
  cdf.resize(static_cast<std::size_t>(h) * stride);
  rgb.resize(3 * map.cellCount());
  constexpr int kRows = 8;
  int i = 0;
  const auto block = [&](auto rows) {
    constexpr int R = decltype(rows)::value;
    for (int r = 0; r < R; ++r)
      luminanceRow(map.cell(0, i + r), w, rgb.data() + 3 * static_cast<std::size_t>(i + r) * w,
                   cdf.data() + static_cast<std::size_t>(i + r) * stride);
    prefixRows<R>(cdf.data() + static_cast<std::size_t>(i) * stride, stride, w);
    i += R;
  };
  while (i + kRows <= h) block(std::integral_constant<int, kRows>{});
  while (i < h) block(std::integral_constant<int, 1>{});
  const std::size_t wp = static_cast<std::size_t>(w) + 1;
  if (stride > wp)
    for (std::size_t r = 0; r < static_cast<std::size_t>(h); ++r)
      std::fill(cdf.begin() + r * stride + wp, cdf.begin() + (r + 1) * stride,
                std::numeric_limits<double>::infinity());
}

// Columns per block of the two-level column search.
constexpr int kColumnBlock = 16;


// #{i < n : wA a[i] + wB b[i] <= t} for n a multiple of 8, two at a time in two chains (a
// compare gives -1 per lane). A lane of +inf padding times a zero weight is NaN, which
// compares false like +inf itself. (Dividing through by one weight saves a multiply per value
// but puts a division on the latency chain: slower.)
inline int countBlendAtMost(const double* a, const double* b, int n, double wA, double wB,
                            double t) {
  const Double2 va = {wA, wA}, vb = {wB, wB}, vt = {t, t};
  Mask2 acc0 = {0, 0}, acc1 = {0, 0};
  for (int i = 0; i < n; i += 8) {
    acc0 -= (load2(a + i) * va + load2(b + i) * vb) <= vt;
    acc1 -= (load2(a + i + 2) * va + load2(b + i + 2) * vb) <= vt;
    acc0 -= (load2(a + i + 4) * va + load2(b + i + 4) * vb) <= vt;
    acc1 -= (load2(a + i + 6) * va + load2(b + i + 6) * vb) <= vt;
  }
  const Mask2 acc = acc0 + acc1;
  return static_cast<int>(acc[0] + acc[1]);
}

// Ring boundaries in s = 1 - cos theta, theta_i = i pi / 2H: s_i = 2 sin^2(theta_i / 2)
// (no cancellation near the pole); s_H = 1 exactly.
void ringBoundaries(int h, std::vector<double>& s) {
  s.resize(static_cast<std::size_t>(h) + 1);
  for (int i = 0; i < h; ++i) {
    const double half = std::sin(0.25 * kPi * i / h);
    s[i] = 2.0 * half * half;
  }
  s[h] = 1.0;
}

// Largest j in [lo, hi] with c(j) <= t for a non-decreasing c with c(lo) <= t; branch-free
// halving (conditional moves), so the search costs no mispredictions.
template <class C>
inline int lastAtMost(const C& c, int lo, int hi, double t) {
  int base = lo, len = hi - lo + 1;
  while (len > 1) {
    const int half = len >> 1;
    base = c(base + half) <= t ? base + half : base;
    len -= half;
  }
  return base;
}

// Index j in [0, n) of the interval cdf[j] <= t < cdf[j+1] of a non-decreasing array with
// cdf[0] = 0 < cdf[n]; for t >= cdf[n] (rounding, u = 1) the last interval of positive width.
inline int findInterval(const double* cdf, int n, double t) {
  int j = lastAtMost([cdf](int k) { return cdf[k]; }, 0, n - 1, t);
  if (!(cdf[j + 1] > cdf[j]))  // only when t >= cdf[n] and the last intervals are empty
    j = static_cast<int>(std::lower_bound(cdf + 1, cdf + n + 1, cdf[n]) - (cdf + 1));
  return std::clamp(j, 0, n - 1);
}

// Block starts of each row's CDF (cdf rows stride apart, whole blocks of kColumnBlock columns,
// +inf past W): coarse[i nCoarse + b] = cdf[i stride + b kColumnBlock], +inf padding.
void buildBlockStarts(const std::vector<double>& cdf, std::size_t stride, int w, int h,
                      int nCoarse, std::vector<double>& coarse) {
  const int blocks = (w + kColumnBlock - 1) / kColumnBlock;
  coarse.assign(static_cast<std::size_t>(h) * nCoarse, std::numeric_limits<double>::infinity());
  for (int i = 0; i < h; ++i)
    for (int b = 0; b < blocks; ++b)
      coarse[static_cast<std::size_t>(i) * nCoarse + b] =
          cdf[i * stride + static_cast<std::size_t>(b) * kColumnBlock];
}

// Guide table of a CDF cdf[0..n] with cdf[n] > 0: guide[b] = the interval holding
// t_b = (b / K) cdf[n], b = 0..K, built by one merge pass, so that a query t = u cdf[n] only
// searches [guide[floor(u K)], guide[floor(u K) + 1]] (usually one or two intervals).
void buildGuide(const double* cdf, int n, int k, std::vector<int>& guide) {
  guide.resize(static_cast<std::size_t>(k) + 1);
  int j = 0;
  for (int b = 0; b <= k; ++b) {
    const double t = (static_cast<double>(b) / k) * cdf[n];
    while (j + 1 < n && cdf[j + 1] <= t) ++j;
    guide[b] = j;
  }
}

// findInterval through a guide table; any rounding at a bucket edge falls back to the full search.
inline int guidedInterval(const double* cdf, int n, const std::vector<int>& guide, double u,
                          double t) {
  const int k = static_cast<int>(guide.size()) - 1;
  const int b = std::clamp(static_cast<int>(u * k), 0, k - 1);
  const int j = lastAtMost([cdf](int i) { return cdf[i]; }, guide[b], guide[b + 1], t);
  return (cdf[j] <= t && t < cdf[j + 1]) ? j : findInterval(cdf, n, t);
}

// Index k of the interval knots[k] <= x < knots[k+1] of increasing knots, clamped into range.
int knotInterval(const std::vector<double>& knots, double x) {
  const int k = static_cast<int>(std::upper_bound(knots.begin(), knots.end(), x) - knots.begin());
  return std::clamp(k - 1, 0, static_cast<int>(knots.size()) - 2);
}

// s = 1 - cos theta and phi in [0, 2pi) of a direction (z < 0 is clamped to the horizon);
// s = rho^2 / (1 + z) near the pole avoids cancellation.
struct SPhi {
  double s = 0.0;
  double phi = 0.0;
};
SPhi toSPhi(const glm::dvec3& w) {
  const double len2 = w.x * w.x + w.y * w.y + w.z * w.z;
  const double len = std::sqrt(len2);
  const double z = std::clamp(w.z / len, 0.0, 1.0);
  const double s = z > 0.5 ? (w.x * w.x + w.y * w.y) / len2 / (1.0 + z) : 1.0 - z;
  double phi = std::atan2(w.y, w.x);
  if (phi < 0.0) phi += kTwoPi;
  if (phi >= kTwoPi) phi = 0.0;
  return {std::clamp(s, 0.0, 1.0), phi};
}

// Columns from which the direction's azimuth comes from a per-column table: phi = 2pi j / W
// + d with d = 2pi v / W <= 0.05 (sin and cos of d by short series, rotateSmall).
constexpr int kMinTableWidth = 128;

// sin, cos of the start of every column, 2pi j / W (empty below kMinTableWidth columns).
void buildColumnTrig(int w, std::vector<SinCos>& trig) {
  if (w < kMinTableWidth) {
    trig.clear();
    return;
  }
  if (trig.size() == static_cast<std::size_t>(w)) return;
  trig.resize(static_cast<std::size_t>(w));
  for (int j = 0; j < w; ++j) trig[j] = sinCosTurns(static_cast<double>(j) / w);
}

// Direction of (s, phi = 2pi (j + v) / W): cos theta = 1 - s, sin theta = sqrt(s (2 - s)).
inline double sinThetaOfS(double s) { return std::sqrt(std::max(0.0, s * (2.0 - s))); }
inline glm::dvec3 fromSinThetaColumn(double sinTheta, double s, int j, double v, int w,
                                     double step, const std::vector<SinCos>& trig) {
  const SinCos sc = trig.empty() ? sinCosTurns((j + v) / w) : rotateSmall(trig[j], v * step);
  return {sinTheta * sc.cos, sinTheta * sc.sin, 1.0 - s};
}
inline glm::dvec3 fromSColumn(double s, int j, double v, int w, double step,
                              const std::vector<SinCos>& trig) {
  const double sinTheta = sinThetaOfS(s);
  const SinCos sc = trig.empty() ? sinCosTurns((j + v) / w) : rotateSmall(trig[j], v * step);
  return {sinTheta * sc.cos, sinTheta * sc.sin, 1.0 - s};
}

// Square -> concentric disc as (r^2, alpha / 2pi) (mapping.cpp's squareToConcentricDisc up to
// rounding), without unpredictable branches: the diagonals p = a + b, q = a - b of
// (a, b) = 2u - 1 name the triangle, r is the dominant coordinate and the other divided by it is
// linear in alpha: u_phi = base + sign ratio / 8, the base of the lower half of the right
// triangle being 1 so that u_phi lands in [0, 1] without a wrap.
struct DiscTurns {
  double r2 = 0.0;
  double turns = 0.0;
};
inline DiscTurns squareToDiscTurns(const glm::dvec2& u) {
  // Triangle index: 0 right, 1 top, 2 bottom, 3 left; + 4 for the right one below the x axis
  static constexpr double kBase[8] = {0.0, 0.25, 0.75, 0.5, 1.0, 0.25, 0.75, 0.5};
  static constexpr double kSign[4] = {0.125, -0.125, -0.125, 0.125};
  const double a = 2.0 * u.x - 1.0;
  const double b = 2.0 * u.y - 1.0;
  const double r = std::max(std::abs(a), std::abs(b));
  const int t = 2 * static_cast<int>(a + b < 0.0) + static_cast<int>(a - b < 0.0);
  const int lower = 4 * (static_cast<int>(t == 0) & static_cast<int>(b < 0.0));
  const double ab[2] = {a, b};
  const int horizontal = 1 - ((t ^ (t >> 1)) & 1);  // t is 0 or 3
  const double den = ab[1 - horizontal];  // |den| = r
  double ratio = 0.0;
  if (r > 0.0) ratio = ab[horizontal] / den;  // not taken only at the centre
  return {r * r, kBase[t + lower] + kSign[t] * ratio};
}

int columnOf(double phi, int w) {
  return std::clamp(static_cast<int>(phi * kInvTwoPi * w), 0, w - 1);
}

}  // namespace

// ============================================================================================
// StandardWarp
// ============================================================================================

StandardWarp::StandardWarp(const PolarMap& map) { rebuild(map); }

inline double StandardWarp::lumAt(std::size_t cell) const {
  return cellLuminance(rgb_.data() + 3 * cell);
}

void StandardWarp::rebuild(const PolarMap& map) {
  total_ = 0.0;
  lastRow_ = 0;
  width_ = map.width;
  height_ = map.height;
  if (width_ <= 0 || height_ <= 0 || map.rgb.size() < 3 * map.cellCount()) {
    width_ = height_ = 0;
    return;
  }
  stride_ = static_cast<std::size_t>(width_) + 1;
  buildRowCdfs(map, stride_, cellCdf_, rgb_);
  columnStep_ = kTwoPi / width_;
  buildColumnTrig(width_, columnTrig_);
  if (ringS_.size() != static_cast<std::size_t>(height_) + 1) ringBoundaries(height_, ringS_);
  // Compute marginal over rows: m_i = (sum_j Y_ij) * (2pi/W)(s_{i+1} - s_i)
  const double dPhi = kTwoPi / width_;
  const std::size_t stride = stride_;
  rowCdf_.resize(static_cast<std::size_t>(height_) + 1);
  rowCdf_[0] = 0.0;
  double acc = 0.0;
  for (int i = 0; i < height_; ++i) {
    const double mass = cellCdf_[i * stride + width_] * dPhi * (ringS_[i + 1] - ringS_[i]);
    if (mass > 0.0) lastRow_ = i;
    acc += mass;
    rowCdf_[i + 1] = acc;
  }
  total_ = (acc > 0.0 && acc <= kMaxFinite) ? acc : 0.0;
  if (total_ > 0.0) buildGuide(rowCdf_.data(), height_, 2 * height_, guide_);
}

WarpSample StandardWarp::sample(const glm::dvec2& u) const { return sampleImpl(u, nullptr); }

WarpSample StandardWarp::sample(const glm::dvec2& u, glm::dvec3& radiance) const {
  Cell at;
  const WarpSample ws = sampleImpl(u, &at);
  radiance = width_ > 0 ? cellRgb(at.j, at.i) : glm::dvec3(0.0);
  return ws;
}

WarpSample StandardWarp::sampleImpl(const glm::dvec2& u, Cell* where) const {
  if (!valid()) {
    const glm::dvec3 w = squareToUniformHemisphere(u);
    if (where && width_ > 0) *where = directionToPolarCell(w, width_, height_);
    return {w, kUniformPdf};
  }
  return columnStep(u.x, rowStep(u), where);
}

// The marginal step: row i, s within it, and sin theta of s (the direction needs it).
inline StandardWarp::RowStep StandardWarp::rowStep(const glm::dvec2& u) const {
  // Pick the row from the marginal: R_i <= u.y total < R_{i+1}
  const double ty = u.y * total_;
  int i = guidedInterval(rowCdf_.data(), height_, guide_, u.y, ty);
  if (i > lastRow_) i = lastRow_;
  const double rowMass = rowCdf_[i + 1] - rowCdf_[i];
  const double v = std::clamp((ty - rowCdf_[i]) / rowMass, 0.0, 1.0);
  // Theta within the row is uniform in s = 1 - cos theta
  const double s = ringS_[i] + v * (ringS_[i + 1] - ringS_[i]);
  return {i, s, sinThetaOfS(s)};
}

// The conditional step: the column within row m.i, the direction and the pdf.
inline WarpSample StandardWarp::columnStep(double ux, const RowStep& m, Cell* where) const {
  const ColumnPick c = columnPick(ux, m);
  if (where) *where = {c.j, m.i};
  return finish(m, c);
}

// The conditional step's search: column j within row m.i and the position vx within it.
inline StandardWarp::ColumnPick StandardWarp::columnPick(double ux, const RowStep& m) const {
  // Pick the column from the row's conditional: C_j <= u.x C_W < C_{j+1}
  const int i = m.i;
  const double* cdf = cellCdf_.data() + static_cast<std::size_t>(i) * stride_;
  const double tx = ux * cdf[width_];
  const int j = findInterval(cdf, width_, tx);
  const double cellMass = cdf[j + 1] - cdf[j];
  const double vx = cellMass > 0.0 ? std::clamp((tx - cdf[j]) / cellMass, 0.0, 1.0) : 0.5;
  return {j, vx};
}

// The direction of (row step, column pick) and its pdf per sr: the cell's probability
// Y dOmega / total spread uniformly over dOmega.
inline WarpSample StandardWarp::finish(const RowStep& m, const ColumnPick& c) const {
  return {fromSinThetaColumn(m.sinTheta, m.s, c.j, c.vx, width_, columnStep_, columnTrig_),
          lumAt(static_cast<std::size_t>(m.i) * width_ + c.j) / total_};
}

void StandardWarp::sampleBatch(std::span<const glm::dvec2> u, std::span<WarpSample> out,
                               std::span<glm::dvec3> radiance) const {
  const std::size_t n = std::min(u.size(), out.size());
  const bool withRadiance = radiance.size() >= n;
  if (!valid()) {
    for (std::size_t i = 0; i < n; ++i)
      out[i] = withRadiance ? sample(u[i], radiance[i]) : sampleImpl(u[i], nullptr);
    return;
  }
  // Blocks of kBlock samples in three passes, the marginal steps, the column searches, then
  // the directions, pdfs and radiances: each pass's samples are independent, so their
  // divisions, square roots and loads overlap. The same operations as sample().
  constexpr int kBlock = 16;
  RowStep m[kBlock];
  ColumnPick c[kBlock];
  for (std::size_t i0 = 0; i0 < n; i0 += kBlock) {
    const int nb = static_cast<int>(std::min<std::size_t>(kBlock, n - i0));
    for (int b = 0; b < nb; ++b) m[b] = rowStep(u[i0 + b]);
    for (int b = 0; b < nb; ++b) c[b] = columnPick(u[i0 + b].x, m[b]);
    for (int b = 0; b < nb; ++b) out[i0 + b] = finish(m[b], c[b]);
    if (withRadiance)
      for (int b = 0; b < nb; ++b) radiance[i0 + b] = cellRgb(c[b].j, m[b].i);
  }
}

double StandardWarp::pdf(const glm::dvec3& w) const {
  if (!valid()) return kUniformPdf;
  const SPhi sp = toSPhi(w);
  const int i = knotInterval(ringS_, sp.s);
  return lumAt(static_cast<std::size_t>(i) * width_ + columnOf(sp.phi, width_)) / total_;
}

glm::dvec2 StandardWarp::invert(const glm::dvec3& w) const {
  if (!valid()) return uniformHemisphereToSquare(w);
  const SPhi sp = toSPhi(w);
  const int i = knotInterval(ringS_, sp.s);
  // u.y = (R_i + v m_i) / total with v the position of s within the row
  const double v = std::clamp((sp.s - ringS_[i]) / (ringS_[i + 1] - ringS_[i]), 0.0, 1.0);
  const double uy = (rowCdf_[i] + v * (rowCdf_[i + 1] - rowCdf_[i])) / total_;
  // u.x = (C_j + vx Y_ij) / C_W within the row's conditional
  const double* cdf = cellCdf_.data() + static_cast<std::size_t>(i) * stride_;
  const double x = sp.phi * kInvTwoPi * width_;
  const int j = std::clamp(static_cast<int>(x), 0, width_ - 1);
  const double vx = std::clamp(x - j, 0.0, 1.0);
  const double ux =
      cdf[width_] > 0.0 ? (cdf[j] + vx * (cdf[j + 1] - cdf[j])) / cdf[width_] : sp.phi * kInvTwoPi;
  return {std::clamp(ux, 0.0, 1.0), std::clamp(uy, 0.0, 1.0)};
}

glm::dvec3 StandardWarp::radiance(const glm::dvec3& w) const {
  if (width_ <= 0) return glm::dvec3(0.0);
  const SPhi sp = toSPhi(w);
  const int i = knotInterval(ringS_, sp.s);
  return cellRgb(columnOf(sp.phi, width_), i);
}

inline glm::dvec3 StandardWarp::cellRgb(int j, int i) const {
  LS_DCHECK(j >= 0 && j < width_ && i >= 0 && i < height_);
  const float* c = rgb_.data() + 3 * (static_cast<std::size_t>(i) * width_ + j);
  return sanitizedRadiance(c);  // the copy is the map's as it was
}

// ============================================================================================
// HavranWarp
// ============================================================================================

HavranWarp::HavranWarp(const PolarMap& map) { rebuild(map); }

inline double HavranWarp::lumAt(std::size_t cell) const {
  return cellLuminance(rgb_.data() + 3 * cell);
}

void HavranWarp::rebuild(const PolarMap& map) {
  total_ = 0.0;
  lastSegment_ = 0;
  width_ = map.width;
  height_ = map.height;
  if (width_ <= 0 || height_ <= 0 || map.rgb.size() < 3 * map.cellCount()) {
    width_ = height_ = 0;
    return;
  }
  // Row CDFs on a grid of whole column blocks (+inf past W), and each row's block starts
  const int blocks = (width_ + kColumnBlock - 1) / kColumnBlock;
  stride_ = static_cast<std::size_t>(blocks) * kColumnBlock + 1;
  nCoarse_ = (blocks + 7) / 8 * 8;
  buildRowCdfs(map, stride_, rowCdf_, rgb_);
  buildColumnTrig(width_, columnTrig_);
  buildBlockStarts(rowCdf_, stride_, width_, height_, nCoarse_, coarse_);
  // Knots in s: t_0 = 0, t_{i+1} = ring centre (b_i + b_{i+1}) / 2, t_{H+1} = 1
  const std::size_t nKnots = static_cast<std::size_t>(height_) + 2;
  if (knotS_.size() != nKnots) {
    std::vector<double>& b = marginal_;  // ring boundaries, scratch until the marginal is built
    ringBoundaries(height_, b);
    knotS_.resize(nKnots);
    knotS_[0] = 0.0;
    for (int i = 0; i < height_; ++i) knotS_[i + 1] = 0.5 * (b[i] + b[i + 1]);
    knotS_[nKnots - 1] = 1.0;
    invSpan_.resize(nKnots - 1);
    for (std::size_t k = 0; k + 1 < nKnots; ++k) invSpan_[k] = 1.0 / (knotS_[k + 1] - knotS_[k]);
  }
  columnStep_ = kTwoPi / width_;
  // Knot masses M_k = (2pi/W) sum_j Y_{row(k), j}
  const double dPhi = kTwoPi / width_;
  knotMass_.resize(nKnots);
  for (int k = 0; k < static_cast<int>(nKnots); ++k)
    knotMass_[k] = dPhi * rowCdf_[knotRow(k) * stride_ + width_];
  // Marginal CDF over s: P_{k+1} = P_k + (t_{k+1} - t_k)(M_k + M_{k+1}) / 2 (trapezoid, exact)
  marginal_.resize(nKnots);
  marginal_[0] = 0.0;
  double acc = 0.0;
  for (int k = 0; k + 1 < static_cast<int>(nKnots); ++k) {
    const double mass = 0.5 * (knotS_[k + 1] - knotS_[k]) * (knotMass_[k] + knotMass_[k + 1]);
    if (mass > 0.0) lastSegment_ = k;
    acc += mass;
    marginal_[k + 1] = acc;
  }
  total_ = (acc > 0.0 && acc <= kMaxFinite) ? acc : 0.0;
  invTotal_ = total_ > 0.0 ? 1.0 / total_ : 0.0;
  if (total_ > 0.0) buildGuide(marginal_.data(), height_ + 1, 4 * (height_ + 1), guide_);
}

WarpSample HavranWarp::sample(const glm::dvec2& u) const { return sampleImpl(u, nullptr); }

WarpSample HavranWarp::sample(const glm::dvec2& u, glm::dvec3& radiance) const {
  Located at;
  const WarpSample ws = sampleImpl(u, &at);
  radiance = width_ > 0 ? blendRgb(at) : glm::dvec3(0.0);
  return ws;
}

WarpSample HavranWarp::sampleImpl(const glm::dvec2& u, Located* where) const {
  if (!valid()) {
    // Square -> concentric disc -> hemisphere, uniform
    const DiscPolar d = squareToConcentricDisc(u);
    if (where && width_ > 0) {
      double s, phi;
      *where = locate(discToHemisphere(d), &s, &phi);
    }
    return {discToHemisphere(d), kUniformPdf};
  }
  return conditionalStep(marginalStep(u), where);
}

inline HavranWarp::Marginal HavranWarp::marginalStep(const glm::dvec2& u) const {
  // Square -> concentric disc: u_s = r^2, u_phi = alpha / 2pi
  const DiscTurns d = squareToDiscTurns(u);
  // Marginal over s: segment k with P_k <= u_s total < P_{k+1}
  const double t = d.r2 * total_;
  int k = guidedInterval(marginal_.data(), height_ + 1, guide_, d.r2, t);
  if (k > lastSegment_) k = lastSegment_;
  const double mA = knotMass_[k], mB = knotMass_[k + 1];
  // Invert the quadratic CDF within the segment: dt (A x + (B - A) x^2 / 2) = t - P_k,
  // x = 2q / (A + sqrt(A^2 + 2 (B - A) q)) with q = (t - P_k) / dt (stable for A = B, A = 0)
  const double q = std::max(0.0, t - marginal_[k]) * invSpan_[k];
  const double den = mA + std::sqrt(std::max(0.0, mA * mA + 2.0 * (mB - mA) * q));
  const double x = den > 0.0 ? std::clamp(2.0 * q / den, 0.0, 1.0) : 0.0;
  const double s = std::min(1.0, knotS_[k] + x * (knotS_[k + 1] - knotS_[k]));
  return {k, x, s, d.turns};
}

inline WarpSample HavranWarp::conditionalStep(const Marginal& m, Located* where) const {
  // Conditional over phi at s: C(j) = (1 - x) G_a(j) + x G_b(j), the blend of the two rings'
  // unnormalised CDFs; column j is the largest with C(j) <= u_phi C(W).
  const int k = m.k;
  const double x = m.x;
  const std::size_t rowA = static_cast<std::size_t>(knotRow(k));
  const std::size_t rowB = static_cast<std::size_t>(knotRow(k + 1));
  const double* gA = rowCdf_.data() + rowA * stride_;
  const double* gB = rowCdf_.data() + rowB * stride_;
  const double massA = gA[width_], massB = gB[width_];
  double wA = 1.0 - x, wB = x;
  if (wA * massA + wB * massB <= 0.0) {  // only at a zero-mass end of the segment
    wA = massA > 0.0 ? 1.0 : 0.0;
    wB = 1.0 - wA;
  }
  const double total = wA * massA + wB * massB;
  const double tp = m.uPhi * total;
  // Two-level count (C is non-decreasing, C(0) = 0 <= tp): the 16-column block from the block
  // starts, then the column within the block; +inf padding is never counted.
  const std::size_t nCoarse = static_cast<std::size_t>(nCoarse_);
  const int block = countBlendAtMost(coarse_.data() + rowA * nCoarse,
                                     coarse_.data() + rowB * nCoarse, nCoarse_, wA, wB, tp) - 1;
  const std::size_t first = static_cast<std::size_t>(block) * kColumnBlock;
  const int inner = countBlendAtMost(gA + first, gB + first, kColumnBlock, wA, wB, tp) - 1;
  int lo = std::min(block * kColumnBlock + inner, width_ - 1);
  double c0 = wA * gA[lo] + wB * gB[lo];
  double c1 = wA * gA[lo + 1] + wB * gB[lo + 1];
  if (c1 <= c0) {  // tp >= C(W) by rounding: the last column of positive width
    while (lo > 0 && c1 <= c0) {
      --lo;
      c1 = c0;
      c0 = wA * gA[lo] + wB * gB[lo];
    }
  }
  const int j = lo;
  const double v = c1 > c0 ? std::clamp((tp - c0) / (c1 - c0), 0.0, 1.0) : 0.5;
  // pdf per sr (ds dphi = dOmega): f(s, phi) / total with f the blend of the column's cells
  const std::size_t w = static_cast<std::size_t>(width_);
  const double f = (1.0 - x) * lumAt(rowA * w + j) + x * lumAt(rowB * w + j);
  if (where) *where = {k, x, j};
  return {fromSColumn(m.s, j, v, width_, columnStep_, columnTrig_), f * invTotal_};
}

void HavranWarp::sampleBatch(std::span<const glm::dvec2> u, std::span<WarpSample> out,
                             std::span<glm::dvec3> radiance) const {
  const std::size_t n = std::min(u.size(), out.size());
  const bool withRadiance = radiance.size() >= n;
  if (!valid()) {
    for (std::size_t i = 0; i < n; ++i)
      out[i] = withRadiance ? sample(u[i], radiance[i]) : sampleImpl(u[i], nullptr);
    return;
  }
  // Blocks of kBlock samples: the marginal steps (square roots and divisions of independent
  // samples back to back), then the conditional steps.
  constexpr int kBlock = 16;
  Marginal m[kBlock];
  for (std::size_t i0 = 0; i0 < n; i0 += kBlock) {
    const int nb = static_cast<int>(std::min<std::size_t>(kBlock, n - i0));
    for (int b = 0; b < nb; ++b) m[b] = marginalStep(u[i0 + b]);
    for (int b = 0; b < nb; ++b) {
      Located at;
      out[i0 + b] = conditionalStep(m[b], withRadiance ? &at : nullptr);
      if (withRadiance) radiance[i0 + b] = blendRgb(at);
    }
  }
}

HavranWarp::Located HavranWarp::locate(const glm::dvec3& w, double* s, double* phi) const {
  const SPhi sp = toSPhi(w);
  *s = sp.s;
  *phi = sp.phi;
  const int k = knotInterval(knotS_, sp.s);
  const double a = std::clamp((sp.s - knotS_[k]) / (knotS_[k + 1] - knotS_[k]), 0.0, 1.0);
  return {k, a, columnOf(sp.phi, width_)};
}

double HavranWarp::pdf(const glm::dvec3& w) const {
  if (!valid()) return kUniformPdf;
  double s, phi;
  const Located at = locate(w, &s, &phi);
  const double f = (1.0 - at.a) * lumAt(knotRow(at.k) * static_cast<std::size_t>(width_) + at.j) +
                   at.a * lumAt(knotRow(at.k + 1) * static_cast<std::size_t>(width_) + at.j);
  return f * invTotal_;
}

glm::dvec2 HavranWarp::invert(const glm::dvec3& w) const {
  if (!valid()) return uniformHemisphereToSquare(w);
  double s, phi;
  const Located at = locate(w, &s, &phi);
  // u_s = P(s) / total, P(s) = P_k + dt (A a + (B - A) a^2 / 2)
  const double mA = knotMass_[at.k], mB = knotMass_[at.k + 1];
  const double dt = knotS_[at.k + 1] - knotS_[at.k];
  const double p = marginal_[at.k] + dt * at.a * (mA + 0.5 * (mB - mA) * at.a);
  const double us = std::clamp(p / total_, 0.0, 1.0);
  // u_phi = C_s(phi) / C_s(W), C_s the blended conditional, linear within the column
  const double* gA = ringCdf(at.k);
  const double* gB = ringCdf(at.k + 1);
  const double wA = 1.0 - at.a, wB = at.a;
  const double m = wA * gA[width_] + wB * gB[width_];
  const double x = phi * kInvTwoPi * width_;
  const double v = std::clamp(x - at.j, 0.0, 1.0);
  const double c0 = wA * gA[at.j] + wB * gB[at.j];
  const double c1 = wA * gA[at.j + 1] + wB * gB[at.j + 1];
  const double uPhi = m > 0.0 ? std::clamp((c0 + v * (c1 - c0)) / m, 0.0, 1.0) : phi * kInvTwoPi;
  // Disc (r = sqrt(u_s), alpha = 2pi u_phi) -> square
  return concentricDiscToSquare({std::sqrt(us), kTwoPi * uPhi});
}

glm::dvec3 HavranWarp::radiance(const glm::dvec3& w) const {
  if (width_ <= 0) return glm::dvec3(0.0);
  double s, phi;
  return blendRgb(locate(w, &s, &phi));
}

glm::dvec3 HavranWarp::blendRgb(const Located& at) const {
  LS_DCHECK(at.j >= 0 && at.j < width_ && at.k >= 0 && at.k <= height_);
  const std::size_t w = static_cast<std::size_t>(width_);
  const float* a = rgb_.data() + 3 * (static_cast<std::size_t>(knotRow(at.k)) * w + at.j);
  const float* b = rgb_.data() + 3 * (static_cast<std::size_t>(knotRow(at.k + 1)) * w + at.j);
  const double wA = 1.0 - at.a, wB = at.a;
  // The copy is the map's as it was: channels sanitised on read
  const glm::dvec3 ca = sanitizedRadiance(a), cb = sanitizedRadiance(b);
  return {wA * ca.x + wB * cb.x, wA * ca.y + wB * cb.y, wA * ca.z + wB * cb.z};
}

// ============================================================================================
// Method names
// ============================================================================================

NameTable<Method> methodNames() {
  static constexpr NamedValue<Method> kNames[] = {
      {"havran", Method::Havran}, {"standard", Method::Standard}, {"median-cut", Method::MedianCut}};
  return kNames;
}

std::string_view methodName(Method m) { return nameOf(methodNames(), m); }

std::optional<Method> parseMethod(std::string_view name) { return valueNamed(methodNames(), name); }

}  // namespace ls
