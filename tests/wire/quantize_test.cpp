// Quantisation of one light: octahedral directions, chromaticity, log-luminance.
#include "ls/wire/quantize.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"

namespace ls::wire {
namespace {

double angleBetween(const glm::dvec3& a, const glm::dvec3& b) {
  // atan2(|a x b|, a.b): accurate for tiny angles
  return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

// Round trip of a direction through the float API, measured in double.
double roundTripAngle(const glm::dvec3& d) {
  const glm::vec3 df(d);
  const glm::dvec3 back(octDecode(octEncode(df)));
  return angleBetween(glm::normalize(glm::dvec3(df)), back);
}

// Max angular error of 16-bit octahedral codes, measured here: 2M random directions (uniform on
// the sphere) and the poles, the equator, the folding seams and the octant edges.
constexpr double kOctMaxErrorRad = 5e-5;  // measured 4.3e-5 (0.0025 deg)

TEST(Octahedral, RoundTripErrorBoundRandom) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss;
  double worst = 0.0;
  double sum = 0.0;
  constexpr int kCount = 2'000'000;
  for (int i = 0; i < kCount; ++i) {
    glm::dvec3 d(gauss(rng), gauss(rng), gauss(rng));
    if (glm::length(d) < 1e-9) continue;
    d = glm::normalize(d);
    const double a = roundTripAngle(d);
    worst = std::max(worst, a);
    sum += a;
  }
  std::printf("octahedral 16+16 bits: max %.3g rad (%.3g deg), mean %.3g rad over %d dirs\n",
              worst, worst * 180.0 / kPi, sum / kCount, kCount);
  EXPECT_LT(worst, kOctMaxErrorRad);
  EXPECT_GT(worst, 1e-6);  // a 16-bit grid cannot be exact everywhere: the test can fail
}

TEST(Octahedral, PolesSeamsAndEdges) {
  double worst = 0.0;
  const glm::dvec3 axes[] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const glm::dvec3& a : axes) {
    const double e = roundTripAngle(a);
    EXPECT_LT(e, 1e-6) << a.x << " " << a.y << " " << a.z;  // on the grid: exact to float
    worst = std::max(worst, e);
  }
  // Equator (z = 0, the fold), near-equator above and below, meridians x = 0 and y = 0 (the
  // unfolded square's axes) and the poles approached from every azimuth
  for (int i = 0; i < 20000; ++i) {
    const double phi = kTwoPi * i / 20000.0;
    for (const double theta : {kHalfPi, kHalfPi - 1e-7, kHalfPi + 1e-7, 1e-6, kPi - 1e-6, 0.3,
                               kPi - 0.3}) {
      const glm::dvec3 d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      worst = std::max(worst, roundTripAngle(d));
    }
    const double t = kPi * i / 20000.0;
    worst = std::max(worst, roundTripAngle({0.0, std::sin(t), std::cos(t)}));
    worst = std::max(worst, roundTripAngle({std::sin(t), 0.0, std::cos(t)}));
    worst = std::max(worst, roundTripAngle({-std::sin(t), 0.0, std::cos(t)}));
  }
  std::printf("octahedral poles/seams max %.3g rad\n", worst);
  EXPECT_LT(worst, kOctMaxErrorRad);
}

TEST(Octahedral, PreciseRoundingBeatsNearest) {
  // Nearest-grid rounding of the unfolded coordinates vs the angular choice among 4 codes: the
  // chosen code is never worse, and the worst case is smaller.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> gauss;
  double worstPrecise = 0.0, worstNearest = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const glm::dvec3 d = glm::normalize(glm::dvec3(gauss(rng), gauss(rng), gauss(rng)));
    const glm::dvec3 df = glm::normalize(glm::dvec3(glm::vec3(d)));
    // Nearest rounding, by hand
    double x = df.x / (std::abs(df.x) + std::abs(df.y) + std::abs(df.z));
    double y = df.y / (std::abs(df.x) + std::abs(df.y) + std::abs(df.z));
    if (df.z < 0) {
      const double fx = (1 - std::abs(y)) * (x < 0 ? -1 : 1);
      const double fy = (1 - std::abs(x)) * (y < 0 ? -1 : 1);
      x = fx;
      y = fy;
    }
    const OctCode nearest{static_cast<std::uint16_t>(std::lround(x * 32767.0) + 32767),
                          static_cast<std::uint16_t>(std::lround(y * 32767.0) + 32767)};
    const double eN = angleBetween(df, glm::dvec3(octDecode(nearest)));
    const double eP = angleBetween(df, glm::dvec3(octDecode(octEncode(glm::vec3(d)))));
    EXPECT_LE(eP, eN + 1e-7);
    worstPrecise = std::max(worstPrecise, eP);
    worstNearest = std::max(worstNearest, eN);
  }
  std::printf("octahedral worst: precise %.3g rad, nearest %.3g rad\n", worstPrecise, worstNearest);
  EXPECT_LT(worstPrecise, worstNearest);
}

