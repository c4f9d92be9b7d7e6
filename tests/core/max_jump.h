#pragma once
// Continuity probe of a warp, shared by tests/core/warp_test.cpp and
// tests/io/methods_on_real_maps_test.cpp.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace ls::testmaps {

/// The largest angle (rad) between the directions of neighbouring points of the (n+1)^2 grid
/// {(a/n, b/n)} on the unit square: angle = 2 asin(|p - q| / 2).
template <class Warp>
double maxJump(const Warp& warp, int n) {
  std::vector<glm::dvec3> grid(static_cast<std::size_t>(n + 1) * (n + 1));
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a)
      grid[static_cast<std::size_t>(b) * (n + 1) + a] =
          warp.sample({static_cast<double>(a) / n, static_cast<double>(b) / n}).direction;
  double worst = 0.0;
  auto angle = [](const glm::dvec3& p, const glm::dvec3& q) {
    return 2.0 * std::asin(std::min(1.0, 0.5 * glm::length(p - q)));
  };
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a) {
      const glm::dvec3& p = grid[static_cast<std::size_t>(b) * (n + 1) + a];
      if (a < n) worst = std::max(worst, angle(p, grid[static_cast<std::size_t>(b) * (n + 1) + a + 1]));
      if (b < n) worst = std::max(worst, angle(p, grid[static_cast<std::size_t>(b + 1) * (n + 1) + a]));
    }
  return worst;
}

}  // namespace ls::testmaps
