// The shadow passes on the GPU (headless EGL): cached maps give the image a full redraw gives,
// only moved lights are redrawn, the budget bounds a frame's redraws and says what waits, and a
// light's angular extent gives the penumbra of the patch of sky it stands for (checked against
// that patch as many hard point lights).
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "render_test_util.h"

namespace ls::render {
namespace {

constexpr int kW = 160, kH = 120;

glm::vec3 dir(double azimuthDeg, double elevationDeg) {
  const double a = azimuthDeg * test::kPi / 180.0, e = elevationDeg * test::kPi / 180.0;
  return glm::normalize(glm::vec3(static_cast<float>(std::cos(e) * std::cos(a)),
                                  static_cast<float>(std::cos(e) * std::sin(a)),
                                  static_cast<float>(std::sin(e))));
}

std::vector<float> frame(Renderer& r, const RenderSettings& s) {
  r.render(s);
  std::vector<float> img;
  r.readLinear(img);
  return img;
}

class ShadowUpdate : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_NO_FATAL_FAILURE(test::makeBuiltInRenderer(kW, kH, gl)); }
  test::BuiltInRenderer gl;
};

TEST_F(ShadowUpdate, ASteadyListRedrawsNothingAndEqualsAFullRedraw) {
  Renderer& r = *gl.renderer;
  const LightSet l = test::bandLights(24, 20, 3.0);
  RenderSettings s;
  s.toneMap = ToneMap::None;
  s.shadowMaps = 24;
  r.setLights(l);
  const std::vector<float> first = frame(r, s);
  EXPECT_TRUE(r.lastFrame().prepared);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 24u);
  for (int k = 0; k < 3; ++k) {
    const std::vector<float> again = frame(r, s);
    EXPECT_FALSE(r.lastFrame().prepared);
    EXPECT_EQ(r.lastFrame().shadowRedrawn, 0u);
    EXPECT_EQ(r.lastFrame().shadowMaps, 24u);
    EXPECT_EQ(again, first);
  }
  // The same list set again (a steady stream sends it every frame): nothing prepared or
  // redrawn; a list that differs in one light's colour is prepared, still nothing redrawn.
  r.setLights(l);
  EXPECT_EQ(frame(r, s), first);
  EXPECT_FALSE(r.lastFrame().prepared);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 0u);
  LightSet brighter = l;
  brighter.rgb[3] *= 2.0f;
  r.setLights(brighter);
  EXPECT_NE(frame(r, s), first);
  EXPECT_TRUE(r.lastFrame().prepared);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 0u);
  r.setLights(l);
  EXPECT_EQ(frame(r, s), first);
  // Without the cache every map is drawn every frame: the same image.
  s.cacheShadows = false;
  EXPECT_EQ(frame(r, s), first);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 24u);
  EXPECT_EQ(gl.ctx->glErrors(), 0u);
}

TEST_F(ShadowUpdate, MovedLightsAreRedrawnMostMovedFirstWithinTheBudget) {
  Renderer& r = *gl.renderer;
  LightSet l = test::bandLights(16, 25, 2.0);
  RenderSettings s;
  s.toneMap = ToneMap::None;
  s.shadowMaps = 16;
  s.shadowUpdateBudget = 3;
  r.setLights(l);
  frame(r, s);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 16u);  // never drawn: whatever the budget
  // Light 5 moves by 2 degrees: one map redrawn.
  l.direction[5] = glm::normalize(l.direction[5] + glm::vec3(0.035f, 0.0f, 0.0f));
  r.setLights(l);
  frame(r, s);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 1u);
  EXPECT_EQ(r.lastFrame().shadowStale, 0u);
  // Every light moves: 3 per frame, the rest waits and says so.
  for (glm::vec3& d : l.direction) d = glm::normalize(d + glm::vec3(0.0f, 0.03f, 0.0f));
  r.setLights(l);
  const std::vector<float> stale = frame(r, s);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 3u);
  EXPECT_EQ(r.lastFrame().shadowStale, 13u);
  std::size_t frames = 1;
  std::vector<float> caught;
  while (r.lastFrame().shadowStale > 0 && frames < 10) {
    caught = frame(r, s);
    ++frames;
  }
  EXPECT_EQ(frames, 6u);  // ceil(16 / 3)
  EXPECT_GE(r.lastFrame().shadowStaleFrames, 0u);
  // Caught up: the image of a full redraw.
  s.cacheShadows = false;
  const std::vector<float> full = frame(r, s);
  EXPECT_EQ(caught, full);
  EXPECT_NE(stale, full);
  EXPECT_EQ(gl.ctx->glErrors(), 0u);
}

