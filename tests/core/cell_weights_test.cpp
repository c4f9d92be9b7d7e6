// Cell-integrated light weights (cell_weights.h): exact power conservation, equality with the
// brute-force n x cells Voronoi integral, solid angles on a uniform map, directions.
#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/animation.h"
#include "ls/core/cell_weights.h"
#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/polar_map.h"

namespace ls {
namespace {

using testmaps::cellSolidAngle;
using testmaps::mapTotalRgb;

std::vector<glm::vec3> randomDirections(std::size_t n, unsigned seed, bool upper = true) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  std::vector<glm::vec3> d(n);
  for (auto& v : d) {
    glm::dvec3 x(g(rng), g(rng), g(rng));
    if (upper) x.z = std::abs(x.z);
    v = glm::vec3(glm::normalize(x));
  }
  return d;
}

std::vector<glm::vec3> sampledDirections(const PolarMap& map, std::size_t n) {
  SampleOptions o;
  o.count = n;
  return sampleLights(map, o).lights.direction;
}

// The brute-force reference: every (sub-)cell centre against every light, in double.
struct Brute {
  std::vector<glm::dvec3> power;
  std::vector<std::uint32_t> labels;
};
Brute bruteForce(const PolarMap& map, const std::vector<glm::vec3>& dirs, int s) {
  Brute b;
  b.power.assign(dirs.size(), glm::dvec3(0.0));
  const int fw = map.width * s, fh = map.height * s;
  for (int i = 0; i < fh; ++i) {
    for (int j = 0; j < fw; ++j) {
      const double theta = kHalfPi * (i + 0.5) / fh, phi = kTwoPi * (j + 0.5) / fw;
      const glm::dvec3 c(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      std::uint32_t best = 0;
      double bestDot = -2.0;
      for (std::size_t k = 0; k < dirs.size(); ++k) {
        const glm::dvec3 d = glm::normalize(glm::dvec3(dirs[k]));
        const double v = d.x * c.x + d.y * c.y + d.z * c.z;
        if (v > bestDot) {
          bestDot = v;
          best = static_cast<std::uint32_t>(k);
        }
      }
      b.labels.push_back(best);
      const float* px = map.cell(j / s, i / s);
      b.power[best] += glm::dvec3(px[0], px[1], px[2]) * cellSolidAngle(i, fw, fh);
    }
  }
  return b;
}

void expectConserved(const PolarMap& map, std::size_t n, const std::vector<glm::vec3>& dirs,
                     int s = 1) {
  CellWeighter w(map.width, map.height, {CellDirection::Centroid, s});
  const LightSet lights = w.weight(map, dirs);
  ASSERT_EQ(lights.size(), n);
  const glm::dvec3 total = mapTotalRgb(map);
  glm::dvec3 sum(0.0);
  for (const glm::dvec3& p : w.power()) sum += p;
  const glm::dvec3 floatSum = lights.totalRgb();
  for (int c = 0; c < 3; ++c) {
    const double scale = std::max(total[c], 1e-300);
    EXPECT_LE(std::abs(sum[c] - total[c]) / scale, 1e-9) << "n " << n << " channel " << c;
    // The float lists carry their rounding remainder forward: off by at most the last float's
    // rounding (the largest light's half ulp bounds it).
    double largest = 0.0;
    for (const glm::vec3& r : lights.rgb) largest = std::max(largest, double(r[c]));
    EXPECT_LE(std::abs(floatSum[c] - total[c]), largest * 1.2e-7 + 1e-300) << "n " << n;
  }
  for (std::size_t k = 0; k < n; ++k) {
    EXPECT_TRUE(std::isfinite(lights.rgb[k].x) && lights.rgb[k].x >= 0.0f);
    EXPECT_NEAR(glm::length(lights.direction[k]), 1.0f, 1e-5f);
  }
}

TEST(CellWeights, ConservesPowerExactlyForEveryCount) {
  const PolarMap sky = testmaps::sunSky(1.0, 0.6, 0.05, 5e4);
  for (std::size_t n : {std::size_t{1}, std::size_t{8}, std::size_t{72}, std::size_t{1944}}) {
    expectConserved(sky, n, sampledDirections(sky, n));
  }
  // n = cells: one light per map cell centre (plus jitter-free duplicates are fine).
  const PolarMap small = testmaps::sunSky(2.0, 0.3, 0.2, 100.0, 36, 9);
  std::vector<glm::vec3> perCell;
  for (int i = 0; i < small.height; ++i)
    for (int j = 0; j < small.width; ++j)
      perCell.push_back(glm::vec3(polarToDirection({j + 0.5, i + 0.5}, small.width, small.height)));
  expectConserved(small, perCell.size(), perCell);
  // Each light then gets exactly its own cell.
  CellWeighter w(small.width, small.height);
  w.weight(small, perCell);
  for (std::size_t k = 0; k < perCell.size(); ++k) EXPECT_EQ(w.labels()[k], k);
}

TEST(CellWeights, ConservesPowerOnExtremeMaps) {
  // 1e-8 .. 1e8 dynamic range, random per cell.
  PolarMap wide(360, 90);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-8.0, 8.0);
  for (float& v : wide.rgb) v = static_cast<float>(std::pow(10.0, u(rng)));
  expectConserved(wide, 72, randomDirections(72, 1));
  expectConserved(wide, 1944, randomDirections(1944, 2));
  // A single hot pixel.
  PolarMap hot(360, 90);
  float* p = hot.cell(123, 45);
  p[0] = p[1] = p[2] = 1e6f;
  expectConserved(hot, 72, randomDirections(72, 3));
  CellWeighter w(360, 90);
  const LightSet one = w.weight(hot, randomDirections(72, 3));
  int lit = 0;
  for (const glm::vec3& r : one.rgb) lit += r.x > 0.0f;
  EXPECT_EQ(lit, 1);
  // A black map: zero power everywhere, directions kept.
  const PolarMap black(360, 90);
  const std::vector<glm::vec3> dirs = randomDirections(24, 4);
  const LightSet none = w.weight(black, dirs);
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    EXPECT_EQ(none.rgb[k], glm::vec3(0.0f));
    EXPECT_NEAR(glm::distance(none.direction[k], dirs[k]), 0.0f, 1e-6f);
  }
  // Lights in the lower hemisphere still take the cells nearest them.
  expectConserved(testmaps::skyGradient(), 40, randomDirections(40, 5, false));
}

