// The environment image behind the scene (Renderer::setBackdrop, BackdropPass): with tone map
// none, every background pixel holds the image's radiance in its view ray's direction (the dim
// ground below the horizon), every geometry pixel is bit for bit what it is without the
// backdrop, the log-average over the objects is unchanged, and no pixel is NaN.
#include <cmath>
#include <optional>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "render/render_test_util.h"

namespace ls::render {
namespace {

using test::kPi;

constexpr int kW = 160, kH = 120;
constexpr int kEnvW = 64, kEnvH = 16;
constexpr int kBlockW = 8, kBlockH = 4;  // the image is constant over blocks of texels

// A block's radiance: colours over 6 orders of magnitude.
glm::vec3 blockValue(int bu, int bv, float gain) {
  const float mag = std::pow(10.0f, static_cast<float>((bu * 3 + bv) % 7) - 3.0f);
  const float u = static_cast<float>(bu), v = static_cast<float>(bv);
  return gain * mag * glm::vec3(1.0f + 0.1f * u, 0.5f + 0.2f * v, 0.25f + 0.05f * (u + v));
}

EnvImage blockImage(float gain) {
  EnvImage e;
  e.width = kEnvW;
  e.height = kEnvH;
  e.rgb.resize(3 * kEnvW * kEnvH);
  for (int v = 0; v < kEnvH; ++v)
    for (int u = 0; u < kEnvW; ++u) {
      const glm::vec3 c = blockValue(u / kBlockW, v / kBlockH, gain);
      for (int k = 0; k < 3; ++k) e.rgb[3 * (v * kEnvW + u) + k] = c[k];
    }
  return e;
}

// The view ray of pixel (x, y) (rows top-down) of the scene camera.
glm::dvec3 rayOf(const Camera& cam, int x, int y) {
  const glm::dmat4 vp =
      glm::perspective(glm::radians(static_cast<double>(cam.fovYDegrees)),
                       static_cast<double>(kW) / kH, static_cast<double>(cam.nearPlane),
                       static_cast<double>(cam.farPlane)) *
      glm::lookAt(glm::dvec3(cam.eye), glm::dvec3(cam.target), glm::dvec3(cam.up));
  const glm::dmat4 inv = glm::inverse(vp);
  const double nx = 2.0 * (x + 0.5) / kW - 1.0, ny = 2.0 * ((kH - 1 - y) + 0.5) / kH - 1.0;
  glm::dvec4 a = inv * glm::dvec4(nx, ny, -1.0, 1.0), b = inv * glm::dvec4(nx, ny, 1.0, 1.0);
  return glm::normalize(glm::dvec3(b) / b.w - glm::dvec3(a) / a.w);
}

// The expected radiance in direction d, or nullopt within a texel of a block edge (bilinear
// filtering blends blocks there).
std::optional<glm::vec3> expected(const glm::dvec3& d) {
  double phi = std::atan2(d.y, d.x);
  if (phi < 0) phi += 2 * kPi;
  const double s = phi / (2 * kPi) * kEnvW;             // texel space, columns
  const double t = d.z >= 0 ? std::acos(std::min(1.0, d.z)) / (kPi / 2) * kEnvH : kEnvH;
  if (std::abs(d.z) < 0.01) return std::nullopt;  // the horizon: float and double may disagree
  const double fu = std::fmod(s, kBlockW);
  if (fu < 1.0 || fu > kBlockW - 1.0) return std::nullopt;
  const int bu = static_cast<int>(s / kBlockW) % (kEnvW / kBlockW);
  if (d.z >= 0) {
    // Within a texel of a block row's edge, except at the zenith and the horizon, where the
    // rows clamp to the first / last block row.
    const double fv = std::fmod(t, kBlockH);
    if ((fv < 1.0 && t >= 1.0) || (fv > kBlockH - 1.0 && t <= kEnvH - 1.0)) return std::nullopt;
    const int bv = std::min(kEnvH / kBlockH - 1, static_cast<int>(t / kBlockH));
    return blockValue(bu, bv, 1.0f);
  }
  return kBackdropGroundFactor * blockValue(bu, kEnvH / kBlockH - 1, 1.0f);
}

TEST(Backdrop, BackgroundIsTheImageGeometryIsUnchanged) {
  // The built-in scene seen from low down, looking a little up: sky above, the ground plane
  // and the objects, and below the horizon beyond the plane's edge.
  test::BuiltInRenderer b;
  b.ctx = test::headless(kW, kH);
  ASSERT_TRUE(b.ctx);
  Scene scene = Scene::builtIn({});
  scene.camera().eye = {0.0f, -5.0f, 0.6f};
  scene.camera().target = {0.0f, 0.0f, 1.2f};
  scene.camera().fovYDegrees = 70.0f;
  auto created = Renderer::create(*b.ctx, scene);
  ASSERT_TRUE(created.ok()) << created.error();
  b.renderer = std::move(created.value());
  Renderer& r = *b.renderer;
  const Camera cam = scene.camera();
  const LightSet lights = test::bandLights(24, 20.0, 3.0);
  RenderSettings s;
  s.shadowMaps = 4;
  const std::vector<float> none = test::renderLinear(*b.ctx, r, lights, s);
  const double logNone = r.logAverageLuminance();
  r.setBackdrop(blockImage(1.0f));
  const std::vector<float> withA = test::renderLinear(*b.ctx, r, lights, s);
  const double logA = r.logAverageLuminance();
  r.setBackdrop(blockImage(3.0f));
  const std::vector<float> withB = test::renderLinear(*b.ctx, r, lights, s);
  ASSERT_EQ(none.size(), 3u * kW * kH);
  EXPECT_EQ(logA, logNone);  // the backdrop's alpha 0 keeps it out of the average

  int background = 0, geometry = 0, checked = 0, ground = 0, sky = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const std::size_t p = 3 * (static_cast<std::size_t>(y) * kW + x);
      for (int k = 0; k < 3; ++k) ASSERT_FALSE(std::isnan(withA[p + k])) << x << "," << y;
      // A pixel the image reaches changes with the image (B = 3 A, never 0): background.
      const bool isBackground = withA[p] != withB[p] || withA[p + 1] != withB[p + 1];
      if (!isBackground) {
        ++geometry;
        for (int k = 0; k < 3; ++k) EXPECT_EQ(withA[p + k], none[p + k]) << x << "," << y;
        continue;
      }
      ++background;
      for (int k = 0; k < 3; ++k) EXPECT_EQ(none[p + k], 0.0f) << "background " << x << "," << y;
      const glm::dvec3 d = rayOf(cam, x, y);
      const std::optional<glm::vec3> want = expected(d);
      if (!want) continue;
      ++checked;
      ++(d.z < 0 ? ground : sky);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(withA[p + k], (*want)[k], 2e-3f * (*want)[k] + 1e-9f)
            << "pixel " << x << "," << y << " channel " << k << " dir " << d.x << " " << d.y
            << " " << d.z;
    }
  // Sky, ground plane and objects: every kind of pixel is exercised.
  EXPECT_GT(background, kW * kH / 10);
  EXPECT_GT(geometry, kW * kH / 10);
  EXPECT_GT(checked, background / 4);
  EXPECT_GT(sky, kW * kH / 20);
  EXPECT_GT(ground, 0);
  std::printf("background %d (checked %d: sky %d, below the horizon %d), geometry %d\n",
              background, checked, sky, ground, geometry);

