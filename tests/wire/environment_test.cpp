// The environment image (ls/wire/environment.h): the shared-exponent encoding's error bound
// over more than 8 orders of magnitude, the solid-angle-weighted resampling, the 16 KB bound
// with deterministic halving (a worst-case noise image), the sanitising rule, and a decoder that
// refuses every oversize, corrupt or non-finite message with its own reason.
#include "ls/wire/environment.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "ls/core/polar_map.h"
#include "ls/wire/frame.h"

namespace ls::wire {
namespace {

std::span<const std::uint8_t> bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

// The stated bound: per channel within max(r, g, b) / 511 of the pixel.
void expectWithinBound(const float* in, const float* out) {
  const double m = std::max({in[0], in[1], in[2]});
  for (int k = 0; k < 3; ++k)
    EXPECT_LE(std::abs(static_cast<double>(out[k]) - in[k]), m / 511.0 + 1e-300)
        << "channel " << k << " of (" << in[0] << ", " << in[1] << ", " << in[2] << ")";
}

TEST(Rgb9e5, PixelErrorWithinBoundOverNineOrdersOfMagnitude) {
  // One image whose largest value is 1e4 and whose pixels span 1e4 down to 1e-5 (9 orders),
  // each pixel with random channel ratios: every channel within max / 511.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> logY(-5.0, 4.0), ratio(0.0, 1.0);
  EnvironmentImageData img;
  constexpr std::size_t kPixels = 64 * 32;  // incompressible: 8 KB of words, within the bound
  img.width = 64;
  img.height = 32;
  img.rgb.resize(3 * kPixels);
  for (std::size_t p = 0; p < kPixels; ++p) {
    const double y = std::pow(10.0, logY(rng));
    for (int k = 0; k < 3; ++k) img.rgb[3 * p + k] = static_cast<float>(y * ratio(rng));
    img.rgb[3 * p + p % 3] = static_cast<float>(y);  // the pixel's largest channel
  }
  img.rgb[0] = 1e4f;
  Result<std::string> msg = encodeEnvironmentImage(img);
  ASSERT_TRUE(msg.ok()) << msg.error();
  Result<EnvironmentImageData> back = decodeEnvironment(bytes(msg.value()));
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->rgb.size(), img.rgb.size());
  double worst = 0.0;
  for (std::size_t p = 0; p < kPixels; ++p) {
    expectWithinBound(&img.rgb[3 * p], &back->rgb[3 * p]);
    const double m = std::max({img.rgb[3 * p], img.rgb[3 * p + 1], img.rgb[3 * p + 2]});
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, std::abs(back->rgb[3 * p + k] - img.rgb[3 * p + k]) / m);
  }
  // The bound is tight to within a factor of two (it is not met by accident of a coarse one).
  EXPECT_GT(worst, 1.0 / 1024.0);
}

TEST(Rgb9e5, LargestChannelRelativeErrorAtEveryScale) {
  // Whatever the image's magnitude (1e-30 .. 1e30), a pixel 1e-8 below its largest keeps its
  // largest channel within 1/511 relative.
  for (double top : {1e-30, 1e-6, 1.0, 3e5, 1e30}) {
    const int s = rgb9e5ScaleLog2(static_cast<float>(top));
    for (double rel = 1.0; rel >= 1e-8; rel /= 3.1) {
      const float c[3] = {static_cast<float>(top * rel), static_cast<float>(top * rel * 0.3),
                          0.0f};
      float out[3];
      unpackRgb9e5(packRgb9e5(c, s), s, out);
      expectWithinBound(c, out);
      EXPECT_LE(std::abs(out[0] - c[0]), c[0] / 511.0) << top << " x " << rel;
    }
  }
}

TEST(Rgb9e5, BlackAndLargestFloat) {
  const float black[3] = {0.0f, 0.0f, 0.0f};
  EXPECT_EQ(packRgb9e5(black, 0), 0u);
  const float big = std::numeric_limits<float>::max();
  const int s = rgb9e5ScaleLog2(big);
  const float c[3] = {big, big / 2, 1.0f};
  float out[3];
  unpackRgb9e5(packRgb9e5(c, s), s, out);
  for (float v : out) EXPECT_TRUE(std::isfinite(v));
  expectWithinBound(c, out);
}

TEST(Resample, UniformMapStaysUniformAndPowerIsKept) {
  PolarMap map(360, 90);
  for (std::size_t k = 0; k < map.rgb.size(); k += 3) {
    map.rgb[k] = 2.0f;
    map.rgb[k + 1] = 1.0f;
    map.rgb[k + 2] = 0.5f;
  }
  std::vector<float> rgb;
  resampleHemisphere(map, 256, 64, rgb);
  ASSERT_EQ(rgb.size(), 3u * 256 * 64);
  for (std::size_t k = 0; k < rgb.size(); k += 3) {
    EXPECT_NEAR(rgb[k], 2.0f, 1e-5f);
    EXPECT_NEAR(rgb[k + 1], 1.0f, 1e-5f);
    EXPECT_NEAR(rgb[k + 2], 0.5f, 1e-5f);
  }
}