TEST(CellWeights, EqualsTheBruteForceCellIntegral) {
  for (int s : {1, 3}) {
    const PolarMap map = testmaps::sunSky(0.05, 1.2, 0.3, 50.0, 48, 12);
    for (std::size_t n : {std::size_t{1}, std::size_t{5}, std::size_t{37}, std::size_t{200}}) {
      const std::vector<glm::vec3> dirs = randomDirections(n, static_cast<unsigned>(n) + 11);
      CellWeighter w(map.width, map.height, {CellDirection::Sampled, s});
      const LightSet lights = w.weight(map, dirs);
      const Brute b = bruteForce(map, dirs, s);
      ASSERT_EQ(w.labels().size(), b.labels.size());
      EXPECT_TRUE(std::equal(b.labels.begin(), b.labels.end(), w.labels().begin()))
          << "s " << s << " n " << n;
      const double total = luminance(mapTotalRgb(map).x, mapTotalRgb(map).y, mapTotalRgb(map).z);
      for (std::size_t k = 0; k < n; ++k) {
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(w.power()[k][c], b.power[k][c], 1e-12 * total);
        // Sampled: the direction is the input one.
        EXPECT_NEAR(glm::distance(lights.direction[k], dirs[k]), 0.0f, 1e-6f);
      }
    }
  }
}

// The three searches (cell_weights.h: CellSearch) must give the brute force's cells exactly,
// also with many lights crowded on a sun, duplicates, and lights below the horizon.
TEST(CellWeights, EverySearchGivesTheBruteForceCellsWithManyLights) {
  const PolarMap map = testmaps::sunSky(1.0, 0.5, 0.04, 1e5, 120, 30);
  std::vector<glm::vec3> dirs = sampledDirections(map, 700);   // most of them on the sun
  const std::vector<glm::vec3> spread = randomDirections(300, 41);
  dirs.insert(dirs.end(), spread.begin(), spread.end());
  dirs.push_back(dirs[5]);                                       // an exact duplicate
  const std::vector<glm::vec3> below = randomDirections(20, 43, false);
  dirs.insert(dirs.end(), below.begin(), below.end());
  const Brute b = bruteForce(map, dirs, 1);
  for (CellSearch search : {CellSearch::Bisector, CellSearch::Triangle, CellSearch::Brute}) {
    CellWeighter w(map.width, map.height, {CellDirection::Centroid, 1, search});
    const LightSet lights = w.weight(map, dirs);
    ASSERT_EQ(w.labels().size(), b.labels.size());
    std::size_t differ = 0;
    for (std::size_t c = 0; c < b.labels.size(); ++c) differ += w.labels()[c] != b.labels[c];
    EXPECT_EQ(differ, 0u) << cellSearchName(search);
    const double total = luminance(mapTotalRgb(map).x, mapTotalRgb(map).y, mapTotalRgb(map).z);
    for (std::size_t k = 0; k < dirs.size(); ++k)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(w.power()[k][c], b.power[k][c], 1e-12 * total);
  }
  EXPECT_EQ(parseCellSearch("triangle"), CellSearch::Triangle);
  EXPECT_FALSE(parseCellSearch("x").has_value());
}

