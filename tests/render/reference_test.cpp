// The renderer against ls_core's CPU reference (reference.h): the paper's Figure-6 scene, a
// Lambert sphere (radius 1, centre 1.5 above z = 0) over a plane, lit by a known light list.
// Every plane pixel of the linear float output (no tone mapping) must match albedo / pi times
// shadowEstimate(list) at the point the pixel sees, with and without shadows.
//
// Stated per-pixel tolerance (luminance, the plane's albedo 0.5 and normal +z):
//   |I_gl - I_ref| <= 2e-5 I_unshadowed + (albedo / pi) Sum_{k in edge(p)} Y(rgb_k) d_k.z
// where edge(p) are the lights whose shadow boundary passes within delta of p: the light ray
// from p passes the sphere centre at a distance within delta of the radius (the shadow map's
// normal offset of 1.5 texels plus the 3x3-texel PCF tent plus the tessellation, taken as
// delta = 3 shadow texels of the fitted orthographic projection). Away from every shadow edge
// the renderer must agree to float precision; within delta of one, up to that light's share.
// Shadows where the reference has them: the mean fraction of the light the sphere blocks over
// the plane pixels agrees within 2 %, and (one light) so does the fraction of plane pixels in
// shadow (at least half the light blocked).
// The sphere itself (convex, nothing above it) must not shadow its own lit side (no acne):
// sphere pixels match the unshadowed E(n) within 1 % + 0.2 % of each lit light's rgb (the
// tessellation's normals) plus the share of lights within 10 degrees of its terminator.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "ls/core/reference.h"
#include "render_test_util.h"

namespace ls::render {
namespace {

constexpr int kW = 320, kH = 240;  // 160 x 120 leaves too few shadow pixels for 2 %
constexpr float kHalf = 4.0f;  // the plane spans [-4, 4]^2
constexpr double kAlbedo = 0.5;
constexpr double kRelTol = 2e-5;
// A plane pixel is in shadow when the sphere blocks at least half the light it would get.
constexpr double kShadowed = 0.5;

struct PlanePixel {
  std::size_t index;  // pixel index (row-major, top-down)
  glm::dvec3 point;   // where the pixel's ray meets z = 0
};

// Plane pixels whose ray meets the plane inside it (a pixel off its edges), not through the
// sphere (with a margin for the tessellated silhouette).
std::vector<PlanePixel> planePixels(const Scene& scene) {
  std::vector<PlanePixel> out;
  const glm::dvec3 centre(0.0, 0.0, 1.5);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const test::Ray ray = test::pixelRay(scene.camera(), kW, kH, x, y);
      if (ray.dir.z >= 0) continue;
      const double t = -ray.origin.z / ray.dir.z;
      const glm::dvec3 p = ray.origin + t * ray.dir;
      if (std::abs(p.x) > kHalf - 0.1 || std::abs(p.y) > kHalf - 0.1) continue;
      if (test::rayDistance(ray.origin, ray.dir, centre) < 1.03) continue;
      out.push_back({static_cast<std::size_t>(y) * kW + static_cast<std::size_t>(x), p});
    }
  }
  return out;
}

struct SpherePixel {
  std::size_t index;
  glm::dvec3 normal;  // the exact sphere's normal where the pixel's ray meets it
};

std::vector<SpherePixel> spherePixels(const Scene& scene) {
  std::vector<SpherePixel> out;
  const glm::dvec3 centre(0.0, 0.0, 1.5);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const test::Ray ray = test::pixelRay(scene.camera(), kW, kH, x, y);
      if (test::rayDistance(ray.origin, ray.dir, centre) > 0.97) continue;  // silhouette margin
      const glm::dvec3 oc = ray.origin - centre;
      const double b = glm::dot(oc, ray.dir);
      const double t = -b - std::sqrt(b * b - (glm::dot(oc, oc) - 1.0));
      out.push_back({static_cast<std::size_t>(y) * kW + static_cast<std::size_t>(x),
                     glm::normalize(ray.origin + t * ray.dir - centre)});
    }
  }
  return out;
}

// The reference at one plane point: shadowEstimate of a one-point ShadowScene (the point at the
// origin, the sphere moved by -p); sphereRadius 0 gives the unshadowed irradiance.
glm::dvec3 irradianceAt(const LightSet& lights, const glm::dvec3& p, bool shadowed) {
  ShadowScene s;
  s.sphereRadius = shadowed ? 1.0 : 0.0;
  s.sphereCentre = glm::dvec3(0.0, 0.0, 1.5) - p;
  s.halfExtent = 0.0;
  s.gridSize = 1;
  return shadowEstimate(lights, s).at(0);
}

