#pragma once
// Chi-square goodness of fit of a warp's samples against a warp's pdf, shared by
// tests/core/warp_test.cpp (procedural maps) and tests/io/methods_on_real_maps_test.cpp (the
// bundled maps): the survival function, exact per-cell probabilities and the pooled test.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <glm/vec2.hpp>

#include "core/warp_test_maps.h"
#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"

namespace ls::chisq {

// Q(a, x) = Gamma(a, x) / Gamma(a), the regularized upper incomplete gamma function: the power
// series of P = 1 - Q for x < a + 1, otherwise the continued fraction of Q (modified Lentz).
inline double gammaQ(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double logPrefix = -x + a * std::log(x) - std::lgamma(a);
  if (x < a + 1.0) {
    // P(a, x) = e^-x x^a / Gamma(a + 1) * sum_n x^n / ((a + 1) ... (a + n))
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 10000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-16) break;
    }
    return std::max(0.0, 1.0 - std::exp(logPrefix) * sum);
  }
  // Q(a, x) = e^-x x^a / Gamma(a) * 1 / (x + 1 - a - 1 (1 - a) / (x + 3 - a - 2 (2 - a) / ...))
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-16) break;
  }
  return std::exp(logPrefix) * h;
}

/// P(X >= stat) for X chi-square distributed with dof degrees of freedom.
inline double chiSquareSurvival(double stat, int dof) { return gammaQ(0.5 * dof, 0.5 * stat); }

// Quadrature of a warp's pdf per cell: phi at the column centre (both models are constant in phi
// within a column), s at the midpoints of the two halves of the ring. Both models are linear in
// s on each half (Havran's knots are the ring midpoints in s), so the midpoint rule is exact up
// to rounding.
template <class Warp>
std::vector<double> cellProbabilities(const Warp& warp, int w, int h) {
  std::vector<double> p(static_cast<std::size_t>(w) * h);
  const double dPhi = kTwoPi / w;
  for (int i = 0; i < h; ++i) {
    const double s0 = testmaps::ringS(i, h), s1 = testmaps::ringS(i + 1, h);
    const double half = 0.5 * (s1 - s0);
    for (int j = 0; j < w; ++j) {
      const double phi = (j + 0.5) * dPhi;
      p[static_cast<std::size_t>(i) * w + j] =
          half * dPhi * (warp.pdf(testmaps::dirFromSPhi(s0 + 0.5 * half, phi)) +
                         warp.pdf(testmaps::dirFromSPhi(s0 + 1.5 * half, phi)));
    }
  }
  return p;
}

/// What a chi-square test measured.
struct ChiSquareFit {
  double p = 0.0;     ///< p-value (0 on an immediate failure)
  double stat = 0.0;  ///< the statistic
  int bins = 0;       ///< bins after pooling (degrees of freedom + 1)
};

// Chi-square goodness of fit of `sampler`'s directions against the bin probabilities of
// `reference`'s pdf; bins are blocks of cells (binCols x binRows bins). Bins expected to hold
// fewer than 5 samples are pooled into one. A sample in a bin of zero probability, or a pool
// expected to hold < 5 but holding more than 3x + 10, is an immediate failure (p = 0).
template <class Sampler, class Reference>
ChiSquareFit chiSquareFit(const Sampler& sampler, const Reference& reference, const PolarMap& map,
                          int binCols, int binRows, int n, std::uint64_t seed) {
  const int w = map.width, h = map.height;
  const int cw = w / binCols, ch = h / binRows;
  const std::vector<double> cellP = cellProbabilities(reference, w, h);
  const int nBins = binCols * binRows;
  std::vector<double> expected(nBins, 0.0), observed(nBins, 0.0);
  for (int i = 0; i < h; ++i)
    for (int j = 0; j < w; ++j)
      expected[(i / ch) * binCols + j / cw] += n * cellP[static_cast<std::size_t>(i) * w + j];
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < n; ++k) {
    const Cell c = directionToPolarCell(sampler.sample({U(rng), U(rng)}).direction, w, h);
    observed[(c.i / ch) * binCols + c.j / cw] += 1.0;
  }
  ChiSquareFit fit;
  double pooledE = 0.0, pooledO = 0.0;
  for (int b = 0; b < nBins; ++b) {
    if (expected[b] <= 0.0 && observed[b] > 0.0) return fit;
    if (expected[b] < 5.0) {
      pooledE += expected[b];
      pooledO += observed[b];
    } else {
      fit.stat += (observed[b] - expected[b]) * (observed[b] - expected[b]) / expected[b];
      ++fit.bins;
    }
  }
  if (pooledE >= 5.0) {
    fit.stat += (pooledO - pooledE) * (pooledO - pooledE) / pooledE;
    ++fit.bins;
  } else if (pooledO > 3.0 * pooledE + 10.0) {
    return fit;  // too many samples where almost none are expected
  }
  fit.p = chiSquareSurvival(fit.stat, fit.bins - 1);
  return fit;
}

/// The p-value alone.
template <class Sampler, class Reference>
double chiSquareP(const Sampler& sampler, const Reference& reference, const PolarMap& map,
                  int binCols, int binRows, int n, std::uint64_t seed) {
  return chiSquareFit(sampler, reference, map, binCols, binRows, n, seed).p;
}

}  // namespace ls::chisq