// A frame's map is read once (setMap) for all its levels: each level equals weighing it on its
// own, to the bit, and so do the labels.
TEST(CellWeights, OneMapForManyLevelsEqualsEachLevelAlone) {
  const PolarMap map = testmaps::sunSky(2.5, 0.9, 0.08, 3e3);
  const std::vector<glm::vec3> dirs = sampledDirections(map, 648);
  CellWeighter shared(map.width, map.height);
  shared.setMap(map);
  for (std::size_t n : {std::size_t{8}, std::size_t{72}, std::size_t{648}}) {
    LightSet a;
    shared.weight(std::span(dirs).first(n), a);
    const std::vector<std::uint32_t> labels(shared.labels().begin(), shared.labels().end());
    CellWeighter alone(map.width, map.height);
    const LightSet b = alone.weight(map, std::span(dirs).first(n));
    EXPECT_EQ(a.rgb, b.rgb) << n;
    EXPECT_EQ(a.direction, b.direction) << n;
    EXPECT_TRUE(std::equal(labels.begin(), labels.end(), alone.labels().begin())) << n;
  }
  const glm::dvec3 total = mapTotalRgb(map);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(shared.mapPower()[c], total[c], 1e-12 * total[c]);
}

TEST(CellWeights, UniformMapGivesEachLightItsCellSolidAngle) {
  PolarMap map(90, 30);
  std::fill(map.rgb.begin(), map.rgb.end(), 1.0f);
  const std::vector<glm::vec3> dirs = randomDirections(50, 21);
  CellWeighter w(map.width, map.height);
  w.weight(map, dirs);
  std::vector<double> omega(dirs.size(), 0.0);
  for (int i = 0; i < map.height; ++i)
    for (int j = 0; j < map.width; ++j)
      omega[w.labels()[static_cast<std::size_t>(i * map.width + j)]] +=
          cellSolidAngle(i, map.width, map.height);
  double sum = 0.0;
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(w.power()[k][c], omega[k], 1e-12);
    sum += w.power()[k].x;
  }
  EXPECT_NEAR(sum, kTwoPi, 1e-12);
  // Nine lights 40 degrees apart in azimuth: each Voronoi sector holds 10 whole columns.
  std::vector<glm::vec3> spread;
  for (int k = 0; k < 9; ++k)
    spread.push_back(glm::vec3(sphericalToDirection(kTwoPi * k / 9, 1.0)));
  w.weight(map, spread);
  for (const glm::dvec3& p : w.power()) EXPECT_NEAR(p.x, kTwoPi / 9, 1e-12);
}

TEST(CellWeights, CentroidDirectionIsThePowerWeightedMean) {
  // One lit disc far from the only light: the light's direction moves onto the disc.
  const PolarMap map = testmaps::sunSky(2.0, 0.8, 0.1, 1e5);
  const glm::dvec3 sun = sphericalToDirection(2.0, 0.8);
  CellWeighter w(map.width, map.height);
  const std::vector<glm::vec3> dirs = {glm::vec3(sphericalToDirection(2.0, 0.5))};
  const LightSet l = w.weight(map, dirs);
  // Nearly all the power is the sun's, so the mean direction is within a degree of it.
  EXPECT_GT(glm::dot(glm::dvec3(l.direction[0]), sun), std::cos(0.02));
}