TEST(Octahedral, EveryCodeDecodesToUnitVector) {
  // Sample the code space (every 7th code in both axes plus the borders)
  double worst = 0.0;
  std::vector<int> us;
  for (int u = 0; u < kOctMaxCode; u += 7) us.push_back(u);
  us.push_back(kOctMaxCode);
  for (const int u : us)
    for (const int v : {0, 1, 12345, 32766, 32767, 32768, 50000, 65533, 65534}) {
      const glm::dvec3 d(octDecode(OctCode{static_cast<std::uint16_t>(u), static_cast<std::uint16_t>(v)}));
      ASSERT_TRUE(std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z));
      worst = std::max(worst, std::abs(glm::length(d) - 1.0));
    }
  EXPECT_LT(worst, 1e-6);
}

TEST(Octahedral, DegenerateInputsGiveZenith) {
  const glm::vec3 z(0, 0, 1);
  for (const glm::vec3& d : {glm::vec3(0.0f), glm::vec3(NAN, 0, 1), glm::vec3(INFINITY, 0, 0)}) {
    const glm::vec3 back = octDecode(octEncode(d));
    EXPECT_NEAR(glm::length(back - z), 0.0, 1e-6);
  }
}

TEST(Chromaticity, RoundTripErrorBound) {
  // Colours in a frame-wide range: each channel of the reconstructed colour (at the same
  // luminance) is within (range / 255) of the light's luminance-normalised value.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  double worstFull = 0.0, worstNarrow = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const glm::dvec3 c(uni(rng) + 1e-3, uni(rng) + 1e-3, uni(rng) + 1e-3);
    const double y = luminance(c.x, c.y, c.z);
    const glm::dvec2 ch = chromaticity(c);
    // Full range [0,1]
    const ChromaRange full{0.0f, 1.0f};
    const glm::dvec2 q(chromaDecode(chromaEncode(ch.x, full), full),
                       chromaDecode(chromaEncode(ch.y, full), full));
    const glm::dvec3 back = colourFromChromaticity(q, y);
    EXPECT_NEAR(luminance(back.x, back.y, back.z), y, 1e-12 * y);
    const double s = c.x + c.y + c.z;
    for (int k = 0; k < 3; ++k) worstFull = std::max(worstFull, std::abs(back[k] - c[k]) / s);
    // A narrow range around this chromaticity: 10x finer
    const ChromaRange nr{static_cast<float>(ch.x - 0.05), static_cast<float>(ch.x + 0.05)};
    const ChromaRange ng{static_cast<float>(ch.y - 0.05), static_cast<float>(ch.y + 0.05)};
    const glm::dvec2 qn(chromaDecode(chromaEncode(ch.x, nr), nr), chromaDecode(chromaEncode(ch.y, ng), ng));
    const glm::dvec3 backN = colourFromChromaticity(qn, y);
    for (int k = 0; k < 3; ++k) worstNarrow = std::max(worstNarrow, std::abs(backN[k] - c[k]) / s);
  }
  std::printf("chromaticity 8+8 bits: max channel error / (r+g+b): full range %.3g, range 0.1 %.3g\n",
              worstFull, worstNarrow);
  // Half a step in r and g is 1/510; b = 1 - r - g takes both, and the luminance
  // renormalisation to the light's luminance moves every channel: bound by measurement
  EXPECT_LT(worstFull, 0.025);  // measured 0.022
  EXPECT_LT(worstNarrow, worstFull / 5.0);
}

