// Cell solid angles, power and area-weighted resampling (common/core/src/polar_map.cpp).
#include "ls/core/polar_map.h"

#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"

namespace ls {
namespace {

using Real = long double;
constexpr Real kPiL = 3.141592653589793238462643383279502884L;

/// A W x H image with every channel log-uniform in [lo, hi].
Image randomImage(int w, int h, double lo, double hi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(std::log(lo), std::log(hi));
  Image img{w, h, std::vector<float>(3 * static_cast<std::size_t>(w) * h)};
  for (float& v : img.rgb) v = static_cast<float>(std::exp(U(rng)));
  return img;
}

Image constantImage(int w, int h, float r, float g, float b) {
  Image img{w, h, std::vector<float>(3 * static_cast<std::size_t>(w) * h)};
  for (std::size_t k = 0; k < img.rgb.size(); k += 3) {
    img.rgb[k] = r;
    img.rgb[k + 1] = g;
    img.rgb[k + 2] = b;
  }
  return img;
}

/// Solid angle of source pixel row v above the horizon, per pixel, in long double:
/// (2pi/W)(cos ta - cos min(tb, pi/2)), an independent quadrature of the equirect map.
Real equirectUpperPixelSolidAngle(int v, int w, int h) {
  const Real ta = kPiL * v / h;
  const Real tb = std::min(kPiL * (v + 1) / h, kPiL / 2);
  if (tb <= ta) return 0;
  return (2 * kPiL / w) * (std::cos(ta) - std::cos(tb));
}

/// Integral of L over the upper hemisphere of an equirect map, per channel.
std::vector<Real> equirectUpperPower(const Image& img) {
  std::vector<Real> p(3, 0);
  for (int v = 0; v < img.height; ++v) {
    const Real dw = equirectUpperPixelSolidAngle(v, img.width, img.height);
    if (dw == 0) continue;
    for (int u = 0; u < img.width; ++u) {
      for (int c = 0; c < 3; ++c) p[c] += static_cast<Real>(img.pixel(u, v)[c]) * dw;
    }
  }
  return p;
}

/// Overlap length of [a0, a1) and [b0, b1).
Real overlap(Real a0, Real a1, Real b0, Real b1) {
  return std::max<Real>(0, std::min(a1, b1) - std::max(a0, b0));
}

TEST(PolarMap, CellSolidAnglesSumToTwoPi) {
  for (auto [w, h] : {std::pair{1, 1}, {360, 90}, {720, 180}, {7, 3}, {1, 1000}}) {
    Real sum = 0;
    for (int i = 0; i < h; ++i) {
      const double dw = polarCellSolidAngle(i, w, h);
      // Against the direct formula (2pi/W)(cos theta_i - cos theta_i+1) in long double.
      const Real direct = (2 * kPiL / w) *
                          (std::cos(kPiL / 2 * i / h) - std::cos(kPiL / 2 * (i + 1) / h));
      // Double pi rounds the cell edges by ~1e-16 rad: 1e-12 relative covers that, no more.
      EXPECT_NEAR(dw, static_cast<double>(direct), 1e-12 * static_cast<double>(direct));
      EXPECT_GT(dw, 0.0);
      sum += static_cast<Real>(dw) * w;
    }
    EXPECT_NEAR(static_cast<double>(sum), kTwoPi, 1e-13) << w << "x" << h;
  }
}

TEST(PolarMap, TotalPowerOfConstantMapIsTwoPiL) {
  PolarMap m(360, 90);
  for (std::size_t k = 0; k < m.rgb.size(); k += 3) {
    m.rgb[k] = 1.0f;
    m.rgb[k + 1] = 2.0f;
    m.rgb[k + 2] = 0.5f;
  }
  const glm::dvec3 p = totalPower(m);
  EXPECT_NEAR(p.x, kTwoPi, 1e-12);
  EXPECT_NEAR(p.y, 2.0 * kTwoPi, 1e-12);
  EXPECT_NEAR(p.z, 0.5 * kTwoPi, 1e-12);
  EXPECT_EQ(totalPower(PolarMap(360, 90)), glm::dvec3(0.0));
}

TEST(PolarMap, TotalPowerKeepsDynamicRange) {
  // One cell at 1e8 and the rest between 1e-8 and 1e-6: the small cells must still count.
  const Image img = randomImage(360, 90, 1e-8, 1e-6, 3);
  PolarMap m = polarFromImage(img);
  m.cell(100, 10)[1] = 1e8f;
  std::vector<Real> ref(3, 0);
  for (int i = 0; i < m.height; ++i) {
    const Real dw = (2 * kPiL / m.width) *
                    (std::cos(kPiL / 2 * i / m.height) - std::cos(kPiL / 2 * (i + 1) / m.height));
    for (int j = 0; j < m.width; ++j) {
      for (int c = 0; c < 3; ++c) ref[c] += static_cast<Real>(m.cell(j, i)[c]) * dw;
    }
  }
  const glm::dvec3 p = totalPower(m);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(p[c], static_cast<double>(ref[c]), 1e-13 * static_cast<double>(ref[c])) << c;
  }
  // The small part of the green channel is ~1e-10 of the total: a float accumulator would
  // drop it entirely; double sums keep it to 1e-5 (~1e-6 is double's limit here).
  m.cell(100, 10)[1] = 0.0f;
  const double small = totalPower(m).y;
  m.cell(100, 10)[1] = 1e8f;
  const double hot = 1e8 * polarCellSolidAngle(10, 360, 90);
  EXPECT_NEAR(totalPower(m).y - hot, small, 1e-5 * small);
}

// Power of the upper hemisphere survives resampling, for down- and up-sampling.
TEST(PolarMap, ResamplingPreservesPower) {
  struct Case {
    int sw, sh, w, h;
  };
  const Case cases[] = {{512, 256, 360, 90}, {4096, 2048, 360, 90}, {7, 3, 360, 90},
                        {1, 1, 360, 90},     {1, 1, 1, 1},          {513, 255, 720, 180},
                        {360, 180, 1, 1},    {2, 1, 3, 2},          {1000, 7, 360, 90}};
  std::uint64_t seed = 11;
  for (const Case& c : cases) {
    const Image img = randomImage(c.sw, c.sh, 1e-8, 1e8, seed++);
    const PolarMap m = polarFromEquirect(img, c.w, c.h);
    ASSERT_EQ(m.width, c.w);
    ASSERT_EQ(m.height, c.h);
    ASSERT_EQ(m.rgb.size(), 3u * c.w * c.h);
    const std::vector<Real> ref = equirectUpperPower(img);
    const glm::dvec3 p = totalPower(m);
    for (int ch = 0; ch < 3; ++ch) {
      const double r = static_cast<double>(ref[ch]);
      // Float output cells round by 6e-8 relative; nothing else may be lost.
      EXPECT_NEAR(p[ch], r, 2e-7 * r) << c.sw << "x" << c.sh << " -> " << c.w << "x" << c.h;
    }
    for (float v : m.rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f);
  }
}

TEST(PolarMap, ConstantMapStaysConstant) {
  for (auto [sw, sh] : {std::pair{512, 256}, {1, 1}, {7, 3}, {4096, 2048}, {333, 111}}) {
    const Image img = constantImage(sw, sh, 1.5f, 3e7f, 2e-8f);
    for (auto [w, h] : {std::pair{360, 90}, {1, 1}, {720, 180}}) {
      const PolarMap m = polarFromEquirect(img, w, h);
      for (std::size_t k = 0; k < m.rgb.size(); k += 3) {
        ASSERT_NEAR(m.rgb[k], 1.5f, 1.5e-7f) << sw << "x" << sh << " -> " << w << "x" << h;
        ASSERT_NEAR(m.rgb[k + 1], 3e7f, 3.0f);
        ASSERT_NEAR(m.rgb[k + 2], 2e-8f, 2e-15f);
      }
    }
  }
}

TEST(PolarMap, LightBelowHorizonOnlyGivesBlackMap) {
  // Even height: the lower half lies wholly below the horizon.
  Image img = randomImage(512, 256, 1.0, 1e6, 5);
  for (int v = 0; v < 128; ++v) {
    for (int u = 0; u < 512; ++u) {
      float* p = img.pixel(u, v);
      p[0] = p[1] = p[2] = 0.0f;
    }
  }
  const PolarMap m = polarFromEquirect(img, 360, 90);
  for (float v : m.rgb) ASSERT_EQ(v, 0.0f);
}

TEST(PolarMap, HorizonStraddlingRowCountsOnlyItsUpperPart) {
  // A 4x3 map: row 1 covers theta in [pi/3, 2pi/3), straddling the horizon. Rows 1 and 2 lit.
  Image img = constantImage(4, 3, 1.0f, 1.0f, 1.0f);
  for (int u = 0; u < 4; ++u) {
    float* p = img.pixel(u, 0);
    p[0] = p[1] = p[2] = 0.0f;
  }
  const PolarMap m = polarFromEquirect(img, 360, 90);
  // Power = 2pi (cos(pi/3) - cos(pi/2)) = pi.
  EXPECT_NEAR(totalPower(m).x, kPi, 1e-6);
  for (int i = 0; i < 90; ++i) {
    // Polar rows wholly above theta = pi/3 (i < 60) are black, rows wholly below it are lit.
    const float expect = i < 60 ? 0.0f : 1.0f;
    for (int j = 0; j < 360; ++j) ASSERT_NEAR(m.cell(j, i)[0], expect, 1e-6f) << i;
  }
}

// A single hot source pixel lands exactly in the cells it overlaps, with the right share.
TEST(PolarMap, HotPixelLandsInOverlappedCells) {
  const int sw = 512;
  const int sh = 256;
  const int w = 360;
  const int h = 90;
  struct Where {
    const char* name;
    int u, v;
  };
  const Where spots[] = {{"zenith", 17, 0},  {"horizon", 300, 127}, {"seam-left", 0, 40},
                         {"seam-right", 511, 40}, {"middle", 257, 64}};
  for (const Where& s : spots) {
    Image img = constantImage(sw, sh, 1e-8f, 1e-8f, 1e-8f);
    const float hot = 1e8f;
    img.pixel(s.u, s.v)[0] = hot;
    const PolarMap m = polarFromEquirect(img, w, h);
    Real outPower = 0;
    int lit = 0;
    for (int i = 0; i < h; ++i) {
      const Real ci0 = kPiL / 2 * i / h;
      const Real ci1 = kPiL / 2 * (i + 1) / h;
      const Real cellOmega = (2 * kPiL / w) * (std::cos(ci0) - std::cos(ci1));
      const Real t0 = kPiL * s.v / sh;
      const Real t1 = kPiL * (s.v + 1) / sh;
      const Real ta = std::max(ci0, t0);
      const Real tb = std::min(ci1, t1);
      const Real dcos = tb > ta ? std::cos(ta) - std::cos(tb) : 0;
      for (int j = 0; j < w; ++j) {
        const Real dphi = 2 * kPiL * overlap(Real(j) / w, Real(j + 1) / w, Real(s.u) / sw,
                                             Real(s.u + 1) / sw);
        // Expected: the hot share plus the background mean.
        const Real expect = static_cast<Real>(hot) * dphi * dcos / cellOmega;
        const double got = static_cast<double>(m.cell(j, i)[0]) - 1e-8;
        if (expect > 0) {
          ++lit;
          EXPECT_NEAR(got, static_cast<double>(expect), 1e-6 * static_cast<double>(expect))
              << s.name << " cell " << j << "," << i;
        } else {
          EXPECT_NEAR(m.cell(j, i)[0], 1e-8f, 1e-14f) << s.name << " cell " << j << "," << i;
        }
        EXPECT_NEAR(m.cell(j, i)[1], 1e-8f, 1e-14f);
        outPower += static_cast<Real>(m.cell(j, i)[0]) * cellOmega;
      }
    }
    EXPECT_GE(lit, 1) << s.name;
    EXPECT_LE(lit, 4) << s.name;
    const Real ref = equirectUpperPower(img)[0];
    const double r = static_cast<double>(ref);
    EXPECT_NEAR(static_cast<double>(outPower), r, 1e-7 * r) << s.name;
  }
}

TEST(PolarMap, SeamPixelsLandInFirstAndLastColumns) {
  Image img = constantImage(512, 256, 0.0f, 0.0f, 0.0f);
  img.pixel(0, 50)[2] = 1.0f;
  img.pixel(511, 50)[1] = 1.0f;
  const PolarMap m = polarFromEquirect(img, 360, 90);
  for (int i = 0; i < 90; ++i) {
    for (int j = 0; j < 360; ++j) {
      if (m.cell(j, i)[2] > 0.0f) {
        EXPECT_EQ(j, 0);
      }
      if (m.cell(j, i)[1] > 0.0f) {
        EXPECT_EQ(j, 359);
      }
    }
  }
}

// A smooth map: each cell is the solid-angle mean of cos theta, known in closed form.
TEST(PolarMap, CellsAreSolidAngleMeans) {
  // 720 source rows: every polar row edge (i pi / 180) is a source row edge, 4 rows a cell.
  const int sw = 1440;
  const int sh = 720;
  Image img = constantImage(sw, sh, 0.0f, 0.0f, 0.0f);
  for (int v = 0; v < sh; ++v) {
    // The pixel's own solid-angle mean of cos theta: (sin^2 tb - sin^2 ta) / 2 / (cos ta - cos tb).
    const double ta = kPi * v / sh;
    const double tb = kPi * (v + 1) / sh;
    const double mean = 0.5 * (std::sin(tb) * std::sin(tb) - std::sin(ta) * std::sin(ta)) /
                        (std::cos(ta) - std::cos(tb));
    for (int u = 0; u < sw; ++u) img.pixel(u, v)[0] = static_cast<float>(mean);
  }
  const PolarMap m = polarFromEquirect(img, 360, 90);
  for (int i = 0; i < 90; ++i) {
    const double ta = kHalfPi * i / 90;
    const double tb = kHalfPi * (i + 1) / 90;
    const double mean = 0.5 * (std::sin(tb) * std::sin(tb) - std::sin(ta) * std::sin(ta)) /
                        (std::cos(ta) - std::cos(tb));
    // Integrals add, so the cell mean is exact up to the float pixel values.
    for (int j = 0; j < 360; j += 37) EXPECT_NEAR(m.cell(j, i)[0], mean, 2e-7) << i;
  }
}

TEST(PolarMap, FromImageCopiesWithZenithFirst) {
  const Image img = randomImage(360, 90, 1e-3, 1e3, 9);
  const PolarMap m = polarFromImage(img);
  EXPECT_EQ(m.width, 360);
  EXPECT_EQ(m.height, 90);
  EXPECT_EQ(m.rgb, img.rgb);
  // Cell (j, 0) of the copy is pixel (j, 0): the row nearest the zenith.
  EXPECT_EQ(m.cell(5, 0)[0], img.pixel(5, 0)[0]);
  EXPECT_GT(polarToDirection({5.5, 0.5}, 360, 90).z, 0.9999);
}

TEST(PolarMap, DegenerateInputsGiveBlackMaps) {
  const PolarMap m = polarFromEquirect(Image{}, 360, 90);
  EXPECT_EQ(m.rgb.size(), 3u * 360 * 90);
  for (float v : m.rgb) EXPECT_EQ(v, 0.0f);
  EXPECT_TRUE(polarFromEquirect(constantImage(4, 2, 1, 1, 1), 0, 90).rgb.empty());
}

}  // namespace
}  // namespace ls