TEST(CellWeights, CompactSourceKeepsItsPositionAtEveryMapSize) {
  // A sun of one 0.18 deg pixel of a 2048 x 1024 equirect source on a dim sky: with the mean
  // directions the resampler carries, the light of its cell points at the sun at 360 x 90 and
  // at 36 x 9 alike; without them it points at the covered cells' centre, up to half a cell away.
  constexpr int kSw = 2048, kSh = 1024, kU = 1713, kV = 310;
  Image src{kSw, kSh, std::vector<float>(3 * static_cast<std::size_t>(kSw) * kSh, 1e-6f)};
  float* hot = src.pixel(kU, kV);
  hot[0] = hot[1] = hot[2] = 1e6f;
  const glm::dvec3 sun = sphericalToDirection(kTwoPi * (kU + 0.5) / kSw, kPi * (kV + 0.5) / kSh);
  for (const auto& [w, h] : {std::pair{360, 90}, std::pair{72, 18}, std::pair{36, 9}}) {
    const PolarMap map = polarFromEquirect(src, w, h);
    ASSERT_TRUE(map.hasMeanDirections());
    CellWeighter weighter(w, h);
    const std::vector<glm::vec3> dirs = randomDirections(8, 3);
    const LightSet with = weighter.weight(map, dirs);
    PolarMap bare = map;
    bare.meanDirection.clear();
    const LightSet without = weighter.weight(bare, dirs);
    // The light carrying the sun: the most powerful one.
    std::size_t k = 0;
    for (std::size_t i = 1; i < with.size(); ++i)
      if (with.rgb[i].x > with.rgb[k].x) k = i;
    // Angles by atan2 (acos near 1 loses the float directions' precision).
    const auto angle = [&sun](const glm::vec3& d) {
      const glm::dvec3 a = glm::normalize(glm::dvec3(d));
      return std::atan2(glm::length(glm::cross(a, sun)), glm::dot(a, sun));
    };
    const double errWith = angle(with.direction[k]);
    const double errWithout = angle(without.direction[k]);
    // The sky (1e-12 of the sun's radiance) and the pixel's own extent move it by < 1e-4 rad.
    EXPECT_LT(errWith, 1e-4) << w << "x" << h << " without " << errWithout;
    EXPECT_GT(errWithout, 10 * errWith) << w << "x" << h;
    // The power is the same either way: mean directions only move the centroid.
    for (std::size_t i = 0; i < with.size(); ++i) EXPECT_EQ(with.rgb[i], without.rgb[i]);
  }
}

TEST(CellWeights, WrongSizeOrNoLights) {
  CellWeighter w(36, 9);
  const PolarMap other = testmaps::skyGradient(40, 10);
  const LightSet l = w.weight(other, randomDirections(4, 9));
  ASSERT_EQ(l.size(), 4u);
  for (const glm::vec3& r : l.rgb) EXPECT_EQ(r, glm::vec3(0.0f));
  EXPECT_TRUE(w.weight(testmaps::skyGradient(36, 9), {}).empty());
  CellWeighter bad(0, 0);
  EXPECT_EQ(bad.weight(other, randomDirections(3, 1)).size(), 3u);
  EXPECT_FALSE(parseCellDirection("x").has_value());
  EXPECT_EQ(parseCellDirection("sampled"), CellDirection::Sampled);
}

}  // namespace
// Extents (cell_weights.h, "Extent"): alpha = 2 sqrt(1 - |M| / P), the radius of the disc whose
// power is spread as the cell's.
TEST(CellWeights, ExtentOfADiscSourceIsItsRadius) {
  // A disc alone on a black map, well inside the cell of the light pointing at it (the nearest
  // other light is 40 degrees away, so the bisector is 20 degrees out): its light's extent is
  // the disc's radius, at a map of 1-degree cells and at one of 5-degree cells (where a 2-degree
  // disc lies within one or two cells and only the carried mean directions know its size).
  const double phi = 1.7, theta = 40.0 * kPi / 180.0;
  const glm::dvec3 centre = sphericalToDirection(phi, theta);
  const std::vector<glm::vec3> dirs = {
      glm::vec3(centre), glm::vec3(0.0f, 0.0f, 1.0f),
      glm::vec3(sphericalToDirection(phi + kHalfPi, 1.2)),
      glm::vec3(sphericalToDirection(phi + kPi, 1.2)),
      glm::vec3(sphericalToDirection(phi - kHalfPi, 1.2))};
  for (const auto& [w, h] : {std::pair{360, 90}, std::pair{72, 18}}) {
    for (const double deg : {2.0, 5.0, 10.0}) {
      const double radius = deg * kPi / 180.0;
      PolarMap map(w, h);
      addDisc(map, centre, radius, glm::dvec3(500.0, 400.0, 300.0));
      CellWeighter weighter(w, h);
      weighter.weight(map, dirs);
      ASSERT_EQ(weighter.extents().size(), dirs.size());
      EXPECT_NEAR(weighter.extents()[0], radius, 0.15 * radius) << w << "x" << h << " " << deg;
      // The other cells hold no power: point lights.
      for (std::size_t k = 1; k < dirs.size(); ++k) EXPECT_EQ(weighter.extents()[k], 0.0f);
    }
  }
}

