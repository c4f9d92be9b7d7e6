// Inverse transforms of a PolarMap (common/core/src/warp.cpp): round trips, pdf consistency and
// normalisation, chi-square goodness of fit, the luminance models, continuity, extremes.
#include "ls/core/warp.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/chi_square.h"
#include "core/max_jump.h"
#include "core/warp_test_maps.h"
#include "ls/core/mapping.h"

namespace ls {
namespace {

using testmaps::dirFromSPhi;
using testmaps::ringS;

// --- Chi-square (tests/core/chi_square.h) ---------------------------------------------------
using chisq::cellProbabilities;
using chisq::chiSquareP;
using chisq::chiSquareSurvival;
using testmaps::maxJump;

TEST(ChiSquare, SurvivalMatchesClosedForms) {
  for (double x : {0.1, 1.0, 3.0, 10.0, 40.0}) {
    EXPECT_NEAR(chiSquareSurvival(x, 2), std::exp(-0.5 * x), 1e-13) << x;  // Q(1, x/2)
    EXPECT_NEAR(chiSquareSurvival(x, 1), std::erfc(std::sqrt(0.5 * x)), 1e-13) << x;
    // dof 4: Q(2, y) = e^-y (1 + y)
    EXPECT_NEAR(chiSquareSurvival(x, 4), std::exp(-0.5 * x) * (1.0 + 0.5 * x), 1e-13) << x;
  }
  // Tabulated 1% critical value for 100 degrees of freedom.
  EXPECT_NEAR(chiSquareSurvival(135.807, 100), 0.01, 1e-4);
}

// --- Test points -----------------------------------------------------------------------------
std::vector<glm::dvec2> squarePoints() {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec2> pts;
  for (int i = 0; i < 1500; ++i) pts.push_back({U(rng), U(rng)});
  for (double e : {1e-7, 1e-5, 1e-3}) {
    // Havran: pole at the centre, horizon on the edges, seam (alpha = 0) on the right half-axis.
    pts.push_back({0.5 + e, 0.5});
    pts.push_back({0.5 - e, 0.5 + e});
    pts.push_back({1.0 - e, 0.5 + e});
    pts.push_back({1.0 - e, 0.5 - e});
    pts.push_back({0.7, 0.5 + e});
    pts.push_back({0.7, 0.5 - e});
    pts.push_back({e, 0.3});
    pts.push_back({0.3, 1.0 - e});
    // Standard: pole at u.y = 0, horizon at u.y = 1, seam at u.x = 0 and 1.
    pts.push_back({0.4, e});
    pts.push_back({0.4, 1.0 - e});
    pts.push_back({e, 0.6});
    pts.push_back({1.0 - e, 0.6});
  }
  return pts;
}

std::vector<glm::dvec3> hemispherePoints() {
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec3> dirs;
  for (int i = 0; i < 1500; ++i) dirs.push_back(squareToUniformHemisphere({U(rng), U(rng)}));
  for (double e : {1e-7, 1e-5, 1e-3}) {
    dirs.push_back(sphericalToDirection(1.3, e));                  // pole
    dirs.push_back(sphericalToDirection(4.0, kHalfPi - e));        // horizon
    dirs.push_back(sphericalToDirection(e, 0.8));                  // seam, phi = 0+
    dirs.push_back(sphericalToDirection(kTwoPi - e, 0.8));         // seam, phi = 2pi-
    dirs.push_back(sphericalToDirection(kTwoPi - e, kHalfPi - e)); // seam at the horizon
  }
  dirs.push_back({0.0, 0.0, 1.0});
  dirs.push_back({1.0, 0.0, 0.0});
  dirs.push_back({0.0, -1.0, 0.0});
  return dirs;
}

// Maps with no zero cell, of moderate dynamic range (round trips are well conditioned).
std::vector<PolarMap> smoothMaps() {
  std::vector<PolarMap> maps;
  maps.push_back(testmaps::skyGradient());
  maps.push_back(testmaps::sunSky(2.0, 0.6, 0.03, 1e3));
  maps.push_back(testmaps::randomMap(11, -2.0, 2.0));
  maps.push_back(testmaps::randomMap(13, -1.0, 1.0, 0.3, 48, 24));
  return maps;
}

template <class Warp>
class WarpTest : public ::testing::Test {};
using WarpTypes = ::testing::Types<StandardWarp, HavranWarp>;
TYPED_TEST_SUITE(WarpTest, WarpTypes);

TYPED_TEST(WarpTest, SquareToDirectionToSquareIsIdentity) {
  for (const PolarMap& map : smoothMaps()) {
    const TypeParam warp(map);
    ASSERT_TRUE(warp.valid());
    for (const glm::dvec2& u : squarePoints()) {
      const WarpSample ws = warp.sample(u);
      const glm::dvec2 back = warp.invert(ws.direction);
      EXPECT_NEAR(back.x, u.x, 1e-5) << map.width << " u " << u.x << " " << u.y;
      EXPECT_NEAR(back.y, u.y, 1e-5) << map.width << " u " << u.x << " " << u.y;
    }
  }
}

TYPED_TEST(WarpTest, DirectionToSquareToDirectionIsIdentity) {
  for (const PolarMap& map : smoothMaps()) {
    const TypeParam warp(map);
    for (const glm::dvec3& w : hemispherePoints()) {
      const glm::dvec2 u = warp.invert(w);
      ASSERT_GE(u.x, 0.0);
      ASSERT_LE(u.x, 1.0);
      ASSERT_GE(u.y, 0.0);
      ASSERT_LE(u.y, 1.0);
      const glm::dvec3 back = warp.sample(u).direction;
      EXPECT_LT(glm::length(back - w), 1e-5) << w.x << " " << w.y << " " << w.z;
    }
  }
}

// Every sample is a unit upper-hemisphere direction whose reported pdf is pdf(direction) > 0,
// also on a map spanning 1e-8..1e8, on sparse maps and for u on the square's boundary.
TYPED_TEST(WarpTest, PdfOfSampleMatchesSamplePdf) {
  std::vector<PolarMap> maps = smoothMaps();
  maps.push_back(testmaps::randomMap(12, -8.0, 8.0));
  maps.push_back(testmaps::hotCell(100, 40));
  maps.push_back(testmaps::hotCell(0, 89, 1e3));
  const std::vector<glm::dvec2> pts = squarePoints();
  std::vector<glm::dvec2> edges;  // u on the square's boundary: on the pole or the seam
  for (double a : {0.0, 0.25, 0.5, 1.0})
    for (double b : {0.0, 0.5, 1.0}) edges.push_back({a, b});
  for (const PolarMap& map : maps) {
    const TypeParam warp(map);
    for (const glm::dvec2& u : pts) {
      const WarpSample ws = warp.sample(u);
      ASSERT_TRUE(std::isfinite(ws.pdf));
      ASSERT_NEAR(glm::length(ws.direction), 1.0, 1e-12);
      ASSERT_GE(ws.direction.z, 0.0);
      EXPECT_GT(ws.pdf, 0.0) << u.x << " " << u.y;
      // 1e-6: where a black region ends, f ~ a is tiny and a = (s - t_k) / dt loses digits
      // when recomputed from the double direction.
      EXPECT_NEAR(warp.pdf(ws.direction), ws.pdf, 1e-6 * ws.pdf) << u.x << " " << u.y;
    }
    // There the direction does not tell the cell (phi = 0 = 2pi, or the pole), and the pdf may be
    // 0 where the sample is the end of a black region (Havran's u = centre on a black zenith).
    for (const glm::dvec2& u : edges) {
      const WarpSample ws = warp.sample(u);
      ASSERT_TRUE(std::isfinite(ws.pdf));
      ASSERT_GE(ws.pdf, 0.0);
      ASSERT_NEAR(glm::length(ws.direction), 1.0, 1e-12);
      ASSERT_GE(ws.direction.z, 0.0);
    }
  }
}

TYPED_TEST(WarpTest, PdfIntegratesToOne) {
  std::vector<PolarMap> maps = smoothMaps();
  maps.push_back(testmaps::randomMap(12, -8.0, 8.0));
  maps.push_back(testmaps::hotCell(7, 0));
  maps.push_back(testmaps::hotCell(359, 89));
  for (const PolarMap& map : maps) {
    const TypeParam warp(map);
    double sum = 0.0;
    for (double p : cellProbabilities(warp, map.width, map.height)) sum += p;
    EXPECT_NEAR(sum, 1.0, 1e-10) << map.width << "x" << map.height;
  }
}

// 200k samples against the pdf's bin probabilities, on maps including a small sun.
TYPED_TEST(WarpTest, ChiSquareGoodnessOfFit) {
  struct Case {
    PolarMap map;
    int binCols, binRows;
  };
  std::vector<Case> cases;
  cases.push_back({testmaps::skyGradient(), 24, 15});
  cases.push_back({testmaps::sunSky(2.0, 0.6, 0.03, 1e3), 24, 15});
  cases.push_back({testmaps::sunSky(5.0, 1.45, 0.05, 1e4), 24, 15});
  cases.push_back({testmaps::randomMap(11, -2.0, 2.0), 24, 15});
  cases.push_back({testmaps::randomMap(13, -1.0, 1.0, 0.3, 48, 24), 24, 12});
  std::uint64_t seed = 100;
  for (const Case& c : cases) {
    const TypeParam warp(c.map);
    const double p = chiSquareP(warp, warp, c.map, c.binCols, c.binRows, 200000, seed++);
    std::printf("chi-square case %d (%dx%d): p = %.4f\n", static_cast<int>(seed - 101),
                c.map.width, c.map.height, p);
    EXPECT_GT(p, 0.01) << c.map.width << "x" << c.map.height << " case " << seed - 101;
  }
}

// The goodness-of-fit test can fail: HavranWarp moves part of a bright row's power into the
// neighbouring rows (its linear model), which StandardWarp's pdf does not; with the bright row
// at the edge of a bin that moves probability between bins.
TEST(ChiSquare, RejectsTheOtherWarpsPdf) {
  PolarMap map = testmaps::skyGradient();
  for (int j = 100; j < 104; ++j) testmaps::setCell(map, j, 29, glm::dvec3(1e3));
  const HavranWarp havran(map);
  const StandardWarp standard(map);
  EXPECT_LT(chiSquareP(havran, standard, map, 24, 15, 200000, 5), 1e-6);
  EXPECT_LT(chiSquareP(standard, havran, map, 24, 15, 200000, 6), 1e-6);
}

// --- The luminance models ---------------------------------------------------------------------

TEST(StandardWarp, PdfIsCellLuminanceOverTotal) {
  const PolarMap map = testmaps::randomMap(21, -8.0, 8.0);
  const StandardWarp warp(map);
  const glm::dvec3 total = testmaps::mapTotalRgb(map);
  EXPECT_NEAR(warp.totalLuminance(), luminance(total.x, total.y, total.z),
              1e-12 * warp.totalLuminance());
  for (int i = 0; i < map.height; i += 7)
    for (int j = 0; j < map.width; j += 11) {
      const float* c = map.cell(j, i);
      const double y = luminance(c[0], c[1], c[2]);
      const glm::dvec3 w = polarToDirection({j + 0.5, i + 0.5}, map.width, map.height);
      EXPECT_NEAR(warp.pdf(w) * warp.totalLuminance(), y, 1e-12 * y);
      const glm::dvec3 rgb = warp.radiance(w);
      EXPECT_EQ(rgb, glm::dvec3(c[0], c[1], c[2]));
    }
}

// Havran's model: f(s, phi) linear in s between ring centres, constant beyond the first and
// last centre; total is the trapezoid sum of the knot masses.
TEST(HavranWarp, PdfIsTheInterpolatedModel) {
  const int w = 36, h = 12;
  const PolarMap map = testmaps::randomMap(22, -3.0, 3.0, 0.3, w, h);
  const HavranWarp warp(map);
  auto Y = [&](int j, int i) {
    const float* c = map.cell(j, i);
    return luminance(c[0], c[1], c[2]);
  };
  std::vector<double> knots{0.0}, mass;
  for (int i = 0; i < h; ++i) knots.push_back(0.5 * (ringS(i, h) + ringS(i + 1, h)));
  knots.push_back(1.0);
  for (int k = 0; k < h + 2; ++k) {
    double m = 0.0;
    for (int j = 0; j < w; ++j) m += Y(j, std::clamp(k - 1, 0, h - 1));
    mass.push_back(m * kTwoPi / w);
  }
  double total = 0.0;
  for (int k = 0; k + 1 < h + 2; ++k) total += 0.5 * (knots[k + 1] - knots[k]) * (mass[k] + mass[k + 1]);
  EXPECT_NEAR(warp.totalLuminance(), total, 1e-12 * total);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int n = 0; n < 2000; ++n) {
    const double s = U(rng), phi = kTwoPi * U(rng);
    const int j = std::min(w - 1, static_cast<int>(phi / kTwoPi * w));
    int k = 0;
    while (k + 1 < h + 1 && knots[k + 1] <= s) ++k;
    const double a = (s - knots[k]) / (knots[k + 1] - knots[k]);
    const int ra = std::clamp(k - 1, 0, h - 1), rb = std::clamp(k, 0, h - 1);
    const double f = (1.0 - a) * Y(j, ra) + a * Y(j, rb);
    EXPECT_NEAR(warp.pdf(dirFromSPhi(s, phi)) * total, f, 1e-9 * f) << s << " " << phi;
    const float* ca = map.cell(j, ra);
    const float* cb = map.cell(j, rb);
    const glm::dvec3 rgb = warp.radiance(dirFromSPhi(s, phi));
    for (int c = 0; c < 3; ++c) {
      const double va = ca[c], vb = cb[c];
      EXPECT_NEAR(rgb[c], (1.0 - a) * va + a * vb, 1e-9 * (va + vb));
    }
  }
}

TEST(HavranWarp, UniformMapIsTheConcentricMapping) {
  for (auto [w, h] : {std::pair{360, 90}, std::pair{7, 5}, std::pair{1, 1}}) {
    const PolarMap map = testmaps::uniformMap(w, h, glm::dvec3(3.0));
    const HavranWarp warp(map);
    ASSERT_TRUE(warp.valid());
    for (const glm::dvec2& u : squarePoints()) {
      const WarpSample ws = warp.sample(u);
      const glm::dvec3 ref = squareToUniformHemisphere(u);
      EXPECT_LT(glm::length(ws.direction - ref), 1e-12) << w << " " << u.x << " " << u.y;
      EXPECT_NEAR(ws.pdf, 1.0 / kTwoPi, 1e-12);
      const glm::dvec2 back = warp.invert(ref);
      const glm::dvec2 refBack = uniformHemisphereToSquare(ref);
      EXPECT_NEAR(back.x, refBack.x, 1e-12);
      EXPECT_NEAR(back.y, refBack.y, 1e-12);
    }
  }
}

TEST(StandardWarp, UniformMapHasUniformPdf) {
  for (auto [w, h] : {std::pair{360, 90}, std::pair{1, 1}}) {
    const StandardWarp warp(testmaps::uniformMap(w, h));
    for (const glm::dvec2& u : squarePoints()) EXPECT_NEAR(warp.sample(u).pdf, 1.0 / kTwoPi, 1e-12);
  }
  // And u.y is then exactly 1 - cos theta (uniform in solid angle over rows).
  const PolarMap map = testmaps::uniformMap(360, 90);
  const StandardWarp warp(map);
  for (double uy : {0.0, 0.1, 0.5, 0.99, 1.0})
    EXPECT_NEAR(warp.sample({0.3, uy}).direction.z, 1.0 - uy, 1e-12);
}

// --- Continuity --------------------------------------------------------------------------------

// The largest angular jump between neighbouring points of an (h+1)^2 grid on the square, for
// h = 32 .. 256: it shrinks with the grid step for HavranWarp (continuous wherever the map has
// no black region), not for StandardWarp (each row has its own conditional, so the mapping jumps
// where u.y crosses a row boundary). The rate depends on the map: the conditional's slope in s
// grows with the contrast between neighbouring rings, so a 360 x 90 map with a sun converges
// only once the grid step is well below a ring (printed only, up to h = 1024).
struct JumpRow {
  int h;
  double havran, standard;
};
std::vector<JumpRow> jumpTable(const char* name, const PolarMap& map, std::vector<int> steps) {
  const HavranWarp havran(map);
  const StandardWarp standard(map);
  std::printf("%s (%dx%d)\n  grid h   max jump havran (rad)   max jump standard (rad)\n", name,
              map.width, map.height);
  std::vector<JumpRow> rows;
  for (int n : steps) {
    rows.push_back({n, maxJump(havran, n), maxJump(standard, n)});
    std::printf("  1/%-5d  %.5f                 %.5f\n", n, rows.back().havran,
                rows.back().standard);
  }
  return rows;
}

TEST(Continuity, HavranJumpsShrinkStandardJumpsDoNot) {
  // Coarse random map (luminance 10^-0.5 .. 10^0.5, independent per cell).
  const auto coarse = jumpTable("random", testmaps::randomMap(5, -0.5, 0.5, 0.3, 24, 8),
                                {32, 64, 128, 256});
  for (std::size_t k = 1; k < coarse.size(); ++k)
    EXPECT_LT(coarse[k].havran, 0.85 * coarse[k - 1].havran) << coarse[k].h;
  EXPECT_LT(coarse.back().havran, 0.25);
  EXPECT_GT(coarse.back().standard, 0.8 * coarse.front().standard);  // does not shrink
  EXPECT_GT(coarse.back().standard, 4.0 * coarse.back().havran);
  // A smooth sky: Havran's jump halves with the step (Lipschitz).
  const auto sky = jumpTable("sky gradient", testmaps::skyGradient(), {32, 64, 128, 256});
  for (std::size_t k = 1; k < sky.size(); ++k)
    EXPECT_LT(sky[k].havran, 0.6 * sky[k - 1].havran) << sky[k].h;
  EXPECT_LT(sky.back().havran, 0.03);
  EXPECT_GT(sky.back().standard, 3.0 * sky.back().havran);
  // A sun 50x the sky, 0.05 rad radius, on the full-size map.
  jumpTable("sun sky", testmaps::sunSky(2.0, 0.6, 0.05, 50.0), {32, 64, 128, 256, 512, 1024});
}

// --- CDFs on extreme maps ------------------------------------------------------------------------

// On a map spanning 1e-8..1e8 the inverse is monotone in theta (marginal CDF) and in phi within
// a row (Standard's conditional), and reaches exactly 0 and 1 at the pole and the horizon.
TEST(StandardWarp, CdfsMonotoneAndEndAtOne) {
  const PolarMap map = testmaps::randomMap(31, -8.0, 8.0);
  const StandardWarp warp(map);
  for (double phi : {0.1, 2.0, 5.5}) {
    double prev = -1.0;
    for (int k = 0; k <= 900; ++k) {
      const double uy = warp.invert(sphericalToDirection(phi, kHalfPi * k / 900.0)).y;
      EXPECT_GE(uy, prev);
      prev = uy;
    }
    EXPECT_EQ(warp.invert(sphericalToDirection(phi, kHalfPi)).y, 1.0);
    EXPECT_EQ(warp.invert({0.0, 0.0, 1.0}).y, 0.0);
  }
  for (int i : {0, 45, 89}) {
    const double theta = kHalfPi * (i + 0.5) / 90.0;
    double prev = -1.0;
    for (int k = 0; k < 3600; ++k) {
      const double ux = warp.invert(sphericalToDirection(kTwoPi * k / 3600.0, theta)).x;
      EXPECT_GE(ux, prev);
      prev = ux;
    }
    EXPECT_NEAR(warp.invert(sphericalToDirection(kTwoPi - 1e-12, theta)).x, 1.0, 1e-12);
  }
}

TEST(HavranWarp, CdfsMonotoneAndEndAtOne) {
  const PolarMap map = testmaps::randomMap(32, -8.0, 8.0);
  const HavranWarp warp(map);
  auto discOf = [&](const glm::dvec3& w) { return squareToConcentricDisc(warp.invert(w)); };
  for (double phi : {0.1, 2.0, 5.5}) {
    double prev = -1.0;
    for (int k = 0; k <= 900; ++k) {
      const double us = discOf(sphericalToDirection(phi, kHalfPi * k / 900.0)).r;
      EXPECT_GE(us, prev - 1e-15);
      prev = us;
    }
    EXPECT_NEAR(discOf(sphericalToDirection(phi, kHalfPi)).r, 1.0, 1e-15);
    EXPECT_NEAR(discOf({0.0, 0.0, 1.0}).r, 0.0, 1e-15);
  }
  for (double theta : {0.3, 0.9, 1.5}) {
    double prev = -1.0;
    for (int k = 1; k < 3600; ++k) {
      const double alpha = discOf(sphericalToDirection(kTwoPi * k / 3600.0, theta)).alpha;
      EXPECT_GE(alpha, prev - 1e-12);
      prev = alpha;
    }
  }
}

// A single hot cell on a black map (zenith, horizon, seam): every sample lies in it (Standard)
// or within one ring of it in the same column (Havran's interpolation reaches the next centre).
TYPED_TEST(WarpTest, HotCellSamplesStayInTheCell) {
  const int w = kDefaultPolarWidth, h = kDefaultPolarHeight;
  for (auto [j0, i0] : {std::pair{17, 0}, std::pair{200, h - 1}, std::pair{0, 40},
                        std::pair{w - 1, 40}, std::pair{0, h - 1}}) {
    const PolarMap map = testmaps::hotCell(j0, i0);
    const TypeParam warp(map);
    ASSERT_TRUE(warp.valid());
    std::mt19937_64 rng(41);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    int maxDi = 0;
    for (int n = 0; n < 5000; ++n) {
      const WarpSample ws = warp.sample({U(rng), U(rng)});
      const Cell c = directionToPolarCell(ws.direction, w, h);
      const int dj = std::min(std::abs(c.j - j0), w - std::abs(c.j - j0));
      EXPECT_LE(dj, 1);
      maxDi = std::max(maxDi, std::abs(c.i - i0));
      ASSERT_GT(ws.pdf, 0.0);
    }
    EXPECT_LE(maxDi, 1) << j0 << " " << i0;
  }
}

// --- Degenerate maps -------------------------------------------------------------------------------

TYPED_TEST(WarpTest, BlackMapIsUniform) {
  PolarMap nanMap(36, 9);
  for (std::size_t k = 0; k < nanMap.rgb.size(); ++k)
    nanMap.rgb[k] = (k % 3 == 0) ? std::numeric_limits<float>::quiet_NaN() : -1.0f;
  for (const PolarMap& map : {PolarMap(360, 90), PolarMap(1, 1), nanMap}) {
    const TypeParam warp(map);
    EXPECT_FALSE(warp.valid());
    EXPECT_EQ(warp.totalLuminance(), 0.0);
    for (const glm::dvec2& u : squarePoints()) {
      const WarpSample ws = warp.sample(u);
      EXPECT_LT(glm::length(ws.direction - squareToUniformHemisphere(u)), 1e-15);
      EXPECT_EQ(ws.pdf, 1.0 / kTwoPi);
      EXPECT_EQ(warp.pdf(ws.direction), 1.0 / kTwoPi);
      const glm::dvec2 back = warp.invert(ws.direction);
      const glm::dvec2 ref = uniformHemisphereToSquare(ws.direction);
      EXPECT_EQ(back.x, ref.x);
      EXPECT_EQ(back.y, ref.y);
    }
  }
}

// NaN, infinite and negative cells count as black: never sampled, no NaN anywhere.
TYPED_TEST(WarpTest, BadCellsCountAsBlack) {
  PolarMap map = testmaps::skyGradient(36, 18);
  const float inf = std::numeric_limits<float>::infinity();
  const float bad[] = {std::numeric_limits<float>::quiet_NaN(), inf, -inf, -5.0f};
  for (int i = 0; i < 18; ++i)
    for (int j = 0; j < 36; j += 2) {
      float* c = map.cell(j, i);
      c[(i + j) % 3] = bad[(i + j / 2) % 4];
    }
  const TypeParam warp(map);
  ASSERT_TRUE(warp.valid());
  ASSERT_TRUE(std::isfinite(warp.totalLuminance()));
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int n = 0; n < 5000; ++n) {
    glm::dvec3 rgb;
    const WarpSample ws = warp.sample({U(rng), U(rng)}, rgb);
    ASSERT_TRUE(std::isfinite(ws.pdf));
    ASSERT_GT(ws.pdf, 0.0);
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(std::isfinite(rgb[c]));
      ASSERT_GE(rgb[c], 0.0);
    }
  }
}

