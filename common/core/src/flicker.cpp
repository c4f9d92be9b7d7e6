#include "ls/core/flicker.h"

#include <algorithm>
#include <cmath>

#include "ls/core/polar_map.h"

namespace ls {
namespace {

double lum(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }

}  // namespace

double flicker(std::span<const FrameValues> estimate, std::span<const FrameValues> reference) {
  const std::size_t frames = estimate.size();
  if (frames < 3) return 0.0;
  // Second difference per point: e_t - (e_{t-1} + e_{t+1})/2, luminance, squared.
  double se = 0.0;
  std::size_t count = 0;
  for (std::size_t t = 1; t + 1 < frames; ++t) {
    const std::size_t n =
        std::min({estimate[t - 1].size(), estimate[t].size(), estimate[t + 1].size()});
    for (std::size_t x = 0; x < n; ++x) {
      const double d =
          lum(estimate[t][x]) - 0.5 * (lum(estimate[t - 1][x]) + lum(estimate[t + 1][x]));
      se += d * d;
    }
    count += n;
  }
  if (count == 0) return 0.0;
  const double rms = std::sqrt(se / static_cast<double>(count));
  // Mean reference luminance over all points and frames.
  double sr = 0.0;
  std::size_t nr = 0;
  for (const FrameValues& f : reference) {
    for (const glm::dvec3& v : f) sr += lum(v);
    nr += f.size();
  }
  const double mean = nr > 0 ? sr / static_cast<double>(nr) : 0.0;
  return mean > 0.0 ? rms / mean : rms;
}

double delayAlignedError(std::span<const FrameValues> estimate,
                         std::span<const FrameValues> reference, std::size_t delay) {
  double se = 0.0, sr = 0.0;
  std::size_t count = 0;
  // Pairs (e_t, r_{t-d}) for t in [d, T).
  for (std::size_t t = delay; t < estimate.size() && t - delay < reference.size(); ++t) {
    const FrameValues& e = estimate[t];
    const FrameValues& r = reference[t - delay];
    const std::size_t n = std::min(e.size(), r.size());
    for (std::size_t x = 0; x < n; ++x) {
      const double d = lum(e[x]) - lum(r[x]);
      se += d * d;
      sr += lum(r[x]);
    }
    count += n;
  }
  if (count == 0) return 0.0;
  const double rmse = std::sqrt(se / static_cast<double>(count));
  const double mean = sr / static_cast<double>(count);
  return mean > 0.0 ? rmse / mean : rmse;
}

std::size_t bestDelay(std::span<const FrameValues> estimate,
                      std::span<const FrameValues> reference, std::size_t maxDelay) {
  std::size_t best = 0;
  double bestError = delayAlignedError(estimate, reference, 0);
  for (std::size_t d = 1; d <= maxDelay && d < estimate.size(); ++d) {
    const double e = delayAlignedError(estimate, reference, d);
    if (e < bestError) {
      bestError = e;
      best = d;
    }
  }
  return best;
}

}  // namespace ls
