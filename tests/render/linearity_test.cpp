// The linear output (no tone mapping) is linear in the lights, at 1, 72 and 1024 lights per
// list (no silent cap: the union of two 1024-light lists is 2048 lights, all shaded):
//  - additivity: rendering A, B and A u B gives I(A u B) = I(A) + I(B) to float precision, with
//    every light shadowed (S = |A u B|: a light's shadow map depends only on its direction) and
//    without shadows. The glossy L/H sets are off here: H is the first n_H lights of a list
//    rescaled by N / n_H, a prefix that is not additive over lists by design (paper 4.2).
//  - homogeneity: doubling every rgb doubles every pixel, with the default settings (shadow
//    maps for 16 clustered lights, region culling, L/H sets), since clustering, culling and the
//    L/H sets depend on directions and relative power only.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "render_test_util.h"

namespace ls::render {
namespace {

constexpr int kW = 160, kH = 120;
// Per channel: |I(AuB) - I(A) - I(B)| <= kAddTol (I(A) + I(B)) + 1e-30: float sums over up to
// 2048 lights, in another order.
constexpr double kAddTol = 1e-5;

struct Sum {
  double maxRel = 0;
  std::size_t failures = 0, nonZero = 0;
};

Sum additivity(const std::vector<float>& ab, const std::vector<float>& a,
               const std::vector<float>& b) {
  Sum s;
  for (std::size_t i = 0; i < ab.size(); ++i) {
    const double want = static_cast<double>(a[i]) + b[i];
    const double err = std::abs(ab[i] - want);
    if (want > 0) {
      ++s.nonZero;
      s.maxRel = std::max(s.maxRel, err / want);
    }
    if (err > kAddTol * want + 1e-30) ++s.failures;
  }
  return s;
}

LightSet scaled(const LightSet& l, float k) {
  LightSet out = l;
  for (glm::vec3& c : out.rgb) c *= k;
  return out;
}

class Linearity : public ::testing::TestWithParam<std::size_t> {
 protected:
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(test::makeBuiltInRenderer(kW, kH, gl));
    ctx = gl.ctx.get();
    renderer = gl.renderer.get();
  }
  test::BuiltInRenderer gl;
  GlContext* ctx = nullptr;
  Renderer* renderer = nullptr;
};

TEST_P(Linearity, UnionIsTheSumOfTheParts) {
  const std::size_t n = GetParam();
  const LightSet a = test::skyLights(n);
  const LightSet b = test::bandLights(n, 15, 2.0, 3);
  const LightSet ab = test::concat(a, b);
  // Shadows for every light where the layer count allows (2048 layers of a 1024 + 1024 union
  // would be 2 GiB of depth at 512^2): with S = 2n at 1 and 72, without shadows at all sizes.
  std::vector<std::size_t> shadowCounts = {0};
  if (2 * n <= 256) shadowCounts.push_back(2 * n);
  for (std::size_t s : shadowCounts) {
    RenderSettings rs;
    rs.glossySets = false;
    rs.shadowMaps = s;
    rs.clusterUnshadowed = false;
    const std::vector<float> iab = test::renderLinear(*ctx, *renderer, ab, rs);
    ASSERT_EQ(renderer->lastFrame().lights, 2 * n);
    ASSERT_EQ(renderer->lastFrame().shadowMaps, s);
    const std::vector<float> ia = test::renderLinear(*ctx, *renderer, a, rs);
    const std::vector<float> ib = test::renderLinear(*ctx, *renderer, b, rs);
    const Sum sum = additivity(iab, ia, ib);
    std::printf("additivity, %zu + %zu lights, %zu shadow maps: max rel err %.2e over %zu "
                "non-zero channels\n", n, n, s, sum.maxRel, sum.nonZero);
    EXPECT_GT(sum.nonZero, iab.size() / 4);
    EXPECT_EQ(sum.failures, 0u) << "max rel err " << sum.maxRel;
    // Both halves light the scene: a capped list would lose B's part.
    double la = 0, lb = 0;
    for (std::size_t i = 0; i < ia.size(); ++i) {
      la += ia[i];
      lb += ib[i];
    }
    EXPECT_GT(la, 0.0);
    EXPECT_GT(lb, 0.0);
  }
  EXPECT_EQ(ctx->glErrors(), 0u);
}

TEST_P(Linearity, DoublingEveryRgbDoublesEveryPixel) {
  const std::size_t n = GetParam();
  const LightSet l = test::skyLights(n);
  RenderSettings rs;  // the defaults: 16 clustered shadow maps, culling, L/H sets
  const std::vector<float> once = test::renderLinear(*ctx, *renderer, l, rs);
  ASSERT_EQ(renderer->lastFrame().lights, n);
  const std::vector<float> twice = test::renderLinear(*ctx, *renderer, scaled(l, 2.0f), rs);
  double maxRel = 0;
  std::size_t nonZero = 0;
  for (std::size_t i = 0; i < once.size(); ++i) {
    const double want = 2.0 * once[i];
    if (want > 0) ++nonZero;
    const double err = std::abs(twice[i] - want);
    maxRel = std::max(maxRel, want > 0 ? err / want : err);
    ASSERT_LE(err, 1e-6 * want + 1e-30) << "channel " << i;
  }
  std::printf("homogeneity, %zu lights: max rel err %.2e over %zu non-zero channels\n", n, maxRel,
              nonZero);
  EXPECT_GT(nonZero, once.size() / 4);
  EXPECT_EQ(ctx->glErrors(), 0u);
}

INSTANTIATE_TEST_SUITE_P(Lights, Linearity, ::testing::Values(1, 72, 1024));

}  // namespace
}  // namespace ls::render
