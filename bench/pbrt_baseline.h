#pragma once
// A baseline for the project's warps: a PiecewiseConstant2D after pbrt-v4's published design
// (Pharr, Jakob, Humphreys, "Physically Based Rendering", 4th ed., sections A.4.1 and A.5.2;
// this is our own code, not pbrt's). Used only by warp_bench to set the speed bar.
//
//   build:  f(j, i) = Y(cell) sin(theta_i) (theta_i at the row centre: the solid-angle factor),
//           one conditional CDF per row over u in [0, 1] (cdf[k] = sum_{k' < k} f / W,
//           normalised by the row's integral), and the marginal CDF over the rows' integrals.
//   sample: pbrt's FindInterval (binary search) in the marginal, then in the row's conditional,
//           the linear offset within the interval; (u, v) -> phi = 2 pi u, theta = pi v / 2,
//           pdf per sr = pdf_uv / (pi^2 sin theta); f = the cell's rgb.
//
// Like pbrt-v4 it keeps its tables in Real (pbrt's Float: float by default). Unlike pbrt's
// PiecewiseConstant2D the rows share one flat buffer that a rebuild reuses, so the per-frame
// path allocates nothing: the baseline is the design at its best, not a copy of its containers.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"

namespace ls::bench {

// pbrt-v4's FindInterval: the largest index i in [0, sz - 2] with pred(i) true (pred(0) is
// assumed true and pred monotone), by binary search.
template <class Pred>
inline int findInterval(int sz, const Pred& pred) {
  int size = sz - 2, first = 1;
  while (size > 0) {
    const int half = size >> 1, middle = first + half;
    const bool predResult = pred(middle);
    first = predResult ? middle + 1 : first;
    size = predResult ? size - (half + 1) : half;
  }
  return std::clamp(first - 1, 0, sz - 2);
}

template <class Real>
class PiecewiseConstant2DBaseline {
 public:
  struct Sample {
    glm::vec3 direction{0.0f, 0.0f, 1.0f};
    glm::vec3 f{0.0f};  // the cell's rgb radiance
    Real pdf = 0;       // per steradian
  };

  void rebuild(const PolarMap& map) {
    w_ = map.width;
    h_ = map.height;
    const std::size_t w = static_cast<std::size_t>(w_), h = static_cast<std::size_t>(h_);
    if (sinTheta_.size() != h) {
      sinTheta_.resize(h);
      for (std::size_t i = 0; i < h; ++i)
        sinTheta_[i] = static_cast<Real>(std::sin(kHalfPi * (static_cast<double>(i) + 0.5) / h_));
    }
    func_.resize(w * h);
    cdf_.resize((w + 1) * h);
    rowInt_.resize(h);
    marginalCdf_.resize(h + 1);
    rgb_ = map.rgb.data();
    // Conditionals, one per row (PiecewiseConstant1D over [0, 1]): f, its running sum, the
    // normalisation (by the reciprocal: one multiply per entry), each a plain loop.
    const Real invW = Real(1) / static_cast<Real>(w_);
    for (std::size_t i = 0; i < h; ++i) {
      const float* c = map.cell(0, static_cast<int>(i));
      Real* f = func_.data() + i * w;
      Real* cdf = cdf_.data() + i * (w + 1);
      const Real st = sinTheta_[i];
      Real acc = 0;
      cdf[0] = 0;
      for (std::size_t j = 0; j < w; ++j) {
        const Real y = static_cast<Real>(0.2126) * static_cast<Real>(c[3 * j]) +
                       static_cast<Real>(0.7152) * static_cast<Real>(c[3 * j + 1]) +
                       static_cast<Real>(0.0722) * static_cast<Real>(c[3 * j + 2]);
        f[j] = std::abs(y * st);
        acc += f[j] * invW;
        cdf[j + 1] = acc;
      }
      const Real funcInt = acc;
      rowInt_[i] = funcInt;
      if (funcInt == 0) {
        for (std::size_t j = 1; j <= w; ++j) cdf[j] = static_cast<Real>(j) * invW;
      } else {
        const Real inv = Real(1) / funcInt;
        for (std::size_t j = 1; j <= w; ++j) cdf[j] *= inv;
      }
    }
    // Marginal over the rows' integrals
    const Real invH = Real(1) / static_cast<Real>(h_);
    marginalCdf_[0] = 0;
    for (std::size_t i = 0; i < h; ++i) marginalCdf_[i + 1] = marginalCdf_[i] + rowInt_[i] * invH;
    marginalInt_ = marginalCdf_[h];
    if (marginalInt_ == 0) {
      for (std::size_t i = 1; i <= h; ++i) marginalCdf_[i] = static_cast<Real>(i) * invH;
    } else {
      const Real inv = Real(1) / marginalInt_;
      for (std::size_t i = 1; i <= h; ++i) marginalCdf_[i] *= inv;
    }
  }

