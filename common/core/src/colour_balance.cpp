#include "ls/core/colour_balance.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "ls/core/polar_map.h"

namespace ls {
namespace {

constexpr std::array<double, 3> kY{0.2126, 0.7152, 0.0722};  // luminance weights

}  // namespace

ColourBalanceResult balanceColours(LightSet& lights, const glm::dvec3& targetRgb,
                                   double lightLuminance, int maxIterations, double tolerance) {
  ColourBalanceResult result;
  const std::size_t n = lights.size();
  if (n == 0 || !(lightLuminance > 0.0)) return result;
  // m_ic = Y_c rgb_ic: row sums are luminances, column sums the channels' luminance shares.
  // The work rows are kept per thread: a stream's per-frame call allocates nothing once warm.
  thread_local std::vector<std::array<double, 3>> m;
  m.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) m[i][c] = kY[c] * static_cast<double>(lights.rgb[i][c]);
  }
  std::array<double, 3> colTarget{};
  for (int c = 0; c < 3; ++c) colTarget[c] = kY[c] * std::max(0.0, targetRgb[c]);

  auto columnSums = [&] {
    std::array<double, 3> s{0.0, 0.0, 0.0};
    for (const auto& row : m) {
      for (int c = 0; c < 3; ++c) s[c] += row[c];
    }
    return s;
  };
  auto residualOf = [&](const std::array<double, 3>& s) {
    double r = 0.0;
    for (int c = 0; c < 3; ++c) {
      if (colTarget[c] > 0.0) r = std::max(r, std::abs(s[c] - colTarget[c]) / colTarget[c]);
    }
    return r;
  };
  // Rows: each light back to its luminance.
  auto scaleRows = [&] {
    for (auto& row : m) {
      const double y = row[0] + row[1] + row[2];
      if (y > 0.0) {
        const double k = lightLuminance / y;
        for (double& v : row) v *= k;
      }
    }
  };

  scaleRows();
  std::array<double, 3> sums = columnSums();
  result.residual = residualOf(sums);
  while (result.iterations < maxIterations && result.residual > tolerance) {
    // Columns: each channel to its target (channels absent from every light cannot move).
    for (int c = 0; c < 3; ++c) {
      if (sums[c] > 0.0) {
        const double s = colTarget[c] / sums[c];
        result.balance[c] *= s;
        for (auto& row : m) row[c] *= s;
      }
    }
    scaleRows();
    sums = columnSums();
    result.residual = residualOf(sums);
    ++result.iterations;
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) lights.rgb[i][c] = static_cast<float>(m[i][c] / kY[c]);
  }
  return result;
}

}  // namespace ls
