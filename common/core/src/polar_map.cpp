#include "ls/core/polar_map.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "ls/core/mapping.h"

namespace ls {
namespace {

constexpr double kFloatMax = 3.4028234663852886e38;

/// cos a - cos b without cancellation: 2 sin((a+b)/2) sin((b-a)/2).
double cosDifference(double a, double b) {
  return 2.0 * std::sin(0.5 * (a + b)) * std::sin(0.5 * (b - a));
}

/// Neumaier's compensated sum: the running sum plus the rounding error lost by each addition.
struct CompensatedSum {
  double sum = 0.0;
  double carry = 0.0;
  void add(double x) {
    const double t = sum + x;
    carry += std::abs(sum) >= std::abs(x) ? (sum - t) + x : (x - t) + sum;
    sum = t;
  }
  double value() const { return sum + carry; }
};

/// Overlap lists in compressed-row form: target k takes the sources index[begin[k] .. begin[k+1])
/// with weights weight[...], the weights of one target summing to 1.
struct Overlaps {
  std::vector<std::size_t> begin;
  std::vector<int> index;
  std::vector<double> weight;
};

/// Column overlaps: polar column j covers [j/W, (j+1)/W) of the full turn, source column u
/// covers [u/Ws, (u+1)/Ws); weight = overlap length / polar column width.
Overlaps columnOverlaps(int width, int sourceWidth) {
  Overlaps o;
  o.begin.reserve(static_cast<std::size_t>(width) + 1);
  const double w = static_cast<double>(width);
  const double ws = static_cast<double>(sourceWidth);
  for (int j = 0; j < width; ++j) {
    o.begin.push_back(o.index.size());
    const double a = j / w;
    const double b = (j + 1) / w;
    const int u0 = std::clamp(static_cast<int>(std::floor(a * ws)), 0, sourceWidth - 1);
    const int u1 = std::clamp(static_cast<int>(std::ceil(b * ws)), u0 + 1, sourceWidth);
    double total = 0.0;
    const std::size_t first = o.index.size();
    for (int u = u0; u < u1; ++u) {
      const double len = std::min(b, (u + 1) / ws) - std::max(a, u / ws);
      if (len <= 0.0) continue;
      o.index.push_back(u);
      o.weight.push_back(len);
      total += len;
    }
    // Normalise by the summed overlap (= 1/W up to rounding) so a constant row stays constant.
    for (std::size_t k = first; k < o.weight.size(); ++k) o.weight[k] /= total;
  }
  o.begin.push_back(o.index.size());
  return o;
}

/// Row overlaps: polar row i covers theta in [i pi/2H, (i+1) pi/2H), source row v covers
/// [v pi/Hs, (v+1) pi/Hs); weight = (cos ta - cos tb) over the cell's (cos ti - cos ti+1).
/// Source rows straddling the horizon only meet polar rows above it, so only their upper part
/// counts.
Overlaps rowOverlaps(int height, int sourceHeight) {
  Overlaps o;
  o.begin.reserve(static_cast<std::size_t>(height) + 1);
  const double h2 = 2.0 * static_cast<double>(height);
  const double hs = static_cast<double>(sourceHeight);
  for (int i = 0; i < height; ++i) {
    o.begin.push_back(o.index.size());
    // Edges in units of pi, then angles.
    const double a = i / h2;
    const double b = (i + 1) / h2;
    const int v0 = std::clamp(static_cast<int>(std::floor(a * hs)), 0, sourceHeight - 1);
    const int v1 = std::clamp(static_cast<int>(std::ceil(b * hs)), v0 + 1, sourceHeight);
    double total = 0.0;
    const std::size_t first = o.index.size();
    for (int v = v0; v < v1; ++v) {
      const double ta = std::max(a, v / hs);
      const double tb = std::min(b, (v + 1) / hs);
      if (tb <= ta) continue;
      const double dw = cosDifference(kPi * ta, kPi * tb);
      o.index.push_back(v);
      o.weight.push_back(dw);
      total += dw;
    }
    for (std::size_t k = first; k < o.weight.size(); ++k) o.weight[k] /= total;
  }
  o.begin.push_back(o.index.size());
  return o;
}

}  // namespace

double polarCellSolidAngle(int i, int width, int height) {
  const double dTheta = kHalfPi / static_cast<double>(height);
  return (kTwoPi / static_cast<double>(width)) * cosDifference(i * dTheta, (i + 1) * dTheta);
}

glm::dvec3 totalPower(const PolarMap& map) {
  // Power = Sum_i dw_i Sum_j L_ij. Within a row a plain double sum (error <= W eps Sum L, far
  // below float resolution) in four independent lanes; across rows a compensated sum.
  CompensatedSum sum[3];
  const std::size_t w = static_cast<std::size_t>(std::max(map.width, 0));
  for (int i = 0; i < map.height; ++i) {
    const float* row = map.cell(0, i);
    double lane[4][3] = {};
    std::size_t j = 0;
    for (; j + 4 <= w; j += 4) {
      for (int l = 0; l < 4; ++l) {
        const float* c = row + 3 * (j + static_cast<std::size_t>(l));
        lane[l][0] += static_cast<double>(c[0]);
        lane[l][1] += static_cast<double>(c[1]);
        lane[l][2] += static_cast<double>(c[2]);
      }
    }
    for (; j < w; ++j) {
      for (int k = 0; k < 3; ++k) lane[0][k] += static_cast<double>(row[3 * j + k]);
    }
    const double dw = polarCellSolidAngle(i, map.width, map.height);
    for (int k = 0; k < 3; ++k) {
      sum[k].add(((lane[0][k] + lane[1][k]) + (lane[2][k] + lane[3][k])) * dw);
    }
  }
  return {sum[0].value(), sum[1].value(), sum[2].value()};
}

PolarMap polarFromEquirect(const Image& equirect, int width, int height) {
  if (width < 1 || height < 1) return PolarMap(std::max(width, 0), std::max(height, 0));
  PolarMap out(width, height);
  if (equirect.empty()) return out;

  const Overlaps rows = rowOverlaps(height, equirect.height);
  const Overlaps cols = columnOverlaps(width, equirect.width);
  const std::size_t sw = static_cast<std::size_t>(equirect.width);
  std::vector<double> line(3 * sw);

  for (int i = 0; i < height; ++i) {
    // Pass 1, along theta: line(u) = Sum_v w_iv L(u, v).
    std::fill(line.begin(), line.end(), 0.0);
    for (std::size_t k = rows.begin[i]; k < rows.begin[i + 1]; ++k) {
      const double w = rows.weight[k];
      const float* src = equirect.pixel(0, rows.index[k]);
      for (std::size_t x = 0; x < 3 * sw; ++x) line[x] += w * static_cast<double>(src[x]);
    }
    // Pass 2, along phi: cell(j) = Sum_u w_ju line(u).
    for (int j = 0; j < width; ++j) {
      double acc[3] = {0.0, 0.0, 0.0};
      for (std::size_t k = cols.begin[j]; k < cols.begin[j + 1]; ++k) {
        const double w = cols.weight[k];
        const double* l = line.data() + 3 * static_cast<std::size_t>(cols.index[k]);
        acc[0] += w * l[0];
        acc[1] += w * l[1];
        acc[2] += w * l[2];
      }
      float* c = out.cell(j, i);
      // A weighted mean of finite floats is finite; the clamp only guards the last rounding.
      for (int ch = 0; ch < 3; ++ch) c[ch] = static_cast<float>(std::min(acc[ch], kFloatMax));
    }
  }
  return out;
}

PolarMap polarFromImage(const Image& image) {
  PolarMap out(std::max(image.width, 0), std::max(image.height, 0));
  std::copy_n(image.rgb.begin(), std::min(image.rgb.size(), out.rgb.size()), out.rgb.begin());
  return out;
}

}  // namespace ls
