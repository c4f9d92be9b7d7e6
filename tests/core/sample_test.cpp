// The per-frame dispatch (common/core/src/sample.cpp): LightSampler reuses its warp across
// frames and must give exactly what a fresh sampleLights gives, frame after frame.
#include <random>

#include <gtest/gtest.h>

#include "ls/core/lights.h"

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

}  // namespace
}  // namespace ls
