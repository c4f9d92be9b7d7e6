#include "ls/core/light_sets.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace ls {

namespace {

double luminance(const glm::vec3& c) {
  return 0.2126 * static_cast<double>(c.x) + 0.7152 * static_cast<double>(c.y) +
         0.0722 * static_cast<double>(c.z);
}

// G(r) of the header, the lobe at normal view along r.
double lobe(const LightSet& s, const glm::dvec3& r, double halfExponent) {
  double g = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double c = glm::dot(glm::dvec3(s.direction[i]), r);
    if (c <= 0.0) continue;
    g += luminance(s.rgb[i]) * std::pow(0.5 * (1.0 + c), halfExponent) * c;
  }
  return g;
}

}  // namespace

LightSetsLH makeLightSets(const LightSet& full, std::size_t countL, std::size_t countH) {
  // H is a prefix of L: n_H <= n_L <= N; each prefix rescaled by N/n.
  const std::size_t nL = std::min(countL, full.size());
  const std::size_t nH = std::min(countH, nL);
  return {full.prefix(nL), full.prefix(nH)};
}

FoldedLights foldLights(const LightSet& full, std::size_t countH) {
  const std::size_t n = full.size();
  const std::size_t nH = std::min(countH, n);
  FoldedLights out;
  if (nH == 0) return out;
  out.keep.assign(n, 0u);
  std::vector<glm::dvec3> rgb(nH, glm::dvec3(0.0)), moment(nH, glm::dvec3(0.0));
  for (std::size_t j = 0; j < n; ++j) {
    std::size_t best = j;
    if (j >= nH) {
      best = 0;
      float bestDot = -2.0f;
      for (std::size_t k = 0; k < nH; ++k) {
        const float d = glm::dot(full.direction[k], full.direction[j]);
        if (d > bestDot) {
          bestDot = d;
          best = k;
        }
      }
    }
    out.keep[j] = static_cast<std::uint32_t>(best);
    rgb[best] += glm::dvec3(full.rgb[j]);
    moment[best] += luminance(full.rgb[j]) * glm::dvec3(full.direction[j]);
  }
  out.lights.reserve(nH);
  for (std::size_t k = 0; k < nH; ++k) {
    const double len = glm::length(moment[k]);
    // A black group (or one whose directions cancel) keeps the kept light's own direction.
    const glm::vec3 d = len > 1e-12 ? glm::vec3(moment[k] / len) : full.direction[k];
    out.lights.push(d, glm::vec3(rgb[k]));
  }
  return out;
}

double glossyLobeError(const LightSet& full, const LightSet& h, double exponent,
                       std::size_t probes) {
  const std::size_t n = full.size();
  const std::size_t m = std::min(probes, n);
  if (m == 0) return 0.0;
  const double halfExponent = 0.5 * std::max(exponent, 0.0);
  double sumSq = 0.0, sumRef = 0.0;
  for (std::size_t p = 0; p < m; ++p) {
    const glm::dvec3 r = glm::normalize(glm::dvec3(full.direction[p * n / m]));
    const double g = lobe(full, r, halfExponent);
    const double gh = lobe(h, r, halfExponent);
    sumSq += (gh - g) * (gh - g);
    sumRef += g * g;
  }
  return sumRef > 0.0 ? std::sqrt(sumSq / sumRef) : 0.0;
}

}  // namespace ls
