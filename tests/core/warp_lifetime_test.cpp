// The warps' lifetime contract (common/core/src/warp.cpp): a warp copies what it needs from its
// map, so the map may die or change between frames; rebuild() allocates nothing once warmed up.
// Under the sanitizer build (deploy/test.sh) a read of the dead map is a use-after-free.
#include "ls/core/warp.h"

#include <atomic>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/sanitize.h"

#include "core/count_allocations.h"  // replaces operator new for this binary

namespace ls {
namespace {

std::vector<glm::dvec2> points() {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec2> u(2000);
  for (glm::dvec2& p : u) p = {U(rng), U(rng)};
  return u;
}

// A map with a sun, a few bad cells (the copy is sanitised) and colour that varies per cell,
// so a radiance read from the wrong place or from freed memory shows.
PolarMap testMap() {
  PolarMap m = testmaps::sunSky(1.0, 0.7, 0.05, 5e3, 72, 24);
  m.cell(3, 2)[0] = std::numeric_limits<float>::quiet_NaN();
  m.cell(40, 20)[2] = -3.0f;
  m.cell(10, 5)[1] = std::numeric_limits<float>::infinity();
  return m;
}

template <class Warp>
void expectSameWarp(const Warp& a, const Warp& b) {
  ASSERT_EQ(a.valid(), b.valid());
  ASSERT_EQ(a.totalLuminance(), b.totalLuminance());
  for (const glm::dvec2& u : points()) {
    glm::dvec3 ra, rb;
    const WarpSample x = a.sample(u, ra), y = b.sample(u, rb);
    ASSERT_EQ(x.direction, y.direction);
    ASSERT_EQ(x.pdf, y.pdf);
    ASSERT_EQ(ra, rb);
    ASSERT_EQ(a.radiance(x.direction), b.radiance(x.direction));
    ASSERT_EQ(a.pdf(x.direction), b.pdf(x.direction));
    ASSERT_EQ(a.invert(x.direction), b.invert(x.direction));
    for (int c = 0; c < 3; ++c) ASSERT_TRUE(isValidRadiance(ra[c]));
  }
}

template <class Warp>
class WarpLifetime : public ::testing::Test {};
using Warps = ::testing::Types<HavranWarp, StandardWarp>;
TYPED_TEST_SUITE(WarpLifetime, Warps);

// Built from a map that is destroyed before sampling: the same results as a warp whose map lives.
TYPED_TEST(WarpLifetime, OutlivesTheMapItWasBuiltFrom) {
  const PolarMap live = testMap();
  const TypeParam reference(live);
  auto temporary = std::make_unique<PolarMap>(testMap());
  const TypeParam built(*temporary);
  TypeParam rebuilt(testmaps::uniformMap(72, 24));
  rebuilt.rebuild(*temporary);
  temporary.reset();
  expectSameWarp(built, reference);
  expectSameWarp(rebuilt, reference);
}

// The per-frame path: one map buffer overwritten with the next frame after the rebuild does not
// change what the warp of the previous frame gives.
TYPED_TEST(WarpLifetime, OverwritingTheMapDoesNotChangeTheWarp) {
  const PolarMap first = testMap();
  PolarMap frame = first;
  TypeParam warp(frame);
  frame = testmaps::randomMap(9, -2.0, 2.0, 0.3, 72, 24);
  expectSameWarp(warp, TypeParam(first));
}

// Once warmed up to a map size, rebuild() allocates nothing (a stream rebuilds every frame).
TYPED_TEST(WarpLifetime, RebuildAllocatesNothingOnceWarm) {
  const PolarMap a = testMap();
  const PolarMap b = testmaps::randomMap(3, -1.0, 1.0, 0.3, 72, 24);
  TypeParam warp(a);
  warp.rebuild(b);
  const std::size_t before = test::allocationCount.load();
  for (int k = 0; k < 4; ++k) warp.rebuild(k % 2 ? a : b);
  EXPECT_EQ(test::allocationCount.load(), before);
  expectSameWarp(warp, TypeParam(a));
}

}  // namespace
}  // namespace ls