namespace ls {
namespace {

// --- Mean directions (PolarMap::meanDirection) --------------------------------------------------

/// The mean direction of the (theta, phi) rectangle [t0, t1) x [p0, p1), integrated numerically
/// (midpoint rule on a fine grid, long double): an independent check of the closed forms.
glm::dvec3 rectMeanDirection(Real t0, Real t1, Real p0, Real p1) {
  constexpr int kN = 400;
  Real x = 0, y = 0, z = 0, mass = 0;
  for (int a = 0; a < kN; ++a) {
    const Real t = t0 + (t1 - t0) * (a + 0.5L) / kN;
    for (int b = 0; b < kN; ++b) {
      const Real p = p0 + (p1 - p0) * (b + 0.5L) / kN;
      const Real w = std::sin(t);
      x += w * std::sin(t) * std::cos(p);
      y += w * std::sin(t) * std::sin(p);
      z += w * std::cos(t);
      mass += w;
    }
  }
  return {static_cast<double>(x / mass), static_cast<double>(y / mass),
          static_cast<double>(z / mass)};
}

TEST(PolarMap, UniformCellsCarryTheirGeometricMeanDirection) {
  const PolarMap m = polarFromEquirect(constantImage(64, 32, 2.0f, 1.0f, 0.5f), 36, 9);
  ASSERT_TRUE(m.hasMeanDirections());
  for (const int i : {0, 4, 8}) {
    for (const int j : {0, 17, 35}) {
      const glm::dvec3 want = rectMeanDirection(kPiL / 2 * i / 9, kPiL / 2 * (i + 1) / 9,
                                                2 * kPiL * j / 36, 2 * kPiL * (j + 1) / 36);
      const glm::dvec3 got = cellMeanDirection(m, j, i);
      const glm::dvec3 geometric = polarCellMeanDirection(j, i, 36, 9);
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(got[k], want[k], 2e-6) << j << "," << i;
        EXPECT_NEAR(geometric[k], want[k], 2e-6) << j << "," << i;
      }
    }
  }
}

TEST(PolarMap, HotPixelSmallerThanACellKeepsItsPosition) {
  // A 2048 x 1024 source (0.18 deg pixels) into 36 x 9 cells (10 deg): the hot pixel's cell
  // carries the pixel's own centroid, not the cell's, and a pixel across a cell edge gives each
  // cell the centroid of its own part.
  const int sw = 2048, sh = 1024, w = 36, h = 9;
  struct Spot {
    int u, v;
  };
  for (const Spot s : {Spot{301, 77}, Spot{1500, 400}, Spot{0, 10}, Spot{1024, 511}}) {
    Image img = constantImage(sw, sh, 1e-6f, 1e-6f, 1e-6f);
    float* p = img.pixel(s.u, s.v);
    p[0] = p[1] = p[2] = 1e6f;
    const PolarMap m = polarFromEquirect(img, w, h);
    const Real t0 = kPiL * s.v / sh, t1 = std::min(kPiL * (s.v + 1) / sh, kPiL / 2);
    const Real p0 = 2 * kPiL * s.u / sw, p1 = 2 * kPiL * (s.u + 1) / sw;
    for (int i = 0; i < h; ++i) {
      const Real c0 = kPiL / 2 * i / h, c1 = kPiL / 2 * (i + 1) / h;
      for (int j = 0; j < w; ++j) {
        const Real q0 = 2 * kPiL * j / w, q1 = 2 * kPiL * (j + 1) / w;
        const Real ta = std::max(t0, c0), tb = std::min(t1, c1);
        const Real pa = std::max(p0, q0), pb = std::min(p1, q1);
        if (!(tb > ta && pb > pa)) continue;
        const glm::dvec3 want = rectMeanDirection(ta, tb, pa, pb);
        const glm::dvec3 got = cellMeanDirection(m, j, i);
        const double angle = std::acos(std::min(1.0, glm::dot(glm::normalize(got), glm::normalize(want))));
        // The background (1e-12 of the pixel's power per cell) moves it by less than 1e-6 rad.
        EXPECT_LT(angle, 2e-5) << s.u << "," << s.v << " cell " << j << "," << i;
        const double cellCentreAngle = std::acos(std::min(
            1.0, glm::dot(glm::normalize(polarCellMeanDirection(j, i, w, h)), glm::normalize(want))));
        EXPECT_GT(cellCentreAngle, 10 * angle);  // the old answer was that far off
      }
    }
  }
}

TEST(PolarMap, MeanDirectionsOfExtremeSourcesAreFinite) {
  Image img = constantImage(64, 32, 0.0f, 0.0f, 0.0f);  // black
  img.pixel(3, 3)[0] = std::numeric_limits<float>::quiet_NaN();
  img.pixel(9, 9)[1] = -5.0f;
  img.pixel(20, 5)[2] = std::numeric_limits<float>::infinity();
  const PolarMap m = polarFromEquirect(img, 36, 9);
  ASSERT_TRUE(m.hasMeanDirections());
  for (float v : m.meanDirection) EXPECT_TRUE(std::isfinite(v));
  for (int i = 0; i < 9; ++i) {
    for (int j = 0; j < 36; ++j) EXPECT_NEAR(glm::length(cellMeanDirection(m, j, i)), 1.0, 0.01);
  }
  EXPECT_FALSE(polarFromEquirect(img, 36, 9, false).hasMeanDirections());
}

}  // namespace
}  // namespace ls

