#pragma once
// Shared helpers of the GL tests: a headless context, light lists, a CPU reference of the
// sphere-above-plane scene and image error metrics.
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>

#include "ls/core/lights.h"
#include "ls/core/polar_map.h"
#include "ls/render/context.h"
#include "ls/render/renderer.h"
#include "ls/render/scene.h"

namespace ls::render::test {

inline constexpr double kPi = 3.14159265358979323846;

inline std::unique_ptr<GlContext> headless(int w, int h) {
  ContextOptions o;
  o.headless = true;
  o.width = w;
  o.height = h;
  auto c = GlContext::create(o);
  if (!c.ok()) {
    ADD_FAILURE() << "headless EGL context: " << c.error();
    return nullptr;
  }
  return std::move(c.value());
}

/// n lights over the upper hemisphere, elevation in [minElevDeg, 85] deg (spherical Fibonacci
/// restricted to the band), rgb varying per light, total luminance about `total`.
/// A headless context and a renderer of the built-in scene: what the GL test fixtures set up.
struct BuiltInRenderer {
  std::unique_ptr<GlContext> ctx;
  std::unique_ptr<Renderer> renderer;
};
inline void makeBuiltInRenderer(int w, int h, BuiltInRenderer& out) {
  out.ctx = headless(w, h);
  ASSERT_TRUE(out.ctx);
  auto r = Renderer::create(*out.ctx, Scene::builtIn({}));
  ASSERT_TRUE(r.ok()) << r.error();
  out.renderer = std::move(r.value());
}

inline LightSet bandLights(std::size_t n, double minElevDeg, double total, unsigned salt = 0) {
  LightSet s;
  const double zMin = std::sin(minElevDeg * kPi / 180.0), zMax = std::sin(85.0 * kPi / 180.0);
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double t = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double z = zMin + (zMax - zMin) * t;
    const double r = std::sqrt(1.0 - z * z);
    const double phi = golden * static_cast<double>(i + 7 * salt) + 0.3 * salt;
    const glm::vec3 d(static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)),
                      static_cast<float>(z));
    const double k = total / static_cast<double>(n);
    const float a = static_cast<float>(k * (0.6 + 0.4 * std::sin(1.7 * static_cast<double>(i) + salt)));
    const float b = static_cast<float>(k * (0.6 + 0.4 * std::cos(2.3 * static_cast<double>(i) + salt)));
    s.push(glm::normalize(d), glm::vec3(a, 0.5f * (a + b), b));
  }
  return s;
}

/// A sky with a sun (about half the power in the sun disc), importance-sampled by ls_core into
/// `n` equal-luminance ordered lights: a realistic stream frame.
inline LightSet skyLights(std::size_t n) {
  PolarMap map(360, 90);
  for (int i = 0; i < map.height; ++i) {
    const double theta = (i + 0.5) * (kPi / 2) / map.height;
    for (int j = 0; j < map.width; ++j) {
      const double phi = (j + 0.5) * 2 * kPi / map.width;
      float* c = map.cell(j, i);
      const double sky = 0.4 + 0.6 * std::cos(theta);
      c[0] = static_cast<float>(0.35 * sky);
      c[1] = static_cast<float>(0.5 * sky);
      c[2] = static_cast<float>(0.8 * sky);
      // Sun at theta 45 deg, phi 60 deg: a 3-degree disc.
      const glm::dvec3 d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      const double ts = kPi / 4, ps = kPi / 3;
      const glm::dvec3 sun(std::sin(ts) * std::cos(ps), std::sin(ts) * std::sin(ps), std::cos(ts));
      if (glm::dot(d, sun) > std::cos(3.0 * kPi / 180.0)) {
        c[0] += 300.0f;
        c[1] += 280.0f;
        c[2] += 240.0f;
      }
    }
  }
  SampleOptions o;
  o.count = n;
  return sampleLights(map, o).lights;
}

inline LightSet concat(const LightSet& a, const LightSet& b) {
  LightSet s = a;
  for (std::size_t i = 0; i < b.size(); ++i) s.push(b.direction[i], b.rgb[i]);
  return s;
}

inline double lum(const float* p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

/// Renders and returns the linear image (top-down rows); asserts no GL error.
inline std::vector<float> renderLinear(GlContext& ctx, Renderer& r, const LightSet& lights,
                                       RenderSettings s) {
  s.toneMap = ToneMap::None;
  // Every map that moved is redrawn now: each image is exact for its list, whatever came
  // before it (the default budget spreads the redraws of a changed list over frames).
  s.shadowUpdateBudget = 0;
  r.setLights(lights);
  r.render(s);
  std::vector<float> img;
  r.readLinear(img);
  EXPECT_EQ(ctx.glErrors(), 0u);
  return img;
}

struct ImageError {
  double maxRel = 0;   ///< max |a - b| (luminance) / mean luminance of b
  double meanRel = 0;  ///< mean |a - b| (luminance) / mean luminance of b
  double rmseRel = 0;  ///< RMSE (luminance) / mean luminance of b
};

/// Error of `a` against `b` over pixels where b or a is covered (non-zero).
inline ImageError imageError(const std::vector<float>& a, const std::vector<float>& b) {
  ImageError e;
  double sumB = 0, sumAbs = 0, sumSq = 0, maxAbs = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i + 2 < b.size(); i += 3) {
    const double la = lum(&a[i]), lb = lum(&b[i]);
    if (la == 0 && lb == 0) continue;
    ++count;
    sumB += lb;
    const double d = std::abs(la - lb);
    sumAbs += d;
    sumSq += d * d;
    maxAbs = std::max(maxAbs, d);
  }
  if (count == 0 || sumB <= 0) return e;
  const double mean = sumB / static_cast<double>(count);
  e.maxRel = maxAbs / mean;
  e.meanRel = sumAbs / static_cast<double>(count) / mean;
  e.rmseRel = std::sqrt(sumSq / static_cast<double>(count)) / mean;
  return e;
}

/// World ray of pixel (x, y), rows top-down, for the scene camera at w x h.
struct Ray {
  glm::dvec3 origin, dir;
};
inline Ray pixelRay(const Camera& cam, int w, int h, int x, int y) {
  const glm::mat4 vp =
      glm::perspective(glm::radians(cam.fovYDegrees), static_cast<float>(w) / static_cast<float>(h),
                       cam.nearPlane, cam.farPlane) *
      glm::lookAt(cam.eye, cam.target, cam.up);
  const glm::dmat4 inv = glm::inverse(glm::dmat4(vp));
  const double nx = (x + 0.5) / w * 2 - 1, ny = 1 - (y + 0.5) / h * 2;
  glm::dvec4 a = inv * glm::dvec4(nx, ny, -1, 1), b = inv * glm::dvec4(nx, ny, 1, 1);
  a /= a.w;
  b /= b.w;
  return {glm::dvec3(a), glm::normalize(glm::dvec3(b - a))};
}

/// Distance from the line p + t d (t > 0, d unit) to c; +inf when c is behind p.
inline double rayDistance(const glm::dvec3& p, const glm::dvec3& d, const glm::dvec3& c) {
  const glm::dvec3 pc = c - p;
  const double t = glm::dot(pc, d);
  if (t <= 0) return INFINITY;
  return glm::length(pc - t * d);
}

}  // namespace ls::render::test
