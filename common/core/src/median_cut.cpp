#include "ls/core/median_cut.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <queue>
#include <vector>

#include <glm/geometric.hpp>

#include "ls/core/mapping.h"
#include "ls/core/sanitize.h"
#include "sphere_rect.h"

namespace ls {
namespace {

// Channels of the summed-area tables.
enum Channel : std::size_t { kY, kR, kG, kB, kVx, kVy, kVz, kCount, kChannels };
using Sums = std::array<double, kChannels>;

struct Region {
  int j0, j1, i0, i1;  // cells [j0, j1) x [i0, i1)
  double power;        // luminous power: sum of Y * solid angle
  double count;        // cells of non-zero luminance (an exact integer)
};

// Max-heap on power; ties broken by position so the cut is deterministic.
struct ByPower {
  bool operator()(const Region& a, const Region& b) const {
    if (a.power != b.power) return a.power < b.power;
    if (a.i0 != b.i0) return a.i0 > b.i0;
    return a.j0 > b.j0;
  }
};

double finiteOrZero(float v) { return sanitizeRadiance(static_cast<double>(v)); }

}  // namespace

struct MedianCut::Impl {
  int width = 0, height = 0;
  double dPhi = 0.0, dTheta = 0.0;
  std::vector<Sums> sat;  // (H + 1) x (W + 1): sat[i][j] = sums over cells [0, j) x [0, i)

  const Sums& at(int j, int i) const {
    return sat[static_cast<std::size_t>(i) * static_cast<std::size_t>(width + 1) +
               static_cast<std::size_t>(j)];
  }
  // Region sum of one channel: S(j1,i1) - S(j0,i1) - S(j1,i0) + S(j0,i0).
  double sum(std::size_t c, int j0, int j1, int i0, int i1) const {
    return at(j1, i1)[c] - at(j0, i1)[c] - at(j1, i0)[c] + at(j0, i0)[c];
  }
  Region region(int j0, int j1, int i0, int i1) const {
    return {j0, j1, i0, i1, std::max(0.0, sum(kY, j0, j1, i0, i1)), sum(kCount, j0, j1, i0, i1)};
  }

