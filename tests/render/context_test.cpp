// GlContext and Renderer basics: headless EGL, no-display error, zero lights, bad lights,
// resize, the backdrop, image files, log-average.
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "ls/render/image_out.h"
#include "ls/render/tonemap.h"
#include "render_test_util.h"

namespace ls::render {
namespace {

TEST(GlContext, HeadlessIsOpenGl45Core) {
  auto ctx = test::headless(64, 48);
  ASSERT_TRUE(ctx);
  EXPECT_TRUE(ctx->headless());
  EXPECT_EQ(ctx->width(), 64);
  EXPECT_EQ(ctx->height(), 48);
  EXPECT_FALSE(ctx->rendererName().empty());
  EXPECT_FALSE(ctx->shouldClose());
  ctx->pollEvents();
  EXPECT_FALSE(ctx->takeKey().has_value());
  std::printf("renderer: %s, platform %s, vertex gl_Layer %d\n", ctx->rendererName().c_str(),
              ctx->platform().c_str(), ctx->hasVertexLayer() ? 1 : 0);
  EXPECT_EQ(ctx->glErrors(), 0u);
}

TEST(GlContext, NoDisplayWithoutHeadlessIsOneClearLine) {
  const char* saved = std::getenv("DISPLAY");
  const std::string keep = saved ? saved : "";
  const char* savedW = std::getenv("WAYLAND_DISPLAY");
  const std::string keepW = savedW ? savedW : "";
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  ContextOptions o;
  o.headless = false;
  auto c = GlContext::create(o);
  if (saved) setenv("DISPLAY", keep.c_str(), 1);
  if (savedW) setenv("WAYLAND_DISPLAY", keepW.c_str(), 1);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error(), "no display (DISPLAY unset); use --headless");
}

TEST(GlContext, BadSizeIsAnError) {
  ContextOptions o;
  o.headless = true;
  o.width = 0;
  auto c = GlContext::create(o);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("bad framebuffer size"), std::string::npos);
}

TEST(Renderer, ZeroLightsGiveABlackValidImage) {
  auto ctx = test::headless(80, 60);
  ASSERT_TRUE(ctx);
  auto r = Renderer::create(*ctx, Scene::builtIn({}));
  ASSERT_TRUE(r.ok()) << r.error();
  RenderSettings s;
  r.value()->setLights(LightSet{});
  r.value()->render(s);
  std::vector<float> lin;
  r.value()->readLinear(lin);
  ASSERT_EQ(lin.size(), 80u * 60u * 3u);
  for (float v : lin) ASSERT_EQ(v, 0.0f);
  std::vector<std::uint8_t> disp;
  r.value()->readDisplay(disp);
  ASSERT_EQ(disp.size(), 80u * 60u * 4u);
  for (std::size_t i = 0; i < disp.size(); i += 4) {
    ASSERT_EQ(disp[i], 0);
    ASSERT_EQ(disp[i + 3], 255);
  }
  EXPECT_TRUE(std::isfinite(r.value()->logAverageLuminance()));
  EXPECT_EQ(ctx->glErrors(), 0u);
}

TEST(Renderer, NonFiniteLightsAreDroppedNeverANanPixel) {
  auto ctx = test::headless(80, 60);
  ASSERT_TRUE(ctx);
  auto r = Renderer::create(*ctx, Scene::builtIn({}));
  ASSERT_TRUE(r.ok()) << r.error();
  LightSet l = test::bandLights(8, 20, 3.0);
  l.push({0, 0, 1}, {NAN, 1, 1});
  l.push({NAN, 0, 1}, {1, 1, 1});
  l.push({0, 0, 0}, {1, 1, 1});
  l.push({0, 0, 1}, {-1, 1, 1});
  l.push({0, 0, 1}, {INFINITY, 1, 1});
  r.value()->setLights(l);
  EXPECT_EQ(r.value()->droppedLights(), 5u);
  RenderSettings s;
  s.shadowMaps = 8;
  r.value()->render(s);
  EXPECT_EQ(r.value()->lastFrame().lights, 8u);
  std::vector<float> lin;
  r.value()->readLinear(lin);
  double sum = 0;
  for (float v : lin) {
    ASSERT_TRUE(std::isfinite(v));
    sum += v;
  }
  EXPECT_GT(sum, 0.0);
  EXPECT_EQ(ctx->glErrors(), 0u);
}

TEST(Renderer, FollowsAResizeAndDrawsTheBackdrop) {
  auto ctx = test::headless(64, 64);
  ASSERT_TRUE(ctx);
  auto r = Renderer::create(*ctx, Scene::builtIn({}));
  ASSERT_TRUE(r.ok()) << r.error();
  r.value()->setLights(test::bandLights(16, 20, 3.0));
  RenderSettings s;
  s.lightsView = true;
  r.value()->render(s);
  std::vector<std::uint8_t> a;
  r.value()->readDisplay(a);
  // The fisheye disc is grey, the corners black, and the dots bright.
  EXPECT_EQ(a[0], 0);
  int bright = 0;
  for (std::size_t i = 0; i < a.size(); i += 4) bright += a[i] > 128 || a[i + 2] > 128;
  EXPECT_GT(bright, 16);
  ctx->setHeadlessSize(100, 50);
  s.lightsView = false;
  s.lightsInset = true;
  r.value()->render(s);
  EXPECT_EQ(r.value()->width(), 100);
  EXPECT_EQ(r.value()->height(), 50);
  std::vector<float> lin;
  r.value()->readLinear(lin);
  EXPECT_EQ(lin.size(), 100u * 50u * 3u);
  EXPECT_EQ(ctx->glErrors(), 0u);
}

