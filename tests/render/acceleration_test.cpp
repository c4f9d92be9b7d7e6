// The paper's accelerations, each against the full computation, images of the built-in scene
// (bunny, glossy sphere, ground) under a sky with a sun, linear output:
//  - region culling (4.1) loops a fragment over its normal's region list only: exact (the lists
//    hold every light that can reach a normal of the region), so the image equals the full loop
//    to float precision (another summation order);
//  - the glossy L/H sets (4.2) shade the glossy lobe with a set H of n_H lights (forced here: the
//    fold, and the paper's first n_H lights rescaled by N / n_H): an approximation, its error
//    measured and bounded;
//  - with S < N shadow maps, lights beyond S either unshadowed or clustered onto S maps (4.3):
//    both measured against every light shadowed, and the default (RenderSettings) must be the
//    one with the lower error.
// Errors are on luminance, relative to the reference image's mean over covered pixels
// (test::imageError): mean, RMSE and max.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "render_test_util.h"

namespace ls::render {
namespace {

constexpr int kW = 160, kH = 120;

class Accelerations : public ::testing::Test {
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

TEST_F(Accelerations, RegionCullingEqualsTheFullLoop) {
  for (std::size_t n : {72u, 1024u}) {
    const LightSet l = test::skyLights(n);
    RenderSettings s;  // 16 clustered shadow maps, L/H sets
    s.regionCulling = false;
    const std::vector<float> full = test::renderLinear(*ctx, *renderer, l, s);
    s.regionCulling = true;
    const std::vector<float> culled = test::renderLinear(*ctx, *renderer, l, s);
    const std::size_t perRegion = renderer->lastFrame().meanRegionLights;
    double maxRel = 0;
    for (std::size_t i = 0; i < full.size(); ++i) {
      const double err = std::abs(static_cast<double>(culled[i]) - full[i]);
      maxRel = std::max(maxRel, full[i] > 0 ? err / full[i] : err);
      ASSERT_LE(err, 1e-5 * full[i] + 1e-30) << "channel " << i;
    }
    const test::ImageError e = test::imageError(culled, full);
    std::printf("region culling, %zu lights: %zu lights per region on average; max rel err per "
                "channel %.2e, image mean %.2e max %.2e\n",
                n, perRegion, maxRel, e.meanRel, e.maxRel);
    EXPECT_LT(perRegion, n);  // it culls
  }
  EXPECT_EQ(ctx->glErrors(), 0u);
}

// A forced H (glossyHigh) of min(64, N/4) lights: the fold (RenderSettings default) and the
// paper's prefix, both approximations, the fold no worse than the prefix. Whether a set is used
// by default is the rule's choice (tests/render/glossy_bound_test.cpp).
TEST_F(Accelerations, GlossySetsErrorIsBounded) {
  for (std::size_t n : {216u, 1024u}) {
    const LightSet l = test::skyLights(n);
    RenderSettings s;
    s.shadowMaps = 0;  // the lobe's light sets alone
    s.glossySets = false;
    const std::vector<float> full = test::renderLinear(*ctx, *renderer, l, s);
    s.glossySets = true;
    s.glossyHigh = std::min<std::size_t>(64, n / 4);
    const std::vector<float> sets = test::renderLinear(*ctx, *renderer, l, s);
    const std::size_t nH = renderer->lastFrame().glossyLights;
    s.glossyPrefix = true;
    const std::vector<float> prefix = test::renderLinear(*ctx, *renderer, l, s);
    const test::ImageError e = test::imageError(sets, full);
    const test::ImageError p = test::imageError(prefix, full);
    std::printf("L/H sets, %zu lights, n_H = %zu: fold image error mean %.4f rmse %.4f max %.4f; "
                "prefix mean %.4f rmse %.4f max %.4f\n",
                n, nH, e.meanRel, e.rmseRel, e.maxRel, p.meanRel, p.rmseRel, p.maxRel);
    EXPECT_EQ(nH, s.glossyHigh);
    EXPECT_GT(e.meanRel, 0.0);  // it is an approximation: the lobe sees fewer lights
    EXPECT_LT(e.meanRel, 0.02);
    EXPECT_LT(e.rmseRel, 0.05);
    EXPECT_LE(e.rmseRel, p.rmseRel);
  }
  EXPECT_EQ(ctx->glErrors(), 0u);
}

struct ShadowModes {
  test::ImageError clustered, unshadowed;
  std::size_t clusterMaps = 0;  // maps the clustering used (<= S)
};

ShadowModes shadowModes(GlContext& ctx, Renderer& r, const LightSet& l, std::size_t maps) {
  RenderSettings s;
  s.shadowMapSize = 256;  // 144 layers; the comparison is between modes at one map size
  s.glossySets = false;   // the shadows alone
  s.shadowMaps = l.size();
  const std::vector<float> all = test::renderLinear(ctx, r, l, s);
  EXPECT_EQ(r.lastFrame().shadowMaps, l.size());
  s.shadowMaps = maps;
  s.clusterUnshadowed = true;
  const std::vector<float> clustered = test::renderLinear(ctx, r, l, s);
  const std::size_t clusterMaps = r.lastFrame().shadowMaps;
  EXPECT_LE(clusterMaps, maps);
  EXPECT_GE(2 * clusterMaps, maps);  // most of the budget in use
  s.clusterUnshadowed = false;
  const std::vector<float> unshadowed = test::renderLinear(ctx, r, l, s);
  EXPECT_EQ(r.lastFrame().shadowMaps, maps);
  return {test::imageError(clustered, all), test::imageError(unshadowed, all), clusterMaps};
}

// The default must be the mode with the lower error, on both light fields.
void checkDefault(GlContext& ctx, Renderer& r, const LightSet& lights, const char* name) {
  const bool defaultClusters = RenderSettings{}.clusterUnshadowed;
  for (std::size_t maps : {16u, 48u}) {
    const ShadowModes m = shadowModes(ctx, r, lights, maps);
    std::printf("%s, %zu lights, %zu maps, vs all shadowed: clustered (%zu maps) mean %.4f "
                "rmse %.4f max %.4f; unshadowed beyond S mean %.4f rmse %.4f max %.4f\n",
                name, lights.size(), maps, m.clusterMaps, m.clustered.meanRel, m.clustered.rmseRel,
                m.clustered.maxRel, m.unshadowed.meanRel, m.unshadowed.rmseRel,
                m.unshadowed.maxRel);
    const test::ImageError& chosen = defaultClusters ? m.clustered : m.unshadowed;
    const test::ImageError& other = defaultClusters ? m.unshadowed : m.clustered;
    EXPECT_LE(chosen.meanRel, other.meanRel);
    EXPECT_LE(chosen.rmseRel, other.rmseRel);
    EXPECT_LT(chosen.meanRel, 0.05);
  }
  EXPECT_EQ(ctx.glErrors(), 0u);
}

TEST_F(Accelerations, DefaultForLightsBeyondSIsTheLowerErrorUnderASun) {
  checkDefault(*ctx, *renderer, test::skyLights(144), "sky + sun");
}

TEST_F(Accelerations, DefaultForLightsBeyondSIsTheLowerErrorWithoutASun) {
  checkDefault(*ctx, *renderer, test::bandLights(144, 15, 3.0), "band (no sun)");
}

}  // namespace
}  // namespace ls::render
