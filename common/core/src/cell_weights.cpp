#include "ls/core/cell_weights.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <cmath>
#include <limits>
#include <numbers>


namespace ls {
namespace {

constexpr double kPi = std::numbers::pi;
// Blocks of at most this many fine cells compare each cell with their candidates.
constexpr int kLeafCells = 16;

glm::dvec3 polarDirection(double theta, double phi) {
  const double s = std::sin(theta);
  return {s * std::cos(phi), s * std::sin(phi), std::cos(theta)};
}

// Radiance that is negative or not finite counts as 0 (NaN fails the comparison).
double cleanRadiance(float v) {
  return (v > 0.0f && v <= std::numeric_limits<float>::max()) ? static_cast<double>(v) : 0.0;
}

// Four floats (or lanes of a mask) a vector: GCC/Clang vector extensions, SSE2 on x86-64.
using F4 = float __attribute__((vector_size(16)));
using I4 = std::int32_t __attribute__((vector_size(16)));

F4 splat(float v) { return F4{v, v, v, v}; }
F4 load4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
void store4(float* p, F4 v) { std::memcpy(p, &v, sizeof v); }
F4 select(I4 mask, F4 a, F4 b) {
  return std::bit_cast<F4>((std::bit_cast<I4>(a) & mask) | (std::bit_cast<I4>(b) & ~mask));
}

// A light's extent from its cell's power and moment (cell_weights.h): P = Sum Y omega (luminance
// is linear in the power), |M| the resultant, alpha = 2 sqrt(1 - |M| / P) with 1 - |M| / P =
// (P^2 - |M|^2) / (P (P + |M|)) from the squared length, clamped to [0, 1]; 0 without power.
float cellExtent(const glm::dvec3& power, const glm::dvec3& moment) {
  const double p = luminance(power.x, power.y, power.z);
  if (!(p > 0.0) || !std::isfinite(p)) return 0.0f;
  const double m2 = moment.x * moment.x + moment.y * moment.y + moment.z * moment.z;
  if (!std::isfinite(m2)) return 0.0f;
  const double spread = std::clamp((p * p - m2) / (p * (p + std::sqrt(m2))), 0.0, 1.0);
  return static_cast<float>(2.0 * std::sqrt(spread));
}

}  // namespace

NameTable<CellDirection> cellDirectionNames() {
  static constexpr NamedValue<CellDirection> kNames[] = {{"centroid", CellDirection::Centroid},
                                                         {"sampled", CellDirection::Sampled}};
  return kNames;
}

std::string_view cellDirectionName(CellDirection d) {
  return nameOf(cellDirectionNames(), d, "centroid");
}

std::optional<CellDirection> parseCellDirection(std::string_view name) {
  return valueNamed(cellDirectionNames(), name);
}

std::string_view cellSearchName(CellSearch s) {
  switch (s) {
    case CellSearch::Triangle: return "triangle";
    case CellSearch::Brute: return "brute";
    case CellSearch::Bisector: break;
  }
  return "bisector";
}

std::optional<CellSearch> parseCellSearch(std::string_view name) {
  if (name == "bisector") return CellSearch::Bisector;
  if (name == "triangle") return CellSearch::Triangle;
  if (name == "brute") return CellSearch::Brute;
  return std::nullopt;
}

CellWeighter::CellWeighter(int width, int height, const CellWeightOptions& options)
    : options_(options) {
  options_.subdivision = std::clamp(options_.subdivision, 1, 8);
  if (width < 1 || height < 1) return;
  width_ = width;
  height_ = height;
  const int s = options_.subdivision;
  fw_ = width * s;
  fh_ = height * s;
  const double dt = 0.5 * kPi / fh_;
  const double dp = 2.0 * kPi / fw_;
  // Per fine row: one cell's solid angle and the (sin2, sin2, cos sin) integrals of w dw; per
  // fine column: the integrals of cos phi and sin phi (only the per-cell tables below keep them).
  std::vector<double> rowOmega(static_cast<std::size_t>(fh_));
  std::vector<glm::dvec3> rowMoment(static_cast<std::size_t>(fh_));
  for (int i = 0; i < fh_; ++i) {
    const double a = i * dt, b = (i + 1) * dt;
    const auto k = static_cast<std::size_t>(i);
    rowOmega[k] = dp * (std::cos(a) - std::cos(b));
    const double sin2 = 0.5 * (b - a) - 0.25 * (std::sin(2.0 * b) - std::sin(2.0 * a));
    const double cosSin = 0.25 * (std::cos(2.0 * a) - std::cos(2.0 * b));
    rowMoment[k] = glm::dvec3(sin2, sin2, cosSin * dp);
  }
  std::vector<double> colCos(static_cast<std::size_t>(fw_)), colSin(static_cast<std::size_t>(fw_));
  for (int j = 0; j < fw_; ++j) {
    const double p = j * dp, q = (j + 1) * dp;
    colCos[static_cast<std::size_t>(j)] = std::sin(q) - std::sin(p);
    colSin[static_cast<std::size_t>(j)] = std::cos(p) - std::cos(q);
  }
  const std::size_t cells = static_cast<std::size_t>(fw_) * static_cast<std::size_t>(fh_);
  order_.reserve(cells);
  build(0, fh_, 0, fw_, 0);
  cx_.resize(cells);
  cy_.resize(cells);
  cz_.resize(cells);
  // The leaves' vector loops read a whole leaf's worth past the last cell.
  fx_.assign(cells + kLeafCells, 0.0f);
  fy_.assign(cells + kLeafCells, 0.0f);
  fz_.assign(cells + kLeafCells, 0.0f);
  source_.resize(cells);
  omega_.resize(cells);
  analyticMoment_.resize(cells);
  for (std::size_t p = 0; p < cells; ++p) {
    const std::uint32_t c = order_[p];
    const int i = static_cast<int>(c / static_cast<std::uint32_t>(fw_));
    const int j = static_cast<int>(c % static_cast<std::uint32_t>(fw_));
    const glm::dvec3 d = polarDirection((i + 0.5) * dt, (j + 0.5) * dp);
    cx_[p] = d.x;
    cy_[p] = d.y;
    cz_[p] = d.z;
    fx_[p] = static_cast<float>(d.x);
    fy_[p] = static_cast<float>(d.y);
    fz_[p] = static_cast<float>(d.z);
    const auto ri = static_cast<std::size_t>(i), cj = static_cast<std::size_t>(j);
    source_[p] = static_cast<std::uint32_t>(
        3 * (static_cast<std::size_t>(i / s) * static_cast<std::size_t>(width) +
             static_cast<std::size_t>(j / s)));
    omega_[p] = rowOmega[ri];
    const glm::dvec3 rm = rowMoment[ri];
    analyticMoment_[p] = glm::dvec3(rm.x * colCos[cj], rm.y * colSin[cj], rm.z);
  }
  cellPower_.assign(cells, glm::dvec3(0.0));
  cellMoment_.assign(cells, glm::dvec3(0.0));
  nodePower_.assign(nodes_.size(), glm::dvec3(0.0));
  nodeMoment_.assign(nodes_.size(), glm::dvec3(0.0));
  cellLabel_.assign(cells, 0u);
  labels_.assign(cells, 0u);
}

int CellWeighter::build(int i0, int i1, int j0, int j1, std::size_t depth) {
  const double dt = 0.5 * kPi / fh_;
  const double dp = 2.0 * kPi / fw_;
  depth_ = std::max(depth_, depth);
  const int index = static_cast<int>(nodes_.size());
  Node node{i0, i1, j0, j1, 0, 0, glm::dvec3(0.0), kPi, -1.0, 0.0, 0.0};
  const double ta = i0 * dt, tb = i1 * dt, pa = j0 * dp, pb = j1 * dp;
  node.centre = polarDirection(0.5 * (ta + tb), 0.5 * (pa + pb));
  // Any point (theta, phi) of the block is reached from the centre along the meridian and then
  // the parallel: at most (tb - ta) / 2 + sin(theta) (pb - pa) / 2, and a parallel's arc is never
  // shorter than the great circle.
  if (pb - pa <= kPi) {
    node.rho = 0.5 * (tb - ta) + std::sin(std::min(tb, 0.5 * kPi)) * 0.5 * (pb - pa);
  }
  node.cos2Rho = std::cos(2.0 * node.rho);
  node.sin2Rho = std::sin(2.0 * node.rho);
  node.sinRho = std::sin(node.rho);
  node.begin = static_cast<std::uint32_t>(order_.size());
  nodes_.push_back(node);
  const int rows = i1 - i0, cols = j1 - j0;
  if (rows * cols <= kLeafCells) {
    for (int i = i0; i < i1; ++i)
      for (int j = j0; j < j1; ++j)
        order_.push_back(static_cast<std::uint32_t>(i) * static_cast<std::uint32_t>(fw_) +
                         static_cast<std::uint32_t>(j));
    nodes_[static_cast<std::size_t>(index)].end = static_cast<std::uint32_t>(order_.size());
    return index;
  }
  const double alongTheta = tb - ta;
  const double alongPhi = std::sin(std::min(tb, 0.5 * kPi)) * (pb - pa);
  const bool splitRows = cols < 2 || (rows >= 2 && alongTheta >= alongPhi);
  int left = 0, right = 0;
  if (splitRows) {
    const int m = i0 + rows / 2;
    left = build(i0, m, j0, j1, depth + 1);
    right = build(m, i1, j0, j1, depth + 1);
  } else {
    const int m = j0 + cols / 2;
    left = build(i0, i1, j0, m, depth + 1);
    right = build(i0, i1, m, j1, depth + 1);
  }
  Node& self = nodes_[static_cast<std::size_t>(index)];
  self.left = left;
  self.right = right;
  self.end = static_cast<std::uint32_t>(order_.size());
  return index;
}

void CellWeighter::setMap(const PolarMap& map) {
  usable_ = fw_ > 0 && map.width == width_ && map.height == height_ &&
            map.rgb.size() == 3 * map.cellCount();
  mapPower_ = glm::dvec3(0.0);
  if (!usable_) return;
  // The map's own mean directions (a source smaller than a cell keeps its position), else the
  // exact integral of w dw over each (sub-)cell. In leaf order, one leaf at a time: its cells'
  // power and moment, and the leaf's sums.
  const float* rgb = map.rgb.data();
  const float* carried = map.hasMeanDirections() ? map.meanDirection.data() : nullptr;
  for (std::size_t k = 0; k < nodes_.size(); ++k) {
    const Node& nd = nodes_[k];
    if (nd.left >= 0) continue;
    glm::dvec3 sumP(0.0), sumM(0.0);
    for (std::uint32_t c = nd.begin; c < nd.end; ++c) {
      const float* px = rgb + source_[c];
      const glm::dvec3 l(cleanRadiance(px[0]), cleanRadiance(px[1]), cleanRadiance(px[2]));
      const double y = luminance(l.x, l.y, l.z);
      const glm::dvec3 p = l * omega_[c];
      glm::dvec3 m = y * analyticMoment_[c];
      if (carried) {
        const float* md = carried + source_[c];
        if (std::isfinite(md[0]) && std::isfinite(md[1]) && std::isfinite(md[2]))
          m = (y * omega_[c]) * glm::dvec3(md[0], md[1], md[2]);
      }
      cellPower_[c] = p;
      cellMoment_[c] = m;
      sumP += p;
      sumM += m;
    }
    nodePower_[k] = sumP;
    nodeMoment_[k] = sumM;
  }
  // Block sums, children before parents (the nodes are in pre-order).
  for (std::size_t k = nodes_.size(); k-- > 0;) {
    const Node& nd = nodes_[k];
    if (nd.left < 0) continue;
    const auto a = static_cast<std::size_t>(nd.left), b = static_cast<std::size_t>(nd.right);
    nodePower_[k] = nodePower_[a] + nodePower_[b];
    nodeMoment_[k] = nodeMoment_[a] + nodeMoment_[b];
  }
  mapPower_ = nodePower_[0];
}

void CellWeighter::assignBlock(const Node& nd, std::uint32_t light) {
  const auto k = static_cast<std::size_t>(&nd - nodes_.data());
  power_[light] += nodePower_[k];
  moment_[light] += nodeMoment_[k];
  runs_.push_back({nd.begin, nd.end, light});
}

// The cells of a leaf against its candidates: float dot products over the leaf's cells, four
// cells a vector, the best and second best per cell; a cell whose two are within kTieMargin
// (float rounding could order them wrongly) is decided again in double, over the candidates in
// index order, so the labels are the double search's exactly.
void CellWeighter::assignCells(const Node& nd, const Candidates& cand, std::size_t kept) {
  constexpr float kTieMargin = 1e-5f;
  constexpr int kVectors = kLeafCells / 4;
  const std::uint32_t b = nd.begin;
  const auto cells = static_cast<int>(nd.end - nd.begin);
  F4 cx[kVectors], cy[kVectors], cz[kVectors], best[kVectors], second[kVectors];
  I4 label[kVectors];
  for (int q = 0; q < kVectors; ++q) {
    cx[q] = load4(fx_.data() + b + 4 * q);
    cy[q] = load4(fy_.data() + b + 4 * q);
    cz[q] = load4(fz_.data() + b + 4 * q);
    best[q] = splat(-4.0f);
    second[q] = splat(-4.0f);
    label[q] = I4{0, 0, 0, 0};
  }
  for (std::size_t k = 0; k < kept; ++k) {
    const F4 x = splat(cand.x[k]), y = splat(cand.y[k]), z = splat(cand.z[k]);
    const auto kk = static_cast<std::int32_t>(k);
    const I4 kv = {kk, kk, kk, kk};
    for (int q = 0; q < kVectors; ++q) {
      const F4 v = x * cx[q] + y * cy[q] + z * cz[q];
      const I4 better = v > best[q];
      second[q] = select(better, best[q], select(v > second[q], v, second[q]));
      label[q] = (better & kv) | (~better & label[q]);
      best[q] = select(better, v, best[q]);
    }
  }
  dots_ += kept * static_cast<std::size_t>(cells);
  alignas(16) float top[kLeafCells], next[kLeafCells];
  alignas(16) std::int32_t slot[kLeafCells];
  std::memcpy(top, best, sizeof top);
  std::memcpy(next, second, sizeof next);
  std::memcpy(slot, label, sizeof slot);
  std::uint32_t run = cand.index[static_cast<std::size_t>(slot[0])];
  glm::dvec3 runPower(0.0), runMoment(0.0);
  for (int c = 0; c < cells; ++c) {
    std::uint32_t l = cand.index[static_cast<std::size_t>(slot[c])];
    const std::uint32_t cell = b + static_cast<std::uint32_t>(c);
    if (top[c] - next[c] < kTieMargin) {
      const double x = cx_[cell], y = cy_[cell], z = cz_[cell];
      double v0 = -4.0;
      for (std::size_t k = 0; k < kept; ++k) {
        const glm::dvec3& d = dir_[cand.index[k]];
        const double v = d.x * x + d.y * y + d.z * z;
        // Exact ties go to the lower index, whatever order the candidates come in.
        if (v > v0 || (v == v0 && cand.index[k] < l)) {
          v0 = v;
          l = cand.index[k];
        }
      }
      dots_ += kept;
    }
    cellLabel_[cell] = l;
    if (l != run) {
      power_[run] += runPower;
      moment_[run] += runMoment;
      run = l;
      runPower = glm::dvec3(0.0);
      runMoment = glm::dvec3(0.0);
    }
    runPower += cellPower_[cell];
    runMoment += cellMoment_[cell];
  }
  power_[run] += runPower;
  moment_[run] += runMoment;
}

std::size_t CellWeighter::prune(const Node& nd, const Candidates& in, std::size_t count,
                                Candidates& out) {
  std::size_t kept = 0;
  candidates_ += count;
  const std::uint32_t* __restrict ii = in.index.data();
  const float* __restrict ix = in.x.data();
  const float* __restrict iy = in.y.data();
  const float* __restrict iz = in.z.data();
  std::uint32_t* __restrict oi = out.index.data();
  float* __restrict ox = out.x.data();
  float* __restrict oy = out.y.data();
  float* __restrict oz = out.z.data();
  if (nd.rho >= kPi || options_.search == CellSearch::Brute) {
    std::copy_n(ii, count, oi);
    std::copy_n(ix, count, ox);
    std::copy_n(iy, count, oy);
    std::copy_n(iz, count, oz);
    kept = count;
  } else {
    // Dot products with the cap's centre, four candidates a vector (the lists are padded to a
    // multiple of four; padding lanes are never kept).
    const std::size_t vectors = (count + 3) / 4;
    const F4 tx = splat(static_cast<float>(nd.centre.x)),
             ty = splat(static_cast<float>(nd.centre.y)),
             tz = splat(static_cast<float>(nd.centre.z));
    float* __restrict dot = dot_.data();
    for (std::size_t q = 0; q < vectors; ++q) {
      const F4 v = load4(ix + 4 * q) * tx + load4(iy + 4 * q) * ty + load4(iz + 4 * q) * tz;
      store4(dot + 4 * q, v);
    }
    for (std::size_t k = count; k < 4 * vectors; ++k) dot[k] = -8.0f;
    F4 bestV = splat(-8.0f);
    for (std::size_t q = 0; q < vectors; ++q) {
      const F4 v = load4(dot + 4 * q);
      bestV = select(v > bestV, v, bestV);
    }
    float bv = -8.0f;
    for (int l = 0; l < 4; ++l) bv = bestV[l] > bv ? bestV[l] : bv;
    std::size_t bi = 0;
    while (dot[bi] < bv) ++bi;
    dots_ += count;
    const double best = std::clamp(static_cast<double>(bv), -1.0, 1.0);
    // Triangle bound: a light nearest to a point p of the cap is within angle(b, t) + rho of p,
    // so within delta + 2 rho of t (delta = angle(b, t)); cos(delta + 2 rho) without acos. The
    // float dot products are within 1e-6 of the exact ones: the bounds keep a margin of kMargin.
    constexpr float kMargin = 1e-5f;
    if (2.0 * nd.rho >= kPi || best <= -nd.cos2Rho + 1e-5) {
      std::copy_n(ii, count, oi);
      std::copy_n(ix, count, ox);
      std::copy_n(iy, count, oy);
      std::copy_n(iz, count, oz);
      kept = count;
    } else {
      const F4 cosLimit = splat(static_cast<float>(
          best * nd.cos2Rho - std::sqrt(std::max(0.0, 1.0 - best * best)) * nd.sin2Rho));
      // Bisector: k can beat a reference r at a point p of the cap only if (d_k - d_r) . p > 0
      // there; the largest value over the cap is >= 0 exactly when
      // (d_k - d_r) . t >= -|d_k - d_r| sin rho, i.e. s = d_r . t - d_k . t - margin <= 0 or
      // s^2 <= |d_k - d_r|^2 sin^2 rho, with the reference r = b. (References nearest to four
      // points of the cap's rim as well cut the candidates by a third at 1944 lights and cost
      // more than they saved: docs/results.md, "Issue 18".)
      const bool bisector = options_.search == CellSearch::Bisector;
      const std::size_t r = bi;
      const F4 margin = splat(kMargin);
      const F4 sin2 = splat(static_cast<float>(nd.sinRho * nd.sinRho));
      const F4 rx = splat(ix[r]), ry = splat(iy[r]), rz = splat(iz[r]), rd = splat(dot[r] - kMargin);
      const F4 two = splat(2.0f), zero = splat(0.0f), one = splat(1.0f);
      float* __restrict keep = dotB_.data();
      for (std::size_t q = 0; q < vectors; ++q) {
        const F4 v = load4(dot + 4 * q);
        const F4 x = load4(ix + 4 * q), y = load4(iy + 4 * q), z = load4(iz + 4 * q);
        I4 stays = v + margin >= cosLimit;
        if (bisector) {
          const F4 dd = x * rx + y * ry + z * rz;
          const F4 sr = rd - v;
          const F4 gap2 = (two - two * dd) * sin2;
          stays &= (sr <= zero) | (sr * sr <= gap2);
        }
        store4(keep + 4 * q, select(stays, one, zero));
      }
      if (bisector) dots_ += count;
      keep[bi] = 1.0f;
      // Branch-free compaction (whether a candidate stays is not predictable).
      for (std::size_t k = 0; k < count; ++k) {
        oi[kept] = ii[k];
        ox[kept] = ix[k];
        oy[kept] = iy[k];
        oz[kept] = iz[k];
        kept += static_cast<std::size_t>(keep[k] > 0.0f);
      }
    }
  }
  return kept;
}

void CellWeighter::search(int ni, std::size_t depth, std::size_t count) {
  const Node& nd = nodes_[static_cast<std::size_t>(ni)];
  Candidates& out = cand_[depth + 1];
  const std::size_t kept = prune(nd, cand_[depth], count, out);
  if (kept == 1) {
    assignBlock(nd, out.index[0]);
    return;
  }
  if (nd.left < 0) {
    assignCells(nd, out, kept);
    return;
  }
  search(nd.left, depth + 1, kept);
  search(nd.right, depth + 1, kept);
}

void CellWeighter::weight(std::span<const glm::vec3> directions, LightSet& out) {
  const std::size_t n = directions.size();
  out.direction.resize(n);
  out.rgb.resize(n);
  extent_.resize(n);
  power_.assign(n, glm::dvec3(0.0));
  moment_.assign(n, glm::dvec3(0.0));
  dots_ = 0;
  candidates_ = 0;
  runs_.clear();
  labelsCurrent_ = false;
  if (n == 0 || !usable_) std::fill(cellLabel_.begin(), cellLabel_.end(), 0u);
  if (n == 0) return;
  dir_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const glm::dvec3 d(directions[k]);
    const double len = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    dir_[k] = (std::isfinite(len) && len > 1e-12) ? d / len : glm::dvec3(0.0, 0.0, 1.0);
  }
  if (usable_) {
    if (cand_.size() < depth_ + 2) cand_.resize(depth_ + 2);
    const std::size_t padded = (n + 3) / 4 * 4;
    for (auto& c : cand_) c.reserve(padded);
    if (dot_.size() < padded) dot_.resize(padded);
    if (dotB_.size() < padded) dotB_.resize(padded);
    for (std::size_t k = 0; k < n; ++k) {
      cand_[0].index[k] = static_cast<std::uint32_t>(k);
      cand_[0].x[k] = static_cast<float>(dir_[k].x);
      cand_[0].y[k] = static_cast<float>(dir_[k].y);
      cand_[0].z[k] = static_cast<float>(dir_[k].z);
    }
    search(0, 0, n);
  }
  // Float rgb with the rounding remainder carried forward in index order.
  glm::dvec3 carry(0.0);
  for (std::size_t k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) {
      if (power_[k][c] <= 0.0) {  // a dark cell's light stays black
        out.rgb[k][c] = 0.0f;
        continue;
      }
      const double v = std::max(power_[k][c] + carry[c], 0.0);
      const float f = static_cast<float>(v);
      out.rgb[k][c] = f;
      carry[c] = power_[k][c] + carry[c] - static_cast<double>(f);
    }
    const glm::dvec3& m = moment_[k];
    extent_[k] = cellExtent(power_[k], m);
    const double len = std::sqrt(m.x * m.x + m.y * m.y + m.z * m.z);
    if (options_.direction == CellDirection::Centroid && len > 0.0 && std::isfinite(len)) {
      out.direction[k] = glm::vec3(m / len);
    } else {
      out.direction[k] = glm::vec3(dir_[k]);
    }
  }
}

void CellWeighter::weight(const PolarMap& map, std::span<const glm::vec3> directions,
                          LightSet& out) {
  setMap(map);
  weight(directions, out);
}

LightSet CellWeighter::weight(const PolarMap& map, std::span<const glm::vec3> directions) {
  LightSet out;
  weight(map, directions, out);
  return out;
}

std::span<const std::uint32_t> CellWeighter::labels() const {
  if (!labelsCurrent_) {
    // Cells of the leaves searched cell by cell carry their own label; blocks given whole
    // overwrite theirs.
    for (std::size_t p = 0; p < order_.size(); ++p) labels_[order_[p]] = cellLabel_[p];
    for (const Run& r : runs_)
      for (std::uint32_t p = r.begin; p < r.end; ++p) labels_[order_[p]] = r.light;
    labelsCurrent_ = true;
  }
  return labels_;
}

}  // namespace ls
