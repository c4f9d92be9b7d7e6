#include "ls/core/polar_map.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <cstddef>
#include <vector>

#include "ls/core/mapping.h"

namespace ls {

Result<PolarSize> parsePolarSize(std::string_view text) {
  const auto x = text.find_first_of("xX");
  if (x == std::string_view::npos) {
    return makeError(ErrorCode::kInvalidArgument,
                     "size '" + std::string(text) + "' is not WxH (e.g. 360x90)");
  }
  PolarSize s;
  const char* b = text.data();
  const auto r1 = std::from_chars(b, b + x, s.width);
  const auto r2 = std::from_chars(b + x + 1, b + text.size(), s.height);
  if (r1.ec != std::errc() || r1.ptr != b + x || r2.ec != std::errc() ||
      r2.ptr != b + text.size() || s.width < 1 || s.height < 1 || s.width > kMaxPolarSide ||
      s.height > kMaxPolarSide) {
    return makeError(ErrorCode::kInvalidArgument,
                     "size '" + std::string(text) + "' is not WxH with 1 <= W, H <= 16384");
  }
  return s;
}

std::string polarSizeName(PolarSize size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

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
/// Beside each weight, the overlap's integrals for the mean directions: along phi (columns)
/// a = integral of cos phi, b = of sin phi, c = the length; along theta (rows) a = integral of
/// sin^2 theta, b = of cos theta sin theta, c = of sin theta (the solid-angle factor).
struct Overlaps {
  std::vector<std::size_t> begin;
  std::vector<int> index;
  std::vector<double> weight;
  std::vector<double> a, b, c;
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
      const double lo = std::max(a, u / ws);
      const double hi = std::min(b, (u + 1) / ws);
      const double len = hi - lo;
      if (len <= 0.0) continue;
      o.index.push_back(u);
      o.weight.push_back(len);
      const double p = kTwoPi * lo, q = kTwoPi * hi;
      o.a.push_back(std::sin(q) - std::sin(p));
      o.b.push_back(std::cos(p) - std::cos(q));
      o.c.push_back(q - p);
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
      const double p = kPi * ta, q = kPi * tb;
      o.a.push_back(0.5 * (q - p) - 0.25 * (std::sin(2.0 * q) - std::sin(2.0 * p)));
      o.b.push_back(0.25 * (std::cos(2.0 * p) - std::cos(2.0 * q)));
      o.c.push_back(dw);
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

glm::dvec3 polarCellMeanDirection(int j, int i, int width, int height) {
  const double dt = kHalfPi / static_cast<double>(height);
  const double dp = kTwoPi / static_cast<double>(width);
  const double ta = i * dt, tb = (i + 1) * dt, pa = j * dp, pb = (j + 1) * dp;
  const double sin2 = 0.5 * (tb - ta) - 0.25 * (std::sin(2.0 * tb) - std::sin(2.0 * ta));
  const double cosSin = 0.25 * (std::cos(2.0 * ta) - std::cos(2.0 * tb));
  const double omega = dp * cosDifference(ta, tb);
  const glm::dvec3 integral(sin2 * (std::sin(pb) - std::sin(pa)),
                            sin2 * (std::cos(pa) - std::cos(pb)), cosSin * dp);
  return omega > 0.0 ? integral / omega : glm::dvec3(0.0, 0.0, 1.0);
}

void ensureMeanDirections(PolarMap& map) {
  if (map.hasMeanDirections()) return;
  map.meanDirection.resize(3 * map.cellCount());
  for (int i = 0; i < map.height; ++i) {
    for (int j = 0; j < map.width; ++j) {
      const glm::dvec3 m = polarCellMeanDirection(j, i, map.width, map.height);
      float* o = map.meanDirection.data() + 3 * (static_cast<std::size_t>(i) * map.width + j);
      o[0] = static_cast<float>(m.x);
      o[1] = static_cast<float>(m.y);
      o[2] = static_cast<float>(m.z);
    }
  }
}

glm::dvec3 cellMeanDirection(const PolarMap& map, int j, int i) {
  if (map.hasMeanDirections()) {
    const float* m = map.meanDirection.data() + 3 * (static_cast<std::size_t>(i) * map.width + j);
    if (std::isfinite(m[0]) && std::isfinite(m[1]) && std::isfinite(m[2])) {
      return {m[0], m[1], m[2]};
    }
  }
  return polarCellMeanDirection(j, i, map.width, map.height);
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

PolarMap polarFromEquirect(const Image& equirect, int width, int height, bool meanDirections) {
  if (width < 1 || height < 1) return PolarMap(std::max(width, 0), std::max(height, 0));
  PolarMap out(width, height);
  if (equirect.empty()) return out;

  const Overlaps rows = rowOverlaps(height, equirect.height);
  const Overlaps cols = columnOverlaps(width, equirect.width);
  const std::size_t sw = static_cast<std::size_t>(equirect.width);
  std::vector<double> line(3 * sw);
  // Mean directions: per source column the theta integrals of Y sin^2, Y cos sin and Y sin
  // (Y >= 0: the weights of a mean), then along phi the moments and Y's integral over the cell.
  std::vector<double> lineM(meanDirections ? 3 * sw : 0);
  if (meanDirections) out.meanDirection.resize(3 * out.cellCount());

  for (int i = 0; i < height; ++i) {
    // Pass 1, along theta: line(u) = Sum_v w_iv L(u, v).
    std::fill(line.begin(), line.end(), 0.0);
    std::fill(lineM.begin(), lineM.end(), 0.0);
    for (std::size_t k = rows.begin[i]; k < rows.begin[i + 1]; ++k) {
      const double w = rows.weight[k];
      const float* src = equirect.pixel(0, rows.index[k]);
      for (std::size_t x = 0; x < 3 * sw; ++x) line[x] += w * static_cast<double>(src[x]);
      if (!meanDirections) continue;
      const double ra = rows.a[k], rb = rows.b[k], rc = rows.c[k];
      for (std::size_t u = 0; u < sw; ++u) {
        const float* p = src + 3 * u;
        const double y = std::max(luminance(p[0], p[1], p[2]), 0.0);
        if (!(y > 0.0)) continue;  // also NaN
        lineM[3 * u] += ra * y;
        lineM[3 * u + 1] += rb * y;
        lineM[3 * u + 2] += rc * y;
      }
    }
    if (meanDirections) {
      for (int j = 0; j < width; ++j) {
        glm::dvec3 m(0.0);
        double mass = 0.0;
        for (std::size_t k = cols.begin[j]; k < cols.begin[j + 1]; ++k) {
          const double* l = lineM.data() + 3 * static_cast<std::size_t>(cols.index[k]);
          m += glm::dvec3(cols.a[k] * l[0], cols.b[k] * l[0], cols.c[k] * l[1]);
          mass += cols.c[k] * l[2];
        }
        const glm::dvec3 d = mass > 0.0 && std::isfinite(mass) && std::isfinite(m.x + m.y + m.z)
                                 ? m / mass
                                 : polarCellMeanDirection(j, i, width, height);
        float* o = out.meanDirection.data() + 3 * (static_cast<std::size_t>(i) * width + j);
        o[0] = static_cast<float>(d.x);
        o[1] = static_cast<float>(d.y);
        o[2] = static_cast<float>(d.z);
      }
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

void temperMap(const PolarMap& map, double exponent, PolarMap& out) {
  out.width = map.width;
  out.height = map.height;
  out.rgb.resize(map.rgb.size());
  out.meanDirection.clear();
  const std::size_t cells = map.rgb.size() / 3;
  const float* in = map.rgb.data();
  float* o = out.rgb.data();
  if (exponent == 0.75 || exponent == 0.5) {
    // The per-frame path (FrameProcessorOptions::cellSampleExponent): in float, without branches
    // (the compiler vectorises it), components cleaned first (negative or not finite: 0), Y^-1/4
    // or Y^-1/2 by square roots. Within float rounding of the double formula below.
    constexpr float kMax = std::numeric_limits<float>::max();
    const bool quarter = exponent == 0.75;
    for (std::size_t c = 0; c < cells; ++c) {
      const float* p = in + 3 * c;
      const float r = p[0] > 0.0f && p[0] <= kMax ? p[0] : 0.0f;
      const float g = p[1] > 0.0f && p[1] <= kMax ? p[1] : 0.0f;
      const float b = p[2] > 0.0f && p[2] <= kMax ? p[2] : 0.0f;
      const float y = 0.2126f * r + 0.7152f * g + 0.0722f * b;
      const float root = std::sqrt(y);
      const float scale = y > 0.0f && y <= kMax ? 1.0f / (quarter ? std::sqrt(root) : root) : 0.0f;
      o[3 * c] = r * scale;
      o[3 * c + 1] = g * scale;
      o[3 * c + 2] = b * scale;
    }
    return;
  }
  const auto scaleOf = [exponent](double y) {
    if (!(y > 0.0) || !std::isfinite(y)) return 0.0;
    if (exponent == 1.0) return 1.0;
    return std::pow(y, exponent - 1.0);
  };
  for (std::size_t c = 0; c < cells; ++c) {
    const float* p = in + 3 * c;
    const double s = scaleOf(luminance(p[0], p[1], p[2]));
    for (int k = 0; k < 3; ++k) {
      const double v = static_cast<double>(p[k]) * s;
      o[3 * c + static_cast<std::size_t>(k)] =
          std::isfinite(v) && v > 0.0 ? static_cast<float>(std::min(v, kFloatMax)) : 0.0f;
    }
  }
}

PolarMap polarFromImage(const Image& image) {
  PolarMap out(std::max(image.width, 0), std::max(image.height, 0));
  std::copy_n(image.rgb.begin(), std::min(image.rgb.size(), out.rgb.size()), out.rgb.begin());
  return out;
}

}  // namespace ls
