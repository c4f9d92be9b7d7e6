// Flicker and delay-aligned error (common/core/src/flicker.cpp): exact values on constructed
// sequences.
#include "ls/core/flicker.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace ls {
namespace {

constexpr std::size_t kPoints = 50;

// Frame t: value(t, x) on every channel (grey, so luminance equals the value).
template <class F>
std::vector<FrameValues> sequence(std::size_t frames, F&& value) {
  std::vector<FrameValues> out(frames, FrameValues(kPoints));
  for (std::size_t t = 0; t < frames; ++t) {
    for (std::size_t x = 0; x < kPoints; ++x) out[t][x] = glm::dvec3(value(t, x));
  }
  return out;
}

double base(std::size_t x) { return 1.0 + 0.01 * static_cast<double>(x); }

TEST(Flicker, ConstantAndLinearSequencesDoNotFlicker) {
  const auto constant = sequence(20, [](std::size_t, std::size_t x) { return base(x); });
  EXPECT_EQ(flicker(constant, constant), 0.0);
  // A linear ramp in time: e_t = (1 + 0.05 t) base(x); second differences vanish.
  const auto ramp = sequence(20, [](std::size_t t, std::size_t x) {
    return (1.0 + 0.05 * static_cast<double>(t)) * base(x);
  });
  EXPECT_NEAR(flicker(ramp, constant), 0.0, 1e-14);
}

// e_t = c (1 + 0.2 (-1)^t): e_t - (e_{t-1} + e_{t+1})/2 = 0.4 c (-1)^t at every inner frame, so
// against the constant reference c, F = 0.4 exactly (F = 0.2 would be the RMS deviation from
// the mean, not the second difference).
TEST(Flicker, AlternatingTwentyPercent) {
  const auto ref = sequence(31, [](std::size_t, std::size_t) { return 3.0; });
  const auto alt = sequence(31, [](std::size_t t, std::size_t) { return t % 2 ? 2.4 : 3.6; });
  EXPECT_NEAR(flicker(alt, ref), 0.4, 1e-12);
  // Scale invariant: estimate and reference in other units.
  auto alt2 = alt, ref2 = ref;
  for (auto& f : alt2) for (auto& v : f) v *= 1e6;
  for (auto& f : ref2) for (auto& v : f) v *= 1e6;
  EXPECT_NEAR(flicker(alt2, ref2), 0.4, 1e-12);
}

// One frame k off by s: second differences s c at k and -s c/2 at k +- 1, so
// F = s sqrt(1.5 / (T - 2)).
TEST(Flicker, SingleSpike) {
  const std::size_t frames = 12, k = 5;
  const double s = 0.3;
  const auto ref = sequence(frames, [](std::size_t, std::size_t) { return 2.0; });
  const auto spike =
      sequence(frames, [&](std::size_t t, std::size_t) { return t == k ? 2.0 * (1 + s) : 2.0; });
  EXPECT_NEAR(flicker(spike, ref), s * std::sqrt(1.5 / static_cast<double>(frames - 2)), 1e-12);
}

TEST(Flicker, ShortAndDarkSequences) {
  const auto two = sequence(2, [](std::size_t t, std::size_t) { return t ? 1.0 : 5.0; });
  EXPECT_EQ(flicker(two, two), 0.0);
  EXPECT_EQ(flicker({}, {}), 0.0);
  // A zero reference gives the absolute RMS: 0.4 * 3 = 1.2.
  const auto zero = sequence(9, [](std::size_t, std::size_t) { return 0.0; });
  const auto alt = sequence(9, [](std::size_t t, std::size_t) { return t % 2 ? 2.4 : 3.6; });
  EXPECT_NEAR(flicker(alt, zero), 1.2, 1e-12);
  EXPECT_EQ(flicker(zero, zero), 0.0);
}

TEST(DelayAlignedError, ShiftedSelfIsExactAtItsDelay) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> U(0.5, 2.0);
  std::vector<FrameValues> ref(40, FrameValues(kPoints));
  for (auto& f : ref) for (auto& v : f) v = {U(rng), U(rng), U(rng)};
  EXPECT_EQ(delayAlignedError(ref, ref, 0), 0.0);
  for (std::size_t d : {1u, 3u, 7u}) {
    // The estimate lags by d frames: e_t = r_{t-d}; its first d frames are junk.
    std::vector<FrameValues> est(ref.size(), FrameValues(kPoints, glm::dvec3(9.0)));
    for (std::size_t t = d; t < ref.size(); ++t) est[t] = ref[t - d];
    EXPECT_EQ(delayAlignedError(est, ref, d), 0.0);
    EXPECT_GT(delayAlignedError(est, ref, 0), 0.1);
    EXPECT_GT(delayAlignedError(est, ref, d + 1), 0.1);
    EXPECT_EQ(bestDelay(est, ref, 10), d);
  }
  // No overlapping frames: nothing to compare.
  EXPECT_EQ(delayAlignedError(ref, ref, 40), 0.0);
}

// A known value: an estimate 10% too bright, lagging by 2 frames: the error is
// 0.1 sqrt(mean r^2) / mean r over the reference frames 0..7 it is compared with.
TEST(DelayAlignedError, KnownValue) {
  const auto ref = sequence(10, [](std::size_t t, std::size_t x) {
    return base(x) * (1.0 + 0.1 * static_cast<double>(t));
  });
  std::vector<FrameValues> est = ref;
  for (std::size_t t = 2; t < ref.size(); ++t) {
    for (std::size_t x = 0; x < kPoints; ++x) est[t][x] = 1.1 * ref[t - 2][x];
  }
  double s1 = 0.0, s2 = 0.0;
  for (std::size_t t = 0; t + 2 < ref.size(); ++t) {
    for (const glm::dvec3& v : ref[t]) s1 += v.x, s2 += v.x * v.x;
  }
  const double n = static_cast<double>(kPoints * (ref.size() - 2));
  EXPECT_NEAR(delayAlignedError(est, ref, 2), 0.1 * std::sqrt(s2 / n) / (s1 / n), 1e-12);
}

}  // namespace
}  // namespace ls