TEST(Renderer, AResizedFrameEqualsOneRenderedAtThatSize) {
  const LightSet l = test::bandLights(24, 20, 3.0);
  RenderSettings s;
  s.shadowMaps = 8;
  std::vector<float> resized, fresh;
  {
    auto ctx = test::headless(64, 64);
    ASSERT_TRUE(ctx);
    auto r = Renderer::create(*ctx, Scene::builtIn({}));
    ASSERT_TRUE(r.ok()) << r.error();
    test::renderLinear(*ctx, *r.value(), l, s);
    ctx->setHeadlessSize(120, 90);
    resized = test::renderLinear(*ctx, *r.value(), l, s);
    EXPECT_EQ(r.value()->width(), 120);
    EXPECT_EQ(r.value()->height(), 90);
    EXPECT_EQ(ctx->glErrors(), 0u);
  }
  {
    auto ctx = test::headless(120, 90);
    ASSERT_TRUE(ctx);
    auto r = Renderer::create(*ctx, Scene::builtIn({}));
    ASSERT_TRUE(r.ok()) << r.error();
    fresh = test::renderLinear(*ctx, *r.value(), l, s);
  }
  ASSERT_EQ(resized.size(), 120u * 90u * 3u);
  ASSERT_EQ(fresh.size(), resized.size());
  double sum = 0;
  for (std::size_t i = 0; i < fresh.size(); ++i) {
    ASSERT_EQ(resized[i], fresh[i]) << "channel " << i;
    sum += fresh[i];
  }
  EXPECT_GT(sum, 0.0);
}

TEST(Renderer, LogAverageMatchesTheCpuOverCoveredPixels) {
  auto ctx = test::headless(96, 72);
  ASSERT_TRUE(ctx);
  // Every covered pixel of this view is lit (no shadows, the sky reaches the whole upper
  // half of the sphere), so Y > 0 tells covered pixels here.
  auto r = Renderer::create(*ctx, Scene::sphereAbovePlane({}));
  ASSERT_TRUE(r.ok()) << r.error();
  RenderSettings s;
  s.shadowMaps = 0;
  const std::vector<float> lin = test::renderLinear(*ctx, *r.value(), test::skyLights(64), s);
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < lin.size(); i += 3) {
    const double y = test::lum(&lin[i]);
    if (y <= 0) continue;  // background
    sum += std::log(kLogAverageDelta + y);
    ++count;
  }
  ASSERT_GT(count, 0u);
  EXPECT_NEAR(r.value()->logAverageLuminance(), sum / static_cast<double>(count), 1e-3);
}

TEST(ImageOut, PngAndExrRoundTrip) {
  const auto dir = std::filesystem::temp_directory_path() / ("ls_render_io_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::vector<float> rgb(5 * 3 * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = 0.25f * static_cast<float>(i) + 1e-3f;
  ASSERT_TRUE(writeExr(dir / "a.exr", 5, 3, rgb).ok());
  auto back = readExr(dir / "a.exr");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->width, 5);
  EXPECT_EQ(back->height, 3);
  EXPECT_EQ(back->rgb, rgb);
  std::vector<std::uint8_t> rgba(5 * 3 * 4, 200);
  ASSERT_TRUE(writePng(dir / "a.png", 5, 3, rgba).ok());
  EXPECT_GT(std::filesystem::file_size(dir / "a.png"), 8u);
  EXPECT_FALSE(writePng(dir / "b.png", 5, 4, rgba).ok());
  EXPECT_FALSE(writeExr(dir / "nodir" / "c.exr", 5, 3, rgb).ok());
  EXPECT_FALSE(readExr(dir / "missing.exr").ok());
  std::filesystem::remove_all(dir);
}

TEST(Scene, MissingAndBrokenFilesAreOneLineErrors) {
  auto missing = Scene::load("/nonexistent/model.glb", {});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().find('\n'), std::string::npos);
  EXPECT_NE(missing.error().find("no such file"), std::string::npos);
  const auto bad = std::filesystem::temp_directory_path() / ("ls_broken_" + std::to_string(getpid()) + ".glb");
  {
    std::FILE* f = std::fopen(bad.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fputs("glTF this is not a model", f);
    std::fclose(f);
  }
  auto broken = Scene::load(bad, {});
  std::filesystem::remove(bad);
  ASSERT_FALSE(broken.ok());
  EXPECT_EQ(broken.error().find('\n'), std::string::npos);
}

TEST(Scene, LoadsTheDracoBunnyZUpOnTheGround) {
  SceneOptions o;
  o.roughness = 0.3f;
  auto s = Scene::load(std::filesystem::path(LS_DATA_DIR) / "models" / "bunny.glb", o);
  ASSERT_TRUE(s.ok()) << s.error();
  ASSERT_GE(s->meshes().size(), 2u);  // bunny + ground
  EXPECT_NEAR(s->bounds().min.z, 0.0f, 1e-4f);
  EXPECT_FLOAT_EQ(s->meshes()[0].material.roughness, 0.3f);
  const Scene b = Scene::builtIn({});
  EXPECT_TRUE(b.warning().empty()) << b.warning();
  SceneOptions noGround;
  noGround.ground = false;
  EXPECT_EQ(Scene::builtIn(noGround).meshes().size() + 1, b.meshes().size());
}

}  // namespace
}  // namespace ls::render
