// The per-frame dispatch (common/core/src/sample.cpp): LightSampler reuses its warp across
// frames and must give exactly what a fresh sampleLights gives, frame after frame; and its
// lights are where an independent, brute-force inversion of each method's CDFs puts them, with
// equal luminance.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/lights.h"
#include "ls/core/pattern.h"

namespace ls {
namespace {

PolarMap randomMap(int w, int h, unsigned seed, float scale) {
  PolarMap m(w, h);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  for (float& v : m.rgb) v = scale * U(rng) * U(rng);
  return m;
}

TEST(LightSampler, EqualsAFreshSampleEveryFrame) {
  const std::vector<PolarMap> frames{randomMap(360, 90, 1, 1.0f), randomMap(360, 90, 2, 5.0f),
                                     PolarMap(360, 90) /* black */, randomMap(72, 18, 3, 1e6f),
                                     randomMap(360, 90, 4, 1e-6f)};
  for (Method method : {Method::Havran, Method::Standard, Method::MedianCut}) {
    for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{72}, std::size_t{300}}) {
      SampleOptions o;
      o.method = method;
      o.count = n;
      LightSampler sampler(o);
      for (std::size_t k = 0; k < frames.size(); ++k) {
        const SampleResult a = sampler.sample(frames[k]);
        const SampleResult b = sampleLights(frames[k], o);
        ASSERT_EQ(a.lights.size(), b.lights.size()) << k;
        EXPECT_EQ(a.lights.direction, b.lights.direction) << methodName(method) << " " << k;
        EXPECT_EQ(a.lights.rgb, b.lights.rgb) << methodName(method) << " " << k;
        EXPECT_EQ(a.totalRgb, b.totalRgb);
      }
    }
  }
}

// --- An independent inverse transform --------------------------------------------------------
// Written from the conventions in DESIGN.md and the model descriptions in warp.h alone: linear
// scans and bisection in double, no guide tables, no blocked searches, nothing from warp.cpp.

constexpr double kPiD = 3.14159265358979323846;

struct BruteForce {
  int w = 0, h = 0;
  std::vector<double> y;  // cell luminance, negative / non-finite -> 0
  double lum(int j, int i) const { return y[static_cast<std::size_t>(i) * w + j]; }
  // s = 1 - cos theta at the upper edge of row i
  double ring(int i) const { return 1.0 - std::cos(kPiD * 0.5 * i / h); }

  explicit BruteForce(const PolarMap& m) : w(m.width), h(m.height) {
    for (int i = 0; i < h; ++i)
      for (int j = 0; j < w; ++j) {
        const float* c = m.cell(j, i);
        const double v = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        y.push_back(std::isfinite(v) && v > 0.0 ? v : 0.0);
      }
  }

  // Column j and fraction v within it such that sum_{j' < j} f + v f_j = u sum f.
  static std::pair<int, double> invertColumns(const std::vector<double>& f, double u) {
    double total = 0.0;
    for (double v : f) total += v;
    const double t = u * total;
    double acc = 0.0;
    int last = 0;
    for (int j = 0; j < static_cast<int>(f.size()); ++j) {
      if (f[j] <= 0.0) continue;
      last = j;
      if (t < acc + f[j]) return {j, (t - acc) / f[j]};
      acc += f[j];
    }
    return {last, 1.0};
  }

  static glm::dvec3 direction(double s, double phi) {
    const double sinTheta = std::sqrt(std::max(0.0, s * (2.0 - s)));
    return {sinTheta * std::cos(phi), sinTheta * std::sin(phi), 1.0 - s};
  }

  // Standard: the row from the marginal of cell masses (Y times solid angle), s uniform within
  // the row, the column from the row's luminance, phi uniform within the column.
  glm::dvec3 standard(const glm::dvec2& u) const {
    std::vector<double> rowMass(h);
    double total = 0.0;
    for (int i = 0; i < h; ++i) {
      double sum = 0.0;
      for (int j = 0; j < w; ++j) sum += lum(j, i);
      rowMass[i] = sum * (2.0 * kPiD / w) * (ring(i + 1) - ring(i));
      total += rowMass[i];
    }
    const auto [i, v] = invertColumns(rowMass, u.y);
    const double s = ring(i) + v * (ring(i + 1) - ring(i));
    std::vector<double> row(w);
    for (int j = 0; j < w; ++j) row[j] = lum(j, i);
    const auto [j, vx] = invertColumns(row, u.x);
    return direction(s, 2.0 * kPiD * (j + vx) / w);
  }