double lumD(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

// Luminance the lights whose shadow edge is within delta of p deliver (unshadowed).
double edgeLuminance(const LightSet& lights, const glm::dvec3& p, double delta) {
  const glm::dvec3 oc = p - glm::dvec3(0.0, 0.0, 1.5);
  double sum = 0;
  for (std::size_t k = 0; k < lights.size(); ++k) {
    const glm::dvec3 d(lights.direction[k]);
    if (d.z <= 0) continue;
    const double b = glm::dot(oc, d);
    if (b >= 0) continue;  // the sphere is behind the point along the light
    const double miss = glm::length(oc - b * d);
    if (std::abs(miss - 1.0) < delta) sum += lumD(glm::dvec3(lights.rgb[k])) * d.z;
  }
  return sum;
}

struct Comparison {
  std::size_t pixels = 0, edgePixels = 0, failures = 0;
  double maxRelAway = 0;     // max |gl - ref| / ref-unshadowed away from edges
  double meanRelAll = 0;     // mean |gl - ref| / mean ref over all plane pixels
  double maxExcess = 0;      // largest |gl - ref| / tolerance (<= 1 passes)
  double shadowFracGl = 0, shadowFracRef = 0;  // plane pixels in shadow (kShadowed)
  double occludedGl = 0, occludedRef = 0;      // mean fraction of the light blocked
};

Comparison compare(const std::vector<float>& gl, const std::vector<float>& glUnshadowed,
                   const std::vector<PlanePixel>& pixels, const LightSet& lights, bool shadowed,
                   double delta) {
  Comparison c;
  double sumAbs = 0, sumRef = 0;
  std::size_t inShadowGl = 0, inShadowRef = 0;
  double occludedGl = 0, occludedRef = 0;
  for (const PlanePixel& px : pixels) {
    const double ref = kAlbedo / test::kPi * lumD(irradianceAt(lights, px.point, shadowed));
    const double unsh = kAlbedo / test::kPi * lumD(irradianceAt(lights, px.point, false));
    const double got = test::lum(&gl[3 * px.index]);
    const double edge = shadowed ? kAlbedo / test::kPi * edgeLuminance(lights, px.point, delta) : 0;
    const double tol = kRelTol * unsh + edge + 1e-12;
    const double err = std::abs(got - ref);
    ++c.pixels;
    if (edge > 0) {
      ++c.edgePixels;
    } else {
      c.maxRelAway = std::max(c.maxRelAway, err / std::max(unsh, 1e-12));
    }
    c.maxExcess = std::max(c.maxExcess, err / tol);
    if (err > tol) ++c.failures;
    sumAbs += err;
    sumRef += ref;
    const double gotUnsh = test::lum(&glUnshadowed[3 * px.index]);
    inShadowGl += got < kShadowed * gotUnsh;
    inShadowRef += ref < kShadowed * unsh;
    occludedGl += gotUnsh > 0 ? 1.0 - got / gotUnsh : 0.0;
    occludedRef += unsh > 0 ? 1.0 - ref / unsh : 0.0;
  }
  c.meanRelAll = sumRef > 0 ? sumAbs / sumRef : 0;
  c.shadowFracGl = static_cast<double>(inShadowGl) / static_cast<double>(c.pixels);
  c.shadowFracRef = static_cast<double>(inShadowRef) / static_cast<double>(c.pixels);
  c.occludedGl = occludedGl / static_cast<double>(c.pixels);
  c.occludedRef = occludedRef / static_cast<double>(c.pixels);
  return c;
}

struct AcneCheck {
  std::size_t pixels = 0, failures = 0;
  double maxRelAway = 0;  // max |gl - E(n)| / E(n) where no light is near the terminator
};

AcneCheck checkSphere(const std::vector<float>& gl, const std::vector<SpherePixel>& pixels,
                      const LightSet& lights) {
  AcneCheck a;
  const double cosNear = std::sin(10.0 * test::kPi / 180.0);
  for (const SpherePixel& px : pixels) {
    double e = 0, near = 0, lit = 0;
    for (std::size_t k = 0; k < lights.size(); ++k) {
      const double c = glm::dot(px.normal, glm::dvec3(lights.direction[k]));
      const double y = lumD(glm::dvec3(lights.rgb[k]));
      if (c > 0) e += y * c;
      if (c > 0) lit += y;
      if (std::abs(c) < cosNear) near += y * cosNear;
    }
    e *= kAlbedo / test::kPi;
    near *= kAlbedo / test::kPi;
    lit *= kAlbedo / test::kPi;
    const double err = std::abs(test::lum(&gl[3 * px.index]) - e);
    ++a.pixels;
    // 1 % plus 0.2 % of the lit lights' full share: the interpolated normals of the
    // tessellated sphere differ from the exact ones by up to about 2e-3 rad.
    if (err > 0.01 * e + 0.002 * lit + near + 1e-9) ++a.failures;
    if (near == 0 && e > 0) a.maxRelAway = std::max(a.maxRelAway, err / e);
  }
  return a;
}

class SphereAbovePlane : public ::testing::Test {
 protected:
  void SetUp() override {
    ctx = test::headless(kW, kH);
    ASSERT_TRUE(ctx);
    scene = Scene::sphereAbovePlane({}, kHalf);
    auto r = Renderer::create(*ctx, scene);
    ASSERT_TRUE(r.ok()) << r.error();
    renderer = std::move(r.value());
    pixels = planePixels(scene);
    ASSERT_GT(pixels.size(), static_cast<std::size_t>(kW * kH / 3));
    sphere = spherePixels(scene);
    ASSERT_GT(sphere.size(), static_cast<std::size_t>(kW * kH / 40));
  }

  // Shadow texel of the fitted orthographic maps, world units: at most the bounds' diagonal
  // over the map size.
  double texelWorld(int mapSize) const {
    return 2.0 * scene.bounds().radius() / mapSize;
  }

  void check(const LightSet& lights, const char* name, bool countPixels) {
    RenderSettings s;
    s.shadowMaps = lights.size();  // every light its own map: the reference is all-shadowed
    s.clusterUnshadowed = false;
    const std::vector<float> lit = test::renderLinear(*ctx, *renderer, lights, s);
    ASSERT_EQ(renderer->lastFrame().shadowMaps, lights.size());
    s.shadowMaps = 0;
    const std::vector<float> open = test::renderLinear(*ctx, *renderer, lights, s);
    const double delta = 3.0 * texelWorld(s.shadowMapSize);
    const Comparison without = compare(open, open, pixels, lights, false, delta);
    const Comparison with = compare(lit, open, pixels, lights, true, delta);
    const AcneCheck acne = checkSphere(lit, sphere, lights);
    std::printf("%s (%zu lights, %zu plane pixels): unshadowed max rel err %.2e; shadowed: max "
                "rel err away from edges %.2e, %zu edge pixels (%.1f %%), mean rel err %.2e, "
                "max err / tolerance %.3f; in shadow GL %.4f ref %.4f; light blocked GL %.4f ref %.4f\n",
                name, lights.size(), with.pixels, without.maxRelAway, with.maxRelAway,
                with.edgePixels, 100.0 * static_cast<double>(with.edgePixels) / static_cast<double>(with.pixels), with.meanRelAll,
                with.maxExcess, with.shadowFracGl, with.shadowFracRef, with.occludedGl,
                with.occludedRef);
    std::printf("%s: sphere (%zu pixels) against the unshadowed E(n): max rel err away from "
                "the terminator %.2e, %zu over the tolerance\n",
                name, acne.pixels, acne.maxRelAway, acne.failures);
    EXPECT_EQ(without.failures, 0u) << "max err / tolerance " << without.maxExcess;
    EXPECT_LE(without.maxRelAway, kRelTol);
    EXPECT_EQ(with.failures, 0u) << "max err / tolerance " << with.maxExcess;
    EXPECT_LE(with.maxRelAway, kRelTol);
    // Shadows where the reference has them: the shadowed fractions agree within 2 %.
    ASSERT_GT(with.occludedRef, 0.02);
    EXPECT_LE(std::abs(with.occludedGl - with.occludedRef), 0.02 * with.occludedRef);
    if (countPixels) {
      ASSERT_GT(with.shadowFracRef, 0.02);
      EXPECT_LE(std::abs(with.shadowFracGl - with.shadowFracRef), 0.02 * with.shadowFracRef);
    }
    EXPECT_EQ(acne.failures, 0u);
    EXPECT_EQ(ctx->glErrors(), 0u);
  }

  std::unique_ptr<GlContext> ctx;
  Scene scene;
  std::unique_ptr<Renderer> renderer;
  std::vector<PlanePixel> pixels;
  std::vector<SpherePixel> sphere;
};

TEST_F(SphereAbovePlane, OneLightMatchesTheReference) {
  LightSet l;
  l.push(glm::normalize(glm::vec3(0.4f, 0.3f, 0.8f)), glm::vec3(2.0f, 1.5f, 1.0f));
  check(l, "one light", true);
}

TEST_F(SphereAbovePlane, BandOfLightsMatchesTheReference) {
  check(test::bandLights(24, 25, 3.0), "band of 24 lights", false);
}

TEST_F(SphereAbovePlane, SkyWithSunMatchesTheReference) {
  check(test::skyLights(72), "sky + sun, 72 lights", false);
}

}  // namespace
}  // namespace ls::render
