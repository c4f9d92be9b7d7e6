#include "ls/core/sanitize.h"

#include "ls/core/image.h"

#include <algorithm>
#include <cmath>

namespace ls {

SanitizeReport sanitize(std::span<float> values) {
  SanitizeReport report;
  for (float& v : values) {
    if (isValidRadiance(v)) continue;  // finite, non-negative: the common case
    if (std::isnan(v)) {
      ++report.nan;
    } else if (std::isinf(v)) {
      ++report.infinite;
    } else {
      ++report.negative;
    }
    v = 0.0f;
  }
  return report;
}

std::size_t countInvalidRadiance(std::span<const float> values) {
  std::size_t bad = 0;
  for (float v : values) bad += !isValidRadiance(v);
  return bad;
}

SanitizeReport sanitizeConservingEnergy(Image& image, std::span<const double> rowSolidAngle) {
  SanitizeReport report;
  const int W = image.width, H = image.height;
  if (image.empty()) return report;
  auto weight = [&](int y) { return rowSolidAngle.empty() ? 1.0 : rowSolidAngle[y]; };
  // Non-finite values first: they cannot be integrated, so they carry no energy to move.
  for (float& v : image.rgb) {
    if (std::isnan(v)) {
      ++report.nan;
      v = 0.0f;
    } else if (std::isinf(v)) {
      ++report.infinite;
      v = 0.0f;
    }
  }
  constexpr int kRadius = 2;
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      for (int c = 0; c < 3; ++c) {
        float& v = image.pixel(x, y)[c];
        if (v >= 0.0f) continue;
        ++report.negative;
        // Deficit e = |v| w_y, taken from the positive energy P of the neighbourhood.
        const double deficit = -static_cast<double>(v) * weight(y);
        v = 0.0f;
        const int y0 = std::max(0, y - kRadius), y1 = std::min(H - 1, y + kRadius);
        double positive = 0.0;
        for (int yy = y0; yy <= y1; ++yy) {
          for (int dx = -kRadius; dx <= kRadius; ++dx) {
            const float q = image.pixel(((x + dx) % W + W) % W, yy)[c];
            if (q > 0.0f) positive += static_cast<double>(q) * weight(yy);
          }
        }
        if (positive <= 0.0 || weight(y) <= 0.0) {
          if (deficit > 0.0) ++report.unabsorbed;
          continue;
        }
        // Remove the deficit from the positive neighbours in proportion to their energy.
        const double f = std::min(1.0, deficit / positive);
        const auto keep = static_cast<float>(1.0 - f);
        for (int yy = y0; yy <= y1; ++yy) {
          for (int dx = -kRadius; dx <= kRadius; ++dx) {
            float& q = image.pixel(((x + dx) % W + W) % W, yy)[c];
            if (q > 0.0f) q *= keep;
          }
        }
        if (deficit > positive) ++report.unabsorbed;
      }
    }
  }
  return report;
}

}  // namespace ls