TEST(Chromaticity, BlackAndOutOfRangeAreFinite) {
  EXPECT_EQ(chromaticity(glm::dvec3(0.0)), glm::dvec2(1.0 / 3.0));
  const glm::dvec3 c = colourFromChromaticity({0.9, 0.9}, 2.0);  // r + g > 1: b clamped to 0
  EXPECT_TRUE(std::isfinite(c.x) && std::isfinite(c.y) && c.z == 0.0);
  EXPECT_NEAR(luminance(c.x, c.y, c.z), 2.0, 1e-12);
  const glm::dvec3 blue = colourFromChromaticity({0.0, 0.0}, 1.0);
  EXPECT_NEAR(blue.z, 1.0 / 0.0722, 1e-9);
}

TEST(LogLuminance, RelativeErrorAndRange) {
  // Relative error <= half a step, 2^(1/2048) - 1, over 1e-8 .. 1 of the maximum
  const double halfStep = std::exp2(1.0 / 2048.0) - 1.0;
  double worst = 0.0;
  for (double y = 1e-8; y <= 1.0; y *= 1.001) {
    const double back = logLumDecode(logLumEncode(y, 1.0), 1.0);
    worst = std::max(worst, std::abs(back - y) / y);
  }
  EXPECT_LT(worst, halfStep * 1.0001);
  EXPECT_EQ(logLumDecode(logLumEncode(1.0, 1.0), 1.0), 1.0);
  EXPECT_EQ(logLumEncode(0.0, 1.0), kLogLumZero);
  EXPECT_EQ(logLumDecode(kLogLumZero, 5.0), 0.0);
  EXPECT_EQ(logLumEncode(1e-30, 1.0), kLogLumZero);  // below 2^-64 of the max
  EXPECT_EQ(logLumEncode(2.0, 1.0), 0);              // above the max clamps to it
}

// Level light extents (1.5): alpha = (pi / 2) (q / 255)^2, q rounded in the square-root domain.
TEST(Quantize, ExtentCodesRoundTripWithinTheirBound) {
  EXPECT_EQ(extentEncode(0.0f), 0u);
  EXPECT_EQ(extentEncode(-1.0f), 0u);
  EXPECT_EQ(extentEncode(std::nanf("")), 0u);
  EXPECT_EQ(extentEncode(10.0f), 255u);
  EXPECT_EQ(extentEncode(INFINITY), 255u);
  EXPECT_EQ(extentDecode(0), 0.0f);
  EXPECT_NEAR(extentDecode(255), kMaxExtent, 1e-7);
  double worstRel = 0.0;
  for (int q = 0; q < 256; ++q) {
    // Every code reads back as itself, and codes increase with alpha
    EXPECT_EQ(extentEncode(extentDecode(static_cast<std::uint8_t>(q))), q);
    if (q > 0) {
      EXPECT_GT(extentDecode(static_cast<std::uint8_t>(q)),
                extentDecode(static_cast<std::uint8_t>(q - 1)));
    }
  }
  for (double a = 1e-6; a < kMaxExtent; a *= 1.01) {
    const std::uint8_t q = extentEncode(static_cast<float>(a));
    const double back = extentDecode(q);
    EXPECT_LE(std::abs(back - a), kMaxExtent * (q + 0.75) / (255.0 * 255.0) + 1e-7) << a;
    if (q >= 50) worstRel = std::max(worstRel, std::abs(back - a) / a);
  }
  EXPECT_LT(worstRel, 0.02);  // about 1 / q
}

}  // namespace
}  // namespace ls::wire