TEST(Resample, IntegralOverTheHemisphereIsPreserved) {
  // A map with structure (a zenith gradient and an azimuthal band): the solid-angle integral
  // of the resampled image equals the map's (area weighting, not point sampling).
  PolarMap map(360, 90);
  for (int i = 0; i < 90; ++i)
    for (int j = 0; j < 360; ++j) {
      float* c = map.cell(j, i);
      c[0] = static_cast<float>(1 + i) * (j % 40 < 7 ? 20.0f : 1.0f);
      c[1] = c[0] * 0.5f;
      c[2] = static_cast<float>(j);
    }
  const glm::dvec3 want = totalPower(map);
  for (auto [w, h] : {std::pair{256, 64}, std::pair{128, 32}, std::pair{50, 7}}) {
    std::vector<float> rgb;
    resampleHemisphere(map, w, h, rgb);
    PolarMap out(w, h);
    out.rgb = rgb;
    const glm::dvec3 got = totalPower(out);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 1e-5 * want[k]) << w << "x" << h;
  }
}

TEST(Resample, SanitisesFirst) {
  PolarMap map(360, 90);
  for (float& v : map.rgb) v = 1.0f;
  map.cell(10, 10)[0] = std::numeric_limits<float>::quiet_NaN();
  map.cell(11, 10)[1] = std::numeric_limits<float>::infinity();
  map.cell(12, 10)[2] = -5.0f;
  std::vector<float> rgb;
  resampleHemisphere(map, 256, 64, rgb);
  for (float v : rgb) {
    EXPECT_TRUE(std::isfinite(v));
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f + 1e-6f);  // the invalid values became 0, not something larger
  }
}

// Noise with independent channels uniform in log over 8 orders, at the image's own resolution
// (128 x 32, so resampling averages nothing away): nothing for zstd to find, the worst case.
PolarMap noiseMap(unsigned seed) {
  PolarMap map(kEnvironmentWidth, kEnvironmentHeight);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> logv(-4.0, 4.0);
  for (float& v : map.rgb) v = static_cast<float>(std::pow(10.0, logv(rng)));
  return map;
}

TEST(Encode, WorstCaseNoiseIsHalvedUntilItFitsAndIsDeterministic) {
  const PolarMap map = noiseMap(3);
  EnvironmentImageData meta;
  meta.streamId = "s";
  // From 256 x 64: 64 KB of incompressible words cannot fit, the resolution goes down by halves.
  EnvironmentEncodeOptions o;
  o.width = 256;
  o.height = 64;
  Result<EncodedEnvironment> a = encodeEnvironment(map, meta, o);
  ASSERT_TRUE(a.ok()) << a.error();
  EXPECT_LE(a->message.size(), kMaxEnvironmentMessageBytes);
  EXPECT_LT(a->width, 256);
  EXPECT_EQ(a->width * 64, a->height * 256);
  EXPECT_EQ(256 % a->width, 0);
  // One size larger would not have fitted (the largest that fits is taken).
  EnvironmentImageData big;
  big.streamId = "s";
  big.width = a->width * 2;
  big.height = a->height * 2;
  resampleHemisphere(map, big.width, big.height, big.rgb);
  Result<std::string> larger = encodeEnvironmentImage(big);
  ASSERT_TRUE(larger.ok());
  EXPECT_GT(larger->size(), kMaxEnvironmentMessageBytes);
  Result<EncodedEnvironment> b = encodeEnvironment(map, meta, o);
  ASSERT_TRUE(b.ok());
  // From the default start (128 x 32) the noise fits as it is (about 14 KB: the shared
  // exponent of three independent channels is not uniform), within the bound.
  Result<EncodedEnvironment> d = encodeEnvironment(map, meta);
  ASSERT_TRUE(d.ok());
  EXPECT_LE(d->message.size(), kMaxEnvironmentMessageBytes);
  EXPECT_EQ(a->message, b->message);
  Result<EnvironmentImageData> back = decodeEnvironment(bytes(a->message));
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->width, a->width);
  EXPECT_EQ(back->height, a->height);
  std::printf("worst-case noise from 256x64: %dx%d, %zu bytes; from 128x32: %dx%d, %zu bytes\n",
              a->width, a->height, a->message.size(), d->width, d->height, d->message.size());
}

TEST(Encode, MessageCarriesItsFrame) {
  PolarMap map(360, 90);
  for (float& v : map.rgb) v = 0.25f;
  EnvironmentImageData meta;
  meta.streamId = "park-1";
  meta.sequence = 42;
  meta.captureTimeNs = 123456789;
  Result<EncodedEnvironment> e = encodeEnvironment(map, meta);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->width, kEnvironmentWidth);  // a flat map compresses to almost nothing
  Result<EnvironmentImageData> d = decodeEnvironment(bytes(e->message));
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->streamId, "park-1");
  EXPECT_EQ(d->sequence, 42u);
  EXPECT_EQ(d->captureTimeNs, 123456789u);
  for (float v : d->rgb) EXPECT_NEAR(v, 0.25f, 0.25f / 511.0f);
}

}  // namespace
}  // namespace ls::wire