namespace ls {
namespace {

TEST(PolarMap, TemperedMapRaisesLuminanceAndKeepsChromaticity) {
  PolarMap m(4, 2);
  const float cells[8][3] = {{1, 2, 3},   {16, 16, 16}, {0, 0, 0},    {-1, 5, 5},
                             {1e30f, 1e30f, 1e30f}, {0.25f, 0.5f, 0.125f}, {std::nanf(""), 1, 1},
                             {81, 0, 0}};
  for (int c = 0; c < 8; ++c)
    for (int k = 0; k < 3; ++k) m.rgb[3 * c + k] = cells[c][k];
  for (const double e : {1.0, 0.75, 0.5, 0.6}) {
    PolarMap t;
    temperMap(m, e, t);
    ASSERT_EQ(t.rgb.size(), m.rgb.size());
    for (int c = 0; c < 8; ++c) {
      const float* a = m.cell(c % 4, c / 4);
      const float* b = t.cell(c % 4, c / 4);
      const double ya = luminance(a[0], a[1], a[2]), yb = luminance(b[0], b[1], b[2]);
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(b[k]) && b[k] >= 0.0f);
      if (!(ya > 0.0) || !std::isfinite(ya)) continue;
      if (a[0] < 0 || a[1] < 0 || a[2] < 0) continue;
      EXPECT_NEAR(yb, std::pow(ya, e), 1e-5 * std::pow(ya, e)) << "cell " << c << " e " << e;
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(b[k] / yb, a[k] / ya, 1e-5) << "cell " << c;
    }
    EXPECT_EQ(t.cell(2, 0)[0], 0.0f);  // black stays black
  }
}

}  // namespace
}  // namespace ls