TYPED_TEST(WarpTest, OneByOneMapIsUniform) {
  const PolarMap map = testmaps::uniformMap(1, 1, glm::dvec3(2.0, 1.0, 0.5));
  const TypeParam warp(map);
  ASSERT_TRUE(warp.valid());
  for (const glm::dvec2& u : squarePoints()) {
    const WarpSample ws = warp.sample(u);
    EXPECT_NEAR(ws.pdf, 1.0 / kTwoPi, 1e-12);
    const glm::dvec2 back = warp.invert(ws.direction);
    EXPECT_NEAR(back.x, u.x, 1e-9);
    EXPECT_NEAR(back.y, u.y, 1e-9);
    EXPECT_EQ(warp.radiance(ws.direction), glm::dvec3(2.0, 1.0, 0.5));
  }
}

// rebuild() for another map (other size, black, back) gives exactly what a fresh warp gives.
TYPED_TEST(WarpTest, RebuildEqualsFreshWarp) {
  const PolarMap a = testmaps::sunSky(2.0, 0.6, 0.03, 1e3);
  const PolarMap b = testmaps::randomMap(71, -3.0, 3.0, 0.3, 48, 24);
  const PolarMap black(360, 90);
  TypeParam warp(a);
  for (const PolarMap* m : {&b, &black, &a, &b}) {
    warp.rebuild(*m);
    const TypeParam fresh(*m);
    EXPECT_EQ(warp.valid(), fresh.valid());
    EXPECT_EQ(warp.totalLuminance(), fresh.totalLuminance());
    for (const glm::dvec2& u : squarePoints()) {
      const WarpSample x = warp.sample(u), y = fresh.sample(u);
      ASSERT_EQ(x.direction, y.direction);
      ASSERT_EQ(x.pdf, y.pdf);
    }
  }
}