TEST_F(ShadowUpdate, InvalidateRedrawsEveryMap) {
  Renderer& r = *gl.renderer;
  RenderSettings s;
  s.shadowMaps = 8;
  r.setLights(test::bandLights(8, 30, 1.0));
  frame(r, s);
  frame(r, s);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 0u);
  r.invalidateShadows();
  frame(r, s);
  EXPECT_EQ(r.lastFrame().shadowRedrawn, 8u);
}

// A cell light of angular radius alpha against its patch of sky as 64 point lights spread
// uniformly over the disc (each with 1/64 of the power), every one hard-shadowed: the image the
// extent should give. The extent-sized shadow must be nearer to it than the hard shadow.
TEST(Penumbra, ExtentSizedShadowIsNearerTheAreaLightThanAHardOne) {
  auto ctx = test::headless(kW, kH);
  ASSERT_TRUE(ctx);
  auto made = Renderer::create(*ctx, Scene::sphereAbovePlane({}));
  ASSERT_TRUE(made.ok()) << made.error();
  Renderer& r = *made.value();
  RenderSettings s;
  s.toneMap = ToneMap::None;
  s.shadowUpdateBudget = 0;
  for (double alphaDeg : {4.0, 10.0}) {
    const glm::vec3 centre = dir(30.0, 55.0);
    const glm::vec3 rgb(1.0f, 0.9f, 0.8f);
    // Reference: 64 points on the disc (golden-angle spiral, equal area per point).
    LightSet area;
    const glm::vec3 u = glm::normalize(glm::cross(centre, glm::vec3(0, 0, 1)));
    const glm::vec3 v = glm::cross(centre, u);
    const double alpha = alphaDeg * test::kPi / 180.0;
    for (int i = 0; i < 64; ++i) {
      const double rr = std::tan(alpha) * std::sqrt((i + 0.5) / 64.0);
      const double t = 2.39996323 * i;
      const glm::vec3 d = glm::normalize(centre + static_cast<float>(rr * std::cos(t)) * u +
                                         static_cast<float>(rr * std::sin(t)) * v);
      area.push(d, rgb / 64.0f);
    }
    s.shadowMaps = 64;
    s.clusterUnshadowed = false;
    r.setLights(area);
    const std::vector<float> reference = frame(r, s);
    LightSet one;
    one.push(centre, rgb);
    s.shadowMaps = 1;
    r.setLights(one);
    const std::vector<float> hard = frame(r, s);
    const float extent[1] = {static_cast<float>(alpha)};
    r.setLights(one, extent);
    const std::vector<float> soft = frame(r, s);
    s.softShadows = false;
    EXPECT_EQ(frame(r, s), hard);  // softShadows off: the extent is ignored
    s.softShadows = true;
    const test::ImageError eh = test::imageError(hard, reference);
    const test::ImageError es = test::imageError(soft, reference);
    std::printf("penumbra, alpha %.0f deg: image RMSE against 64 points: hard %.4f, "
                "extent-sized %.4f\n",
                alphaDeg, eh.rmseRel, es.rmseRel);
    EXPECT_LT(es.rmseRel, 0.75 * eh.rmseRel);
    for (float x : soft) ASSERT_TRUE(std::isfinite(x));
  }
  EXPECT_EQ(ctx->glErrors(), 0u);
}

}  // namespace
}  // namespace ls::render