  // Best halving split of r along phi (alongPhi) or theta: the boundary k that leaves non-zero
  // power on both sides and brings the first part's power closest to half. False if none.
  bool split(const Region& r, bool alongPhi, Region& a, Region& b) const {
    const int lo = alongPhi ? r.j0 : r.i0;
    const int hi = alongPhi ? r.j1 : r.i1;
    if (hi - lo < 2) return false;
    auto part = [&](std::size_t c, int k0, int k1) {
      return alongPhi ? sum(c, k0, k1, r.i0, r.i1) : sum(c, r.j0, r.j1, k0, k1);
    };
    // First boundary with a lit cell before it; last boundary with a lit cell after it.
    auto firstTrue = [](int l, int h, auto&& pred) {  // smallest k in [l, h] with pred (or h+1)
      while (l <= h) {
        const int m = l + (h - l) / 2;
        if (pred(m)) h = m - 1;
        else l = m + 1;
      }
      return l;
    };
    const int kMin = firstTrue(lo + 1, hi - 1, [&](int k) { return part(kCount, lo, k) > 0.5; });
    const int kMax =
        firstTrue(lo + 1, hi - 1, [&](int k) { return part(kCount, k, hi) < 0.5; }) - 1;
    if (kMin > kMax) return false;
    // Median: the first boundary whose left power reaches half, or the one before it.
    const double half = 0.5 * r.power;
    int k = firstTrue(kMin, kMax, [&](int m) { return part(kY, lo, m) >= half; });
    k = std::min(k, kMax);
    if (k > kMin && std::abs(part(kY, lo, k - 1) - half) <= std::abs(part(kY, lo, k) - half)) --k;
    if (alongPhi) {
      a = region(r.j0, k, r.i0, r.i1);
      b = region(k, r.j1, r.i0, r.i1);
    } else {
      a = region(r.j0, r.j1, r.i0, k);
      b = region(r.j0, r.j1, k, r.i1);
    }
    return true;
  }
};

MedianCut::MedianCut(const PolarMap& map) {
  auto impl = std::make_shared<Impl>();
  const int w = map.width, h = map.height;
  impl->width = w;
  impl->height = h;
  impl->dPhi = kTwoPi / w;
  impl->dTheta = kHalfPi / h;
  impl->sat.assign(static_cast<std::size_t>(w + 1) * static_cast<std::size_t>(h + 1), Sums{});
  // The integral of w dw over cell (j, i) is separable: (cos m_j h S_i, sin m_j h S_i, Z_i) with
  // m_j the column's middle azimuth, h = 2 sin(dphi/2), S_i the row's integral of sin^2 and Z_i
  // its integral of cos(theta) dw.
  std::vector<double> cosMid(static_cast<std::size_t>(w)), sinMid(static_cast<std::size_t>(w));
  for (int j = 0; j < w; ++j) {
    const double m = (j + 0.5) * impl->dPhi;
    cosMid[static_cast<std::size_t>(j)] = std::cos(m);
    sinMid[static_cast<std::size_t>(j)] = std::sin(m);
  }
  const double h2 = 2.0 * std::sin(0.5 * impl->dPhi);
  // Build the tables: row sums along phi, added to the table row above.
  const std::size_t stride = static_cast<std::size_t>(w) + 1;
  for (int i = 0; i < h; ++i) {
    const double t0 = i * impl->dTheta, t1 = i + 1 == h ? kHalfPi : (i + 1) * impl->dTheta;
    const double omega = detail::rectSolidAngle(0.0, impl->dPhi, t0, t1);
    const double hs = h2 * detail::sinSquaredIntegral(t0, t1);
    const double z = detail::rectCosIntegral(0.0, impl->dPhi, t0, t1);
    Sums row{};
    const Sums* above = impl->sat.data() + static_cast<std::size_t>(i) * stride;
    Sums* out = impl->sat.data() + static_cast<std::size_t>(i + 1) * stride;
    for (int j = 0; j < w; ++j) {
      const float* c = map.cell(j, i);
      const double r = finiteOrZero(c[0]), g = finiteOrZero(c[1]), b = finiteOrZero(c[2]);
      const double y = luminance(r, g, b);
      if (y > 0.0) {
        // Cell power Y dw, rgb dw and the power-weighted direction Y * integral of w dw.
        const double yhs = y * hs;
        row[kY] += y * omega;
        row[kR] += r * omega;
        row[kG] += g * omega;
        row[kB] += b * omega;
        row[kVx] += yhs * cosMid[static_cast<std::size_t>(j)];
        row[kVy] += yhs * sinMid[static_cast<std::size_t>(j)];
        row[kVz] += y * z;
        row[kCount] += 1.0;
      }
      for (std::size_t k = 0; k < kChannels; ++k) out[j + 1][k] = above[j + 1][k] + row[k];
    }
  }
  impl_ = std::move(impl);
}

LightSet MedianCut::cut(std::size_t n) const {
  const Impl& m = *impl_;
  LightSet out;
  if (n == 0 || m.width <= 0 || m.height <= 0) return out;
  const Region all = m.region(0, m.width, 0, m.height);
  if (all.count < 0.5) return out;

  // Split the most powerful region until there are n or none can be split.
  std::priority_queue<Region, std::vector<Region>, ByPower> open;
  std::vector<Region> done;
  open.push(all);
  while (!open.empty() && open.size() + done.size() < n) {
    const Region r = open.top();
    open.pop();
    // The longer side: phi extent at the middle row (times sin theta) against theta extent.
    const double thetaMid = 0.5 * (r.i0 + r.i1) * m.dTheta;
    const bool phiLonger = (r.j1 - r.j0) * m.dPhi * std::sin(thetaMid) >= (r.i1 - r.i0) * m.dTheta;
    Region a{}, b{};
    if (m.split(r, phiLonger, a, b) || m.split(r, !phiLonger, a, b)) {
      open.push(a);
      open.push(b);
    } else {
      done.push_back(r);
    }
  }
  while (!open.empty()) {
    done.push_back(open.top());
    open.pop();
  }
  std::sort(done.begin(), done.end(), [](const Region& a, const Region& b) { return ByPower{}(b, a); });

  // One light per region: normalised power-weighted mean direction and the region's rgb.
  out.reserve(done.size());
  for (const Region& r : done) {
    glm::dvec3 d{m.sum(kVx, r.j0, r.j1, r.i0, r.i1), m.sum(kVy, r.j0, r.j1, r.i0, r.i1),
                 m.sum(kVz, r.j0, r.j1, r.i0, r.i1)};
    const double len = glm::length(d);
    if (!(len > 1e-12 * r.power) || !std::isfinite(len)) {
      d = polarToDirection({0.5 * (r.j0 + r.j1), 0.5 * (r.i0 + r.i1)}, m.width, m.height);
    } else {
      d /= len;
    }
    const glm::dvec3 rgb{std::max(0.0, m.sum(kR, r.j0, r.j1, r.i0, r.i1)),
                         std::max(0.0, m.sum(kG, r.j0, r.j1, r.i0, r.i1)),
                         std::max(0.0, m.sum(kB, r.j0, r.j1, r.i0, r.i1))};
    out.push(glm::vec3(d), glm::vec3(rgb));
  }
  return out;
}

}  // namespace ls