  Sample sample(const glm::dvec2& u2) const {
    const std::size_t w = static_cast<std::size_t>(w_);
    // Marginal: the row
    const Real uy = static_cast<Real>(u2.y);
    const int i = findInterval(h_ + 1, [&](int k) { return marginalCdf_[k] <= uy; });
    Real dv = uy - marginalCdf_[i];
    if (marginalCdf_[i + 1] - marginalCdf_[i] > 0) dv /= marginalCdf_[i + 1] - marginalCdf_[i];
    const Real pdfV = marginalInt_ > 0 ? rowInt_[i] / marginalInt_ : 0;
    const Real v = (static_cast<Real>(i) + dv) / static_cast<Real>(h_);
    // Conditional: the column
    const Real* cdf = cdf_.data() + static_cast<std::size_t>(i) * (w + 1);
    const Real ux = static_cast<Real>(u2.x);
    const int j = findInterval(w_ + 1, [&](int k) { return cdf[k] <= ux; });
    Real du = ux - cdf[j];
    if (cdf[j + 1] - cdf[j] > 0) du /= cdf[j + 1] - cdf[j];
    const Real pdfU = rowInt_[i] > 0 ? func_[static_cast<std::size_t>(i) * w + j] / rowInt_[i] : 0;
    const Real u = (static_cast<Real>(j) + du) / static_cast<Real>(w_);
    // (u, v) -> direction, pdf per sr
    const Real theta = v * static_cast<Real>(kHalfPi), phi = u * static_cast<Real>(kTwoPi);
    const Real sinT = std::sin(theta), cosT = std::cos(theta);
    Sample s;
    s.direction = glm::vec3(static_cast<float>(sinT * std::cos(phi)),
                            static_cast<float>(sinT * std::sin(phi)), static_cast<float>(cosT));
    s.pdf = sinT > 0 ? pdfU * pdfV / (static_cast<Real>(kPi * kPi) * sinT) : 0;
    const float* c = rgb_ + 3 * (static_cast<std::size_t>(i) * w + j);
    s.f = glm::vec3(c[0], c[1], c[2]);
    return s;
  }

  /// Light k = sample k: direction and f / (pdf N), into `out` (storage reused).
  void sampleLights(std::span<const glm::dvec2> points, LightSet& out) const {
    const std::size_t n = points.size();
    out.direction.resize(n);
    out.rgb.resize(n);
    const Real invN = Real(1) / static_cast<Real>(n);
    for (std::size_t k = 0; k < n; ++k) {
      const Sample s = sample(points[k]);
      out.direction[k] = s.direction;
      out.rgb[k] = s.pdf > 0 ? s.f * static_cast<float>(invN / s.pdf) : glm::vec3(0.0f);
    }
  }

 private:
  int w_ = 0, h_ = 0;
  std::vector<Real> sinTheta_;     // per row, at its centre
  std::vector<Real> func_;         // W H values f(j, i)
  std::vector<Real> cdf_;          // H (W + 1) normalised conditional CDFs
  std::vector<Real> rowInt_;       // per row: the integral of f over u (the marginal's func)
  std::vector<Real> marginalCdf_;  // H + 1 normalised
  Real marginalInt_ = 0;
  const float* rgb_ = nullptr;     // the map's radiance (the map outlives the samples)
};

}  // namespace ls::bench