TEST(CellWeights, ExtentOfAUniformSkyCellIsTheCellsOwnRadius) {
  // On a uniform sky a light's cell is a patch of solid angle Omega: its extent is about the
  // radius of the disc of that solid angle, sqrt(Omega / pi) (exactly so for a round cap; a
  // Voronoi cell is a polygon a little longer than round). Cells cut by the horizon are long
  // strips along it, truly wider than a disc of their area (measured up to 1.5x): they are held
  // to 60 %, the others (lights 10 degrees or more above the horizon) to 25 %.
  PolarMap map(360, 90);
  std::fill(map.rgb.begin(), map.rgb.end(), 1.0f);
  for (const std::size_t n : {std::size_t{24}, std::size_t{72}, std::size_t{216}}) {
    const std::vector<glm::vec3> dirs = sampledDirections(map, n);
    CellWeighter w(map.width, map.height);
    w.weight(map, dirs);
    std::vector<double> ratio;
    for (std::size_t k = 0; k < n; ++k) {
      const double omega = w.power()[k].x;  // L = 1: the power is the solid angle
      const double disc = std::sqrt(omega / kPi);
      const double bound = dirs[k].z >= std::sin(10.0 * kPi / 180.0) ? 0.25 : 0.6;
      EXPECT_NEAR(w.extents()[k], disc, bound * disc) << n << " lights, light " << k << " at z "
                                                      << dirs[k].z;
      ratio.push_back(w.extents()[k] / disc);
    }
    std::nth_element(ratio.begin(), ratio.begin() + static_cast<long>(n / 2), ratio.end());
    EXPECT_NEAR(ratio[n / 2], 1.0, 0.1) << n << " lights: the median cell";
  }
}

TEST(CellWeights, ExtentIsFiniteOnDegenerateMaps) {
  const std::vector<glm::vec3> dirs = randomDirections(24, 5);
  // Black map: no power, point lights.
  {
    PolarMap map(90, 30);
    CellWeighter w(map.width, map.height);
    w.weight(map, dirs);
    for (const float e : w.extents()) EXPECT_EQ(e, 0.0f);
  }
  // NaN and Inf pixels (and NaN mean directions) count as black.
  {
    PolarMap map = testmaps::skyGradient(90, 30);
    ensureMeanDirections(map);
    for (std::size_t k = 0; k < map.rgb.size(); k += 7) map.rgb[k] = std::nanf("");
    for (std::size_t k = 3; k < map.rgb.size(); k += 11) map.rgb[k] = INFINITY;
    for (std::size_t k = 0; k < map.meanDirection.size(); k += 13) map.meanDirection[k] = NAN;
    CellWeighter w(map.width, map.height);
    w.weight(map, dirs);
    for (const float e : w.extents()) {
      EXPECT_TRUE(std::isfinite(e));
      EXPECT_GE(e, 0.0f);
      EXPECT_LE(e, 2.0f);
    }
  }
  // One hot cell on black, no mean directions: uniform over the cell, so the light holding it
  // has about the cell's own size; the others are points.
  {
    PolarMap map(90, 30);
    const int hj = 17, hi = 12;
    float* c = map.cell(hj, hi);
    c[0] = c[1] = c[2] = 1e30f;
    CellWeighter w(map.width, map.height);
    w.weight(map, dirs);
    const double cell = std::sqrt(cellSolidAngle(hi, map.width, map.height) / kPi);
    std::size_t hot = 0;
    for (std::size_t k = 0; k < dirs.size(); ++k) {
      EXPECT_TRUE(std::isfinite(w.extents()[k]));
      if (w.power()[k].x > 0.0) {
        hot = k;
      } else {
        EXPECT_EQ(w.extents()[k], 0.0f);
      }
    }
    EXPECT_NEAR(w.extents()[hot], cell, 0.25 * cell);
  }
}

}  // namespace ls
