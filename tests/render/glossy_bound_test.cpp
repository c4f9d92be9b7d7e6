// The render approximations stay in a bound (issue 17, part 5): with the shadow budget covering
// the lights (S = N, every light its own map), the default image (RenderSettings defaults:
// region culling, the glossy-set rule) is within 1 % RMSE of the full computation (every
// light, its own shadow map, no region culling, no glossy set) at every light count of the
// levels, 8 to 1944, for an equal-power prefix and a cell-weighted level of one map.
//
// The map is a procedural one (ls_core "high-sun", a sun at 30 deg from the zenith over a sky),
// neither of the bundled maps the rule was tuned or checked on. Lights: the map importance-
// sampled into 1944 ordered lights (ls_core defaults); equal list n = its progressive prefix
// (rgb x 1944/n), cell list n = its first n directions, each carrying the power of its own
// spherical Voronoi cell (CellWeighter), as the stream's levels do. Shadow maps of 256^2 texels
// in both images (1944 layers of 512^2 would be 2 GiB on llvmpipe), 160 x 120 pixels.
// Error (test::imageError): RMS of the per-pixel luminance difference of the linear images over
// the full image's mean luminance, covered pixels.
//
// The bound can fail: the paper's H (the first n_H lights rescaled by N/n_H, the default before
// the rule) breaks it (PaperPrefixSetsBreakTheBound), and the rule's accuracy gate alone, with its
// pay gate open, must still hold it (AccuracyGateAloneStaysInTheBound).
#include <cstdio>
#include <span>
#include <string>

#include <gtest/gtest.h>

#include "ls/core/cell_weights.h"
#include "ls/core/lights.h"
#include "ls/core/procedural_maps.h"
#include "render_test_util.h"

namespace ls::render {
namespace {

constexpr int kW = 160, kH = 120;
constexpr double kBound = 0.01;
constexpr std::size_t kCounts[] = {8, 24, 72, 216, 648, 1944};

struct Lists {
  PolarMap map;
  LightSet all;  // 1944 ordered equal-power lights
};

const Lists& lists() {
  static const Lists l = [] {
    Lists x;
    x.map = *proceduralMap("high-sun");
    SampleOptions o;
    o.count = 1944;
    x.all = sampleLights(x.map, o).lights;
    return x;
  }();
  return l;
}

LightSet equalList(std::size_t n) { return lists().all.prefix(n); }

LightSet cellList(std::size_t n) {
  const Lists& l = lists();
  CellWeighter w(l.map.width, l.map.height);
  return w.weight(l.map, std::span<const glm::vec3>(l.all.direction.data(), n));
}

class GlossyBound : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(test::makeBuiltInRenderer(kW, kH, gl));
    ctx = gl.ctx.get();
    renderer = gl.renderer.get();
  }
  RenderSettings covering(std::size_t n) const {
    RenderSettings s;
    s.shadowMaps = n;
    s.shadowMapSize = 256;
    return s;
  }
  // The error of `s` against the full computation for `lights`.
  test::ImageError against(const LightSet& lights, RenderSettings s) {
    RenderSettings full = covering(lights.size());
    full.regionCulling = false;
    full.glossySets = false;
    const std::vector<float> ref = test::renderLinear(*ctx, *renderer, lights, full);
    EXPECT_EQ(renderer->lastFrame().shadowMaps, lights.size());
    const std::vector<float> img = test::renderLinear(*ctx, *renderer, lights, s);
    EXPECT_EQ(renderer->lastFrame().shadowMaps, lights.size());
    return test::imageError(img, ref);
  }
  void checkDefault(const char* name, LightSet (*make)(std::size_t)) {
    for (std::size_t n : kCounts) {
      const LightSet l = make(n);
      const test::ImageError e = against(l, covering(n));
      std::printf("%s %zu lights, defaults (n_H %zu): rmse %.5f max %.5f\n", name, n,
                  renderer->lastFrame().glossyLights, e.rmseRel, e.maxRel);
      EXPECT_LE(e.rmseRel, kBound) << name << " " << n << " lights";
    }
  }
  test::BuiltInRenderer gl;
  GlContext* ctx = nullptr;
  Renderer* renderer = nullptr;
};

TEST_F(GlossyBound, DefaultStaysWithinOnePercentOnEqualLights) {
  checkDefault("equal", equalList);
}

TEST_F(GlossyBound, DefaultStaysWithinOnePercentOnCellLevels) {
  checkDefault("cells", cellList);
}

// The rule's accuracy gate (glossyLobeError <= glossyTolerance) holds the bound by itself where
// it admits a set: the pay gate, closed by default, opened.
TEST_F(GlossyBound, AccuracyGateAloneStaysInTheBound) {
  std::size_t admitted = 0;
  for (const char* name : {"equal", "cells"}) {
    for (std::size_t n : {72u, 216u, 648u}) {
      const LightSet l = std::string(name) == "equal" ? equalList(n) : cellList(n);
      RenderSettings s = covering(n);
      s.glossyMinLights = 0;
      const test::ImageError e = against(l, s);
      const FrameInfo& info = renderer->lastFrame();
      std::printf("%s %zu lights, accuracy gate: n_H %zu, estimate %.5f, rmse %.5f max %.5f\n",
                  name, n, info.glossyLights, info.glossyError, e.rmseRel, e.maxRel);
      if (info.glossyLights < n) ++admitted;
      EXPECT_LE(e.rmseRel, kBound) << name << " " << n << " lights";
    }
  }
  EXPECT_GT(admitted, 0u);  // the gate admits sets somewhere: this case tests something
}

// The metric sees the glossy sets' error: the paper's prefix H at the old default n_H breaks
// the bound on both lists (the default before this rule would fail the cases above).
TEST_F(GlossyBound, PaperPrefixSetsBreakTheBound) {
  for (const char* name : {"equal", "cells"}) {
    const std::size_t n = 24;
    const LightSet l = std::string(name) == "equal" ? equalList(n) : cellList(n);
    RenderSettings s = covering(n);
    s.glossyPrefix = true;
    s.glossyHigh = 8;  // min(64, max(8, N / 4))
    const test::ImageError e = against(l, s);
    std::printf("%s %zu lights, prefix H of 8: rmse %.5f max %.5f\n", name, n, e.rmseRel,
                e.maxRel);
    EXPECT_GT(e.rmseRel, kBound) << name;
  }
}

}  // namespace
}  // namespace ls::render
