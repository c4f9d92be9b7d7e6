// The sanitising rule (common/core/src/sanitize.cpp, ls/core/sanitize.h).
#include "ls/core/sanitize.h"

#include "ls/core/image.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace ls {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

TEST(Sanitize, ReplacesOnlyBadValuesAndCountsThem) {
  std::vector<float> v{1.5f, kNan, -kInf, kInf, -2.0f, 0.0f, -0.0f, 3e38f, 1e-40f};
  const SanitizeReport r = sanitize(v);
  EXPECT_EQ(r.nan, 1u);
  EXPECT_EQ(r.infinite, 2u);
  EXPECT_EQ(r.negative, 1u);
  EXPECT_EQ(r.total(), 4u);
  const std::vector<float> expected{1.5f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, -0.0f, 3e38f, 1e-40f};
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], expected[i]) << i;
}

// The scalar and vector forms are the same rule as the buffer form, value for value.
TEST(Sanitize, ScalarVectorAndBufferFormsAgree) {
  const std::vector<float> v{1.5f, kNan, -kInf, kInf, -2.0f, 0.0f, -0.0f, 3e38f, 1e-40f,
                             -1e-40f, std::numeric_limits<float>::max()};
  std::vector<float> buffer = v;
  const SanitizeReport r = sanitize(buffer);
  EXPECT_EQ(countInvalidRadiance(v), r.total());
  for (std::size_t i = 0; i < v.size(); ++i) {
    EXPECT_EQ(isValidRadiance(v[i]), buffer[i] == v[i] && !std::isnan(v[i])) << i;
    EXPECT_EQ(sanitizeRadiance(v[i]), buffer[i]) << i;
    EXPECT_EQ(sanitizeRadiance(static_cast<double>(v[i])), static_cast<double>(buffer[i])) << i;
  }
  EXPECT_FALSE(isValidRadiance(std::numeric_limits<double>::infinity()));
  EXPECT_TRUE(isValidRadiance(1e300));  // finite in double though not in float
  const glm::vec3 c = sanitizeRadiance(glm::vec3(kNan, 2.0f, -1.0f));
  EXPECT_EQ(c, glm::vec3(0.0f, 2.0f, 0.0f));
  const float raw[3] = {-kInf, 0.25f, kNan};
  EXPECT_EQ(sanitizedRadiance(raw), glm::dvec3(0.0, 0.25, 0.0));
  static_assert(sanitizeRadiance(-1.0f) == 0.0f && sanitizeRadiance(2.0) == 2.0);
}

// Equirect-like row weights: the solid angle of a pixel in row y of H rows.
std::vector<double> rowWeights(int H) {
  std::vector<double> w(H);
  for (int y = 0; y < H; ++y) w[y] = std::cos(M_PI * y / H) - std::cos(M_PI * (y + 1) / H);
  return w;
}

double integral(const Image& img, const std::vector<double>& w, int c) {
  double s = 0.0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) s += img.pixel(x, y)[c] * w[y];
  }
  return s;
}

// A bright source with the ringing of a lossy codec: negative lobes around a positive peak.
TEST(SanitizeConservingEnergy, RingingKeepsTheIntegral) {
  Image img{64, 32, std::vector<float>(3 * 64 * 32, 0.1f)};
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  for (int y = 8; y < 14; ++y) {
    for (int x = 0; x < 6; ++x) {  // across the x = 0 seam too
      const int xx = (x - 3 + 64) % 64;
      const bool centre = (y == 10 || y == 11) && (x == 2 || x == 3);
      for (int c = 0; c < 3; ++c) img.pixel(xx, y)[c] = centre ? 1000.0f : 150.0f * U(rng);
    }
  }
  const std::vector<double> w = rowWeights(32);
  double before[3];
  for (int c = 0; c < 3; ++c) before[c] = integral(img, w, c);
  const SanitizeReport r = sanitizeConservingEnergy(img, w);
  EXPECT_GT(r.negative, 10u);
  EXPECT_EQ(r.unabsorbed, 0u);
  for (float v : img.rgb) EXPECT_GE(v, 0.0f);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(integral(img, w, c), before[c], 1e-5 * before[c]);
}

TEST(SanitizeConservingEnergy, IsolatedNegativeIsDroppedAndCounted) {
  Image img{16, 8, std::vector<float>(3 * 16 * 8, 0.0f)};
  img.pixel(5, 4)[1] = -3.0f;
  img.pixel(1, 1)[0] = kNan;
  img.pixel(2, 1)[2] = -kInf;
  img.pixel(9, 6)[0] = 2.0f;  // far from the negative: untouched
  const SanitizeReport r = sanitizeConservingEnergy(img, {});
  EXPECT_EQ(r.negative, 1u);
  EXPECT_EQ(r.unabsorbed, 1u);
  EXPECT_EQ(r.nan, 1u);
  EXPECT_EQ(r.infinite, 1u);
  EXPECT_EQ(img.pixel(5, 4)[1], 0.0f);
  EXPECT_EQ(img.pixel(9, 6)[0], 2.0f);
  for (float v : img.rgb) EXPECT_TRUE(std::isfinite(v) && v >= 0.0f);
}

TEST(SanitizeConservingEnergy, DeficitLargerThanNeighboursTakesAllOfThem) {
  Image img{8, 8, std::vector<float>(3 * 8 * 8, 0.0f)};
  img.pixel(4, 4)[0] = -10.0f;
  img.pixel(5, 4)[0] = 1.0f;
  img.pixel(3, 3)[0] = 2.0f;
  const SanitizeReport r = sanitizeConservingEnergy(img, {});
  EXPECT_EQ(r.unabsorbed, 1u);
  for (float v : img.rgb) EXPECT_EQ(v, 0.0f);
}

TEST(SanitizeConservingEnergy, CleanImageIsUnchanged) {
  Image img{32, 16, {}};
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> U(0.0f, 1e4f);
  for (int k = 0; k < 3 * 32 * 16; ++k) img.rgb.push_back(U(rng));
  const Image copy = img;
  EXPECT_EQ(sanitizeConservingEnergy(img, rowWeights(16)).total(), 0u);
  EXPECT_EQ(img.rgb, copy.rgb);
}

}  // namespace
}  // namespace ls
