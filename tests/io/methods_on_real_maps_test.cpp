// The light-extraction methods on the bundled real maps (data/hdri/*.exr, loaded by ls_io) and
// through the public dispatch sampleLights(PolarMap, SampleOptions): convergence against exact
// quadrature, chi-square of the warps on real maps, power conservation and extremes (hot pixel,
// 1e-8..1e8, black, N = 0 / 1 / 65536, 1x1 .. 4096x2048 sources), continuity tables.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/chi_square.h"
#include "core/max_jump.h"
#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/pattern.h"
#include "ls/core/polar_map.h"
#include "ls/core/reference.h"
#include "ls/core/warp.h"
#include "ls/io/image_io.h"
#include "io/bundled_maps.h"

namespace ls {
namespace {

namespace fs = std::filesystem;

using test::bundledMap;
const std::vector<std::string>& kMaps = test::kBundledMaps;

struct Config {
  Method method;
  Pattern pattern;
  const char* name;
};
const std::vector<Config> kConfigs = {
    {Method::Havran, Pattern::HaltonRelaxed, "havran/relaxed"},
    {Method::Havran, Pattern::Halton, "havran/halton"},
    {Method::Standard, Pattern::HaltonRelaxed, "standard/relaxed"},
    {Method::Standard, Pattern::Halton, "standard/halton"},
    {Method::MedianCut, Pattern::HaltonRelaxed, "median-cut"},
};

SampleResult run(const PolarMap& map, const Config& c, std::size_t n) {
  SampleOptions o;
  o.count = n;
  o.method = c.method;
  o.pattern = c.pattern;
  return sampleLights(map, o);
}

bool finite3(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

double lum(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }

// --- Power conservation through the dispatch ----------------------------------------------------
// Every light finite, rgb >= 0, direction unit in the upper hemisphere. Median cut: Sum rgb ==
// integral of L_rgb per channel to 1e-6. Havran / Standard: every light's luminance is
// Phi_Y / N; Sum rgb is exact per channel unless the luminance-neutral colour offset was clamped.
// The offset is neutral at any scale, so luminance cannot reveal the clamp: a clamped offset
// stops where some light's channel reaches 0, so that case is recognised by a zero channel, and
// then only luminance (per light and Sum Y) must be exact. Returns true if it was clamped.
bool checkPower(const SampleResult& r, const PolarMap& map, Method method,
                const std::string& what) {
  const glm::dvec3 total = totalPower(map);
  const double phiY = lum(total);
  EXPECT_NEAR(r.totalLuminance, phiY, 1e-12 * phiY) << what;
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(r.totalRgb[c], total[c], 1e-12 * total[c]) << what;
  const LightSet& l = r.lights;
  EXPECT_EQ(l.rgb.size(), l.direction.size()) << what;
  double minChannel = INFINITY;
  for (std::size_t i = 0; i < l.size(); ++i) {
    EXPECT_TRUE(finite3(l.rgb[i]) && finite3(l.direction[i])) << what << " light " << i;
    EXPECT_NEAR(glm::length(glm::dvec3(l.direction[i])), 1.0, 1e-6) << what << " light " << i;
    EXPECT_GE(l.direction[i].z, -1e-6f) << what << " light " << i;
    for (int c = 0; c < 3; ++c) {
      EXPECT_GE(l.rgb[i][c], 0.0f) << what << " light " << i;
      minChannel = std::min(minChannel, static_cast<double>(l.rgb[i][c]));
    }
  }
  const glm::dvec3 sum = l.totalRgb();
  bool rgbExact = true;
  for (int c = 0; c < 3; ++c) rgbExact = rgbExact && std::abs(sum[c] - total[c]) <= 1e-6 * total[c];
  if (method == Method::MedianCut || l.empty()) {
    EXPECT_TRUE(rgbExact) << what << ": sum " << sum.x << " " << sum.y << " " << sum.z
                          << " total " << total.x << " " << total.y << " " << total.z;
    return false;
  }
  const double perLight = phiY / static_cast<double>(l.size());
  for (std::size_t i = 0; i < l.size(); ++i)
    EXPECT_NEAR(lum(glm::dvec3(l.rgb[i])), perLight, 1e-6 * perLight) << what << " light " << i;
  EXPECT_NEAR(lum(sum), phiY, 1e-6 * phiY) << what;
  if (rgbExact) return false;
  EXPECT_LE(minChannel, 1e-6 * perLight)
      << what << ": Sum rgb not exact although no channel was clamped to 0";
  return true;
}

TEST(Dispatch, PowerConservedOnEveryBundledMap) {
  int clamped = 0, cases = 0;
  for (const std::string& name : kMaps) {
    const PolarMap& map = bundledMap(name);
    for (const Config& c : kConfigs)
      for (std::size_t n : {1u, 8u, 72u, 216u, 1024u}) {
        const std::string what = name + " " + c.name + " N=" + std::to_string(n);
        const SampleResult r = run(map, c, n);
        EXPECT_EQ(r.lights.size(), n) << what;  // real maps have far more than 1024 lit cells
        if (checkPower(r, map, c.method, what)) {
          ++clamped;
          const glm::dvec3 sum = r.lights.totalRgb(), total = totalPower(map);
          std::cout << "  colour offset clamped: " << what << ", Sum rgb / integral - 1 = "
                    << sum.x / total.x - 1.0 << " " << sum.y / total.y - 1.0 << " "
                    << sum.z / total.z - 1.0 << "\n";
        }
        ++cases;
      }
  }
  std::cout << "colour offset clamped in " << clamped << " of " << cases << " cases\n";
}

// --- 1. Convergence against exact quadrature ---------------------------------------------------

TEST(Convergence, DiffuseAndShadowErrorsFallWithN) {
  const std::vector<glm::dvec3> normals = referenceNormals();
  const ShadowScene scene;
  for (const std::string& name : kMaps) {
    const PolarMap& map = bundledMap(name);
    const IrradianceReference ref(map);
    // E(n) once per map; the per-light-set error is then diffuseError's relativeRmse.
    std::vector<glm::dvec3> exact;
    for (const glm::dvec3& n : normals) exact.push_back(ref.irradiance(n));
    const std::vector<glm::dvec3> shadowRef = shadowReference(map, scene);
    std::printf("%s\n  method              diffuse 8   diffuse 64  diffuse 1024"
                "   shadow 8    shadow 64   shadow 1024\n",
                name.c_str());
    for (const Config& c : kConfigs) {
      double diffuse[3], shadow[3];
      const std::size_t ns[3] = {8, 64, 1024};
      for (int k = 0; k < 3; ++k) {
        const SampleResult r = run(map, c, ns[k]);
        std::vector<glm::dvec3> est;
        for (const glm::dvec3& n : normals) est.push_back(irradiance(r.lights, n));
        diffuse[k] = relativeRmse(est, exact);
        if (k == 0) {
          EXPECT_DOUBLE_EQ(diffuse[k], diffuseError(r.lights, ref, normals));
        }
        shadow[k] = relativeRmse(shadowEstimate(r.lights, scene), shadowRef);
      }
      std::printf("  %-18s  %.3e   %.3e   %.3e      %.3e   %.3e   %.3e\n", c.name, diffuse[0],
                  diffuse[1], diffuse[2], shadow[0], shadow[1], shadow[2]);
      const std::string what = name + " " + c.name;
      EXPECT_LT(diffuse[2], diffuse[1]) << what;
      EXPECT_LT(diffuse[1], diffuse[0]) << what;
      EXPECT_LT(shadow[2], shadow[1]) << what;
      EXPECT_LT(shadow[1], shadow[0]) << what;
    }
  }
}

// --- 2. Chi-square of the warps on real maps -----------------------------------------------------
// 200k uniform random points per warp and map; bins are 10 x 6 cell blocks (36 x 15 bins), those
// expected to hold < 5 samples are pooled. The sample's pdf must also be pdf(direction).

template <class Warp>
void checkWarpOnMap(const Warp& warp, const PolarMap& map, const char* warpName,
                    const std::string& mapName, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 2000; ++k) {
    const WarpSample s = warp.sample({U(rng), U(rng)});
    EXPECT_NEAR(warp.pdf(s.direction), s.pdf, 1e-6 * s.pdf) << mapName << " " << warpName;
  }
  const chisq::ChiSquareFit fit = chisq::chiSquareFit(warp, warp, map, 36, 15, 200000, seed);
  std::printf("  %-9s %-8s chi2 = %8.2f  bins = %3d  p = %.4f\n", mapName.c_str(), warpName,
              fit.stat, fit.bins, fit.p);
  EXPECT_GT(fit.p, 0.01) << mapName << " " << warpName;
  EXPECT_GE(fit.bins, 50) << mapName << " " << warpName;  // enough bins for a real test
}

TEST(ChiSquare, WarpsMatchTheirPdfOnRealMaps) {
  std::uint64_t seed = 2005;
  for (const std::string& name : kMaps) {
    const PolarMap& map = bundledMap(name);
    checkWarpOnMap(HavranWarp(map), map, "havran", name, seed++);
    checkWarpOnMap(StandardWarp(map), map, "standard", name, seed++);
  }
}

// --- 3. Extremes through the dispatch -----------------------------------------------------------

Image blackEquirect(int w, int h) {
  Image img;
  img.width = w;
  img.height = h;
  img.rgb.assign(3 * static_cast<std::size_t>(w) * h, 0.0f);
  return img;
}

/// Exact integral of a constant pixel over its part of the upper hemisphere:
/// L (2pi/W)(cos theta_0 - cos min(theta_1, pi/2)), theta_y = pi y / H.
glm::dvec3 pixelUpperPower(const Image& img, int x, int y) {
  const double t0 = kPi * y / img.height, t1 = std::min(kPi * (y + 1) / img.height, 0.5 * kPi);
  const double omega = t0 >= 0.5 * kPi ? 0.0 : kTwoPi / img.width * (std::cos(t0) - std::cos(t1));
  const float* p = img.pixel(x, y);
  return glm::dvec3(p[0], p[1], p[2]) * omega;
}

/// The whole source's integral over the upper hemisphere, in double.
glm::dvec3 equirectUpperPower(const Image& img) {
  glm::dvec3 sum(0.0);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) sum += pixelUpperPower(img, x, y);
  return sum;
}

struct HotCase {
  const char* name;
  int w, h, x, y;
};

TEST(Dispatch, HotPixelPowerAndPlace) {
  const std::vector<HotCase> cases = {
      {"zenith 1 deg", 360, 180, 100, 0},    {"zenith 5.6 deg", 64, 32, 20, 0},
      {"horizon straddle", 360, 181, 200, 90}, {"horizon coarse", 64, 33, 40, 16},
      {"seam phi=0", 360, 180, 0, 45},       {"seam last column", 360, 180, 359, 45},
      {"seam coarse", 64, 32, 0, 9},
  };
  for (const HotCase& hc : cases) {
    Image img = blackEquirect(hc.w, hc.h);
    float* p = img.pixel(hc.x, hc.y);
    p[0] = 3.0e4f, p[1] = 2.0e4f, p[2] = 1.0e4f;
    const glm::dvec3 exact = pixelUpperPower(img, hc.x, hc.y);
    ASSERT_GT(exact.y, 0.0) << hc.name;
    const PolarMap map = polarFromEquirect(img);
    // The polar cells the pixel lit.
    std::vector<Cell> hot;
    for (int i = 0; i < map.height; ++i)
      for (int j = 0; j < map.width; ++j)
        if (map.cell(j, i)[1] > 0.0f) hot.push_back({j, i});
    ASSERT_FALSE(hot.empty()) << hc.name;
    // Within one cell of a hot cell: cell indices within +-1 (wrapping in phi), or (for a light
    // on the pole, which every row-0 cell touches) the angle to the hot cell's centre at most
    // its half diagonal plus its diagonal.
    auto corner = [&](int j, int i) {
      return polarToDirection({static_cast<double>(j), static_cast<double>(i)}, map.width,
                              map.height);
    };
    auto angle = [](const glm::dvec3& a, const glm::dvec3& b) {
      return 2.0 * std::asin(std::min(1.0, 0.5 * glm::length(a - b)));
    };
    auto nearHot = [&](const Cell& c, const glm::dvec3& d) {
      for (const Cell& h : hot) {
        const int dj = std::abs(c.j - h.j), dji = std::min(dj, map.width - dj);
        if (dji <= 1 && std::abs(c.i - h.i) <= 1) return true;
        const double diag = std::max(angle(corner(h.j, h.i), corner(h.j + 1, h.i + 1)),
                                     angle(corner(h.j + 1, h.i), corner(h.j, h.i + 1)));
        const glm::dvec3 centre = polarToDirection({h.j + 0.5, h.i + 0.5}, map.width, map.height);
        if (angle(d, centre) <= 1.5 * diag) return true;
      }
      return false;
    };
    for (const Config& c : kConfigs)
      for (std::size_t n : {1u, 8u, 72u, 1024u}) {
        const std::string what = std::string(hc.name) + " " + c.name + " N=" + std::to_string(n);
        const SampleResult r = run(map, c, n);
        checkPower(r, map, c.method, what);
        const glm::dvec3 sum = r.lights.totalRgb();
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(sum[k], exact[k], 1e-6 * exact[k]) << what;
        int lit = 0;
        for (std::size_t i = 0; i < r.lights.size(); ++i) {
          if (lum(glm::dvec3(r.lights.rgb[i])) <= 0.0) continue;
          ++lit;
          const glm::dvec3 d = glm::normalize(glm::dvec3(r.lights.direction[i]));
          const Cell cell = directionToPolarCell(d, map.width, map.height);
          EXPECT_TRUE(nearHot(cell, d)) << what << " light " << i << " in cell (" << cell.j << ", "
                                     << cell.i << "), " << hot.size() << " hot cells from ("
                                     << hot.front().j << ", " << hot.front().i << ")";
        }
        EXPECT_GT(lit, 0) << what;
      }
  }
}

/// An equirect image of log-uniform random radiance 10^[logMin, logMax] per channel.
Image randomEquirect(int w, int h, double logMin, double logMax, std::uint64_t seed) {
  Image img = blackEquirect(w, h);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(logMin, logMax);
  for (float& v : img.rgb) v = static_cast<float>(std::pow(10.0, U(rng)));
  return img;
}

void expectConservedEverywhere(const PolarMap& map, const std::string& what, std::size_t n) {
  for (const Config& c : kConfigs) checkPower(run(map, c, n), map, c.method, what + " " + c.name);
}

TEST(Dispatch, DynamicRange1eMinus8To1e8) {
  // Every pixel random over sixteen decades, the extremes present.
  Image img = randomEquirect(720, 360, -8.0, 8.0, 11);
  img.pixel(0, 0)[1] = 1e-8f;
  img.pixel(300, 100)[1] = 1e8f;
  const PolarMap map = polarFromEquirect(img);
  const glm::dvec3 exact = equirectUpperPower(img);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(totalPower(map)[k], exact[k], 1e-5 * exact[k]);
  expectConservedEverywhere(map, "random 1e-8..1e8", 72);
  expectConservedEverywhere(map, "random 1e-8..1e8", 1024);
  // A 1e-8 sky with one 1e8 sun pixel.
  Image sun = blackEquirect(720, 360);
  for (float& v : sun.rgb) v = 1e-8f;
  float* s = sun.pixel(123, 77);
  s[0] = 1e8f, s[1] = 0.9e8f, s[2] = 0.7e8f;
  const PolarMap sunMap = polarFromEquirect(sun);
  expectConservedEverywhere(sunMap, "1e-8 sky + 1e8 sun", 72);
  expectConservedEverywhere(sunMap, "1e-8 sky + 1e8 sun", 1024);
}

TEST(Dispatch, CountsZeroOneAndMany) {
  const PolarMap& park = bundledMap("park");
  for (const Config& c : kConfigs) {
    const SampleResult none = run(park, c, 0);
    EXPECT_TRUE(none.lights.empty()) << c.name;
    EXPECT_GT(none.totalLuminance, 0.0) << c.name;  // the totals are still reported
    const SampleResult one = run(park, c, 1);
    ASSERT_EQ(one.lights.size(), 1u) << c.name;
    EXPECT_FALSE(checkPower(one, park, c.method, std::string("park N=1 ") + c.name));
  }
  // N = 65536: the warps give 65536 lights; median cut one per lit cell (fewer cells than N).
  std::size_t lit = 0;
  for (std::size_t k = 0; k < park.cellCount(); ++k)
    if (luminance(park.rgb[3 * k], park.rgb[3 * k + 1], park.rgb[3 * k + 2]) > 0.0) ++lit;
  for (const Config& c : kConfigs) {
    const SampleResult many = run(park, c, 65536);
    EXPECT_EQ(many.lights.size(), c.method == Method::MedianCut ? lit : 65536u) << c.name;
    checkPower(many, park, c.method, std::string("park N=65536 ") + c.name);
  }
}

TEST(Dispatch, SourceSizesFrom1x1To4096x2048) {
  const int sizes[][2] = {{1, 1},   {2, 1},    {3, 2},     {5, 3},      {17, 9},
                          {64, 32}, {360, 180}, {1000, 500}, {4096, 2048}};
  std::uint64_t seed = 1;
  for (const auto& wh : sizes) {
    const Image img = randomEquirect(wh[0], wh[1], -2.0, 2.0, seed++);
    const PolarMap map = polarFromEquirect(img);
    const std::string what = std::to_string(wh[0]) + "x" + std::to_string(wh[1]);
    ASSERT_EQ(map.cellCount(), static_cast<std::size_t>(kDefaultPolarWidth) * kDefaultPolarHeight);
    const glm::dvec3 exact = equirectUpperPower(img);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(totalPower(map)[k], exact[k], 1e-5 * exact[k]) << what;
    expectConservedEverywhere(map, what, 72);
  }
}

TEST(Dispatch, BlackMap) {
  const PolarMap fromImage = polarFromEquirect(blackEquirect(64, 32));
  const PolarMap direct(kDefaultPolarWidth, kDefaultPolarHeight);
  for (const PolarMap* map : {&fromImage, &direct})
    for (const Config& c : kConfigs) {
      const SampleResult r = run(*map, c, 72);
      EXPECT_EQ(r.totalLuminance, 0.0) << c.name;
      if (c.method == Method::MedianCut) {
        EXPECT_TRUE(r.lights.empty()) << c.name;  // no region carries power
        continue;
      }
      const std::vector<glm::dvec2> pts = generatePattern(c.pattern, 72);
      ASSERT_EQ(r.lights.size(), pts.size()) << c.name;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        EXPECT_EQ(r.lights.rgb[i], glm::vec3(0.0f)) << c.name << " light " << i;
        const glm::dvec3 want = squareToUniformHemisphere(pts[i]);
        EXPECT_LT(glm::length(glm::dvec3(r.lights.direction[i]) - want), 1e-6)
            << c.name << " light " << i;
      }
    }
}