  // Havran: the concentric disc (Shirley-Chiu) gives u_s = r^2 and u_phi = alpha / 2pi; the
  // luminance is linear in s between the ring centres (constant before the first and after the
  // last); s inverts the marginal integral of that model by bisection, phi the blended row.
  int row(int k) const { return std::clamp(k - 1, 0, h - 1); }
  double knot(int k) const {
    if (k <= 0) return 0.0;
    if (k > h) return 1.0;
    return 0.5 * (ring(k - 1) + ring(k));
  }
  double rowSum(int i) const {
    double sum = 0.0;
    for (int j = 0; j < w; ++j) sum += lum(j, i);
    return sum * 2.0 * kPiD / w;
  }
  // Integral over [0, s] of the marginal density (the model integrated over phi).
  double marginal(double s) const {
    double p = 0.0;
    for (int k = 0; k <= h; ++k) {
      const double a = knot(k), b = knot(k + 1);
      if (s <= a) break;
      const double mA = rowSum(row(k)), mB = rowSum(row(k + 1));
      const double end = std::min(s, b);
      const double x = (end - a) / (b - a);
      p += (end - a) * (mA + 0.5 * (mB - mA) * x);  // the trapezoid up to end
    }
    return p;
  }
  glm::dvec3 havran(const glm::dvec2& u) const {
    const double a = 2.0 * u.x - 1.0, b = 2.0 * u.y - 1.0;
    double r = 0.0, alpha = 0.0;
    if (a != 0.0 || b != 0.0) {
      if (std::abs(a) >= std::abs(b)) {
        r = std::abs(a);
        alpha = kPiD / 4.0 * (b / a) + (a < 0.0 ? kPiD : 0.0);
      } else {
        r = std::abs(b);
        alpha = kPiD / 2.0 - kPiD / 4.0 * (a / b) + (b < 0.0 ? kPiD : 0.0);
      }
      if (alpha < 0.0) alpha += 2.0 * kPiD;
    }
    const double target = r * r * marginal(1.0);
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 200 && hi - lo > 1e-16; ++it) {
      const double mid = 0.5 * (lo + hi);
      (marginal(mid) < target ? lo : hi) = mid;
    }
    const double s = 0.5 * (lo + hi);
    int k = 0;
    while (k < h && s > knot(k + 1)) ++k;
    const double x = (s - knot(k)) / (knot(k + 1) - knot(k));
    std::vector<double> blend(w);
    for (int j = 0; j < w; ++j) blend[j] = (1.0 - x) * lum(j, row(k)) + x * lum(j, row(k + 1));
    const auto [j, v] = invertColumns(blend, alpha / (2.0 * kPiD));
    return direction(s, 2.0 * kPiD * (j + v) / w);
  }
};

double angleBetween(const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 c(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
  return std::atan2(std::sqrt(c.x * c.x + c.y * c.y + c.z * c.z),
                    a.x * b.x + a.y * b.y + a.z * b.z);
}

// LightSampler's lights against the brute-force inversion of the same pattern points, frame
// after frame (the sampler reuses its warp), for both inverse transforms: the same directions
// to float precision, every light of luminance Phi_Y / N, and Sum rgb the map's integral.
TEST(LightSampler, AgreesWithABruteForceInversion) {
  const std::vector<PolarMap> frames{testmaps::sunSky(1.0, 0.5, 0.08, 300.0, 72, 24),
                                     testmaps::skyGradient(90, 30),
                                     testmaps::randomMap(7, -1.0, 2.0, 0.3, 60, 20)};
  for (Method method : {Method::Havran, Method::Standard}) {
    SampleOptions o;
    o.method = method;
    o.count = 150;
    LightSampler sampler(o);
    const std::vector<glm::dvec2> u = generatePattern(o.pattern, o.count);
    for (std::size_t f = 0; f < frames.size(); ++f) {
      SCOPED_TRACE(std::string(methodName(method)) + " frame " + std::to_string(f));
      const PolarMap& map = frames[f];
      const SampleResult r = sampler.sample(map);
      ASSERT_EQ(r.lights.size(), o.count);
      const BruteForce bf(map);
      double worst = 0.0;
      for (std::size_t i = 0; i < o.count; ++i) {
        const glm::dvec3 expected = method == Method::Havran ? bf.havran(u[i]) : bf.standard(u[i]);
        worst = std::max(worst, angleBetween(glm::dvec3(r.lights.direction[i]), expected));
      }
      std::printf("%s frame %zu: largest angle %.3g rad\n", std::string(methodName(method)).c_str(),
                  f, worst);
      EXPECT_LT(worst, 5e-7) << "largest angle between the two paths (rad)";
      // Equal luminance Phi_Y / N, Phi_Y summed here from the cells and their solid angles.
      const glm::dvec3 total = testmaps::mapTotalRgb(map);
      const double phiY = 0.2126 * total.x + 0.7152 * total.y + 0.0722 * total.z;
      const double perLight = phiY / static_cast<double>(o.count);
      glm::dvec3 sum(0.0);
      for (std::size_t i = 0; i < o.count; ++i) {
        const glm::dvec3 c(r.lights.rgb[i]);
        EXPECT_NEAR(0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z, perLight, 1e-5 * perLight) << i;
        sum += c;
      }
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(sum[k], total[k], 1e-5 * total[k]);
    }
  }
}

// The brute force is itself a density model, not a copy of whatever LightSampler does: a map lit
// in one cell puts every direction in that cell (Havran: within one ring of it).
TEST(BruteForceInversion, HotCellPutsEveryLightInIt) {
  const PolarMap map = testmaps::hotCell(10, 5, 1e3, 36, 12);
  const BruteForce bf(map);
  for (const glm::dvec2& u : generatePattern(Pattern::Halton, 64)) {
    const Cell c = directionToPolarCell(bf.standard(u), 36, 12);
    EXPECT_EQ(c.j, 10);
    EXPECT_EQ(c.i, 5);
    const Cell hc = directionToPolarCell(bf.havran(u), 36, 12);
    EXPECT_EQ(hc.j, 10);
    EXPECT_LE(std::abs(hc.i - 5), 1);  // the model interpolates to the neighbouring centres
  }
}

}  // namespace
}  // namespace ls