  // Off: the backdrop setting or an empty image draws nothing.
  RenderSettings off = s;
  off.backdrop = false;
  EXPECT_EQ(test::renderLinear(*b.ctx, r, lights, off), none);
  r.setBackdrop({});
  EXPECT_EQ(test::renderLinear(*b.ctx, r, lights, s), none);
}

TEST(Backdrop, NonFiniteImageValuesDrawAsZero) {
  test::BuiltInRenderer b;
  ASSERT_NO_FATAL_FAILURE(test::makeBuiltInRenderer(kW, kH, b));
  EnvImage e = blockImage(1.0f);
  for (std::size_t k = 0; k < e.rgb.size(); k += 7) e.rgb[k] = std::nanf("");
  for (std::size_t k = 3; k < e.rgb.size(); k += 11) e.rgb[k] = INFINITY;
  for (std::size_t k = 5; k < e.rgb.size(); k += 13) e.rgb[k] = -1.0f;
  b.renderer->setBackdrop(e);
  const std::vector<float> img =
      test::renderLinear(*b.ctx, *b.renderer, test::bandLights(8, 20.0, 1.0), RenderSettings{});
  for (float v : img) {
    EXPECT_TRUE(std::isfinite(v));
    EXPECT_GE(v, 0.0f);
  }
}

}  // namespace
}  // namespace ls::render