// --- 4. Continuity on real maps ------------------------------------------------------------------
// The largest angular jump between neighbouring points of an (h+1)^2 grid over the square. Havran
// is continuous where the map has no zero cell: there its jump at h = 512 must be below the one
// at 64. Standard jumps at row boundaries whatever h (printed only).

TEST(Continuity, JumpTablesOnRealMaps) {
  const int steps[] = {64, 128, 256, 512};
  std::cout << "map        zero cells  transform  h=64      h=128     h=256     h=512\n";
  for (const std::string& name : kMaps) {
    const PolarMap& map = bundledMap(name);
    int zero = 0;
    for (std::size_t k = 0; k < map.cellCount(); ++k)
      if (luminance(map.rgb[3 * k], map.rgb[3 * k + 1], map.rgb[3 * k + 2]) <= 0.0) ++zero;
    const HavranWarp havran(map);
    const StandardWarp standard(map);
    double hj[4], sj[4];
    for (int k = 0; k < 4; ++k) {
      hj[k] = testmaps::maxJump(havran, steps[k]);
      sj[k] = testmaps::maxJump(standard, steps[k]);
    }
    std::printf("%-10s %10d  havran     %.5f   %.5f   %.5f   %.5f\n", name.c_str(), zero, hj[0],
                hj[1], hj[2], hj[3]);
    std::printf("%-10s %10s  standard   %.5f   %.5f   %.5f   %.5f\n", "", "", sj[0], sj[1], sj[2],
                sj[3]);
    std::fflush(stdout);
    for (double v : hj) EXPECT_TRUE(std::isfinite(v)) << name;
    if (zero == 0) {
      EXPECT_LT(hj[3], hj[0]) << name;
    }
  }
}

}  // namespace
}  // namespace ls