// A 4096 x 2048 polar map: builds, samples consistently, round-trips (few samples).
TYPED_TEST(WarpTest, LargeMap) {
  const PolarMap map = testmaps::randomMap(51, -1.0, 1.0, 0.3, 4096, 2048);
  const TypeParam warp(map);
  ASSERT_TRUE(warp.valid());
  std::mt19937_64 rng(52);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int n = 0; n < 500; ++n) {
    const glm::dvec2 u{U(rng), U(rng)};
    const WarpSample ws = warp.sample(u);
    EXPECT_NEAR(warp.pdf(ws.direction), ws.pdf, 1e-9 * ws.pdf);
    const glm::dvec2 back = warp.invert(ws.direction);
    EXPECT_NEAR(back.x, u.x, 1e-5);
    EXPECT_NEAR(back.y, u.y, 1e-5);
  }
}

TEST(Method, NamesRoundTrip) {
  for (Method m : {Method::Havran, Method::Standard, Method::MedianCut})
    EXPECT_EQ(parseMethod(methodName(m)), m);
  EXPECT_EQ(methodName(Method::Havran), "havran");
  EXPECT_EQ(methodName(Method::Standard), "standard");
  EXPECT_EQ(methodName(Method::MedianCut), "median-cut");
  EXPECT_FALSE(parseMethod("Havran").has_value());
  EXPECT_FALSE(parseMethod("").has_value());
  EXPECT_FALSE(parseMethod("median_cut").has_value());
}

}  // namespace
}  // namespace ls
