#pragma once
// Angular regions of normals (paper section 4.1): K region centres spread over the sphere, a
// cube-map table normal -> region, and per frame, per region, the lights that can reach any
// normal of the region.
//
// Radius and bounds. radius() is the largest angle between any unit normal n and the centre of
// the region that regionOf(n) (the table, not the exact nearest centre) gives. Each cube-map
// texel is a geodesic quadrilateral (lines on a cube face project to great circles) and the
// angle to a fixed point is geodesically convex within pi/2 of it, so the largest angle over a
// texel is at one of its four corners: radius() is the maximum over all texels of the angle
// from its corners to the centre its texel-centre direction maps to, plus 1e-5 rad for
// rounding (the corner argument needs every corner within pi/2 of its centre; where one is not,
// as for K = 1 or 2, radius() is pi). The paper calls the region's apex angle alpha (= 2 radius()).
//
// Diffuse: a light d reaches a normal n only if n.d > 0, i.e. angle(n, d) < pi/2, so by the
// triangle inequality angle(c, d) < radius() + pi/2 = beta() for the region's centre c. The
// list of a region holds every light with angle(c, d) <= beta() (c.d >= cos beta()), so for
// every normal n every light with n.d > 0 is in the list of regionOf(n).
// Glossy: lightsWithinCone gives the lights within gamma/2 of a (reflection) direction.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"

namespace ls {

struct RegionOptions {
  std::size_t count = 200;  ///< K, region centres (spherical Fibonacci on the whole sphere), >= 1
  int cubeSize = 32;        ///< S, texels per cube-face side of the normal -> region table, >= 1
};

/// K region centres, the cube-map lookup table and the region radius. Built once per K.
class AngularRegions {
 public:
  explicit AngularRegions(const RegionOptions& options = {});

  std::size_t size() const { return centres_.size(); }
  int cubeSize() const { return cubeSize_; }
  /// Unit centre directions, one per region.
  std::span<const glm::vec3> centres() const { return centres_; }
  /// Largest angle, radians, between a normal and the centre of regionOf(normal) (see above).
  double radius() const { return radius_; }
  /// min(radius() + pi/2, pi): lights farther than this from a region's centre reach none of
  /// its normals (pi: every light is kept).
  double beta() const { return beta_; }

  /// Region of a normal through the cube-map table (any non-zero vector; a zero or non-finite
  /// one is taken as +z). O(1).
  std::uint32_t regionOf(const glm::vec3& normal) const;
  /// The exactly nearest centre (largest dot product, first on ties). O(K), for tests and builds.
  std::uint32_t nearestRegion(const glm::dvec3& normal) const;
  /// Index of the texel of a normal in the table: (face * S + row) * S + column.
  std::size_t texelOf(const glm::vec3& normal) const;

 private:
  std::vector<glm::vec3> centres_;
  std::vector<std::uint16_t> table_;  // 6 S S region indices
  int cubeSize_ = 0;
  double radius_ = 0.0;
  double beta_ = 0.0;
};

/// Unit direction through the corner (u, v) in [-1,1]^2 of cube face `face` (0..5: +x, -x, +y,
/// -y, +z, -z); the table's texel (row, column) covers [-1 + 2 column/S, ...] x [...] in (u, v).
glm::dvec3 cubeFaceDirection(int face, double u, double v);

/// K spherical-Fibonacci directions: z_k = 1 - (2k+1)/K, phi_k = k times the golden angle.
std::vector<glm::vec3> sphericalFibonacci(std::size_t count);

/// Per-region light lists, CSR: the lights of region r are
/// indices[offsets[r] .. offsets[r+1]), ascending light indices. Rebuilt per frame; the buffers
/// are reused so a rebuild allocates nothing once warm.
struct RegionLights {
  std::vector<std::uint32_t> offsets;  ///< size regions + 1
  std::vector<std::uint32_t> indices;  ///< [0, offsets.back()) are valid; the size may be larger

  std::span<const std::uint32_t> lightsOf(std::size_t region) const {
    return std::span<const std::uint32_t>(indices.data() + offsets[region],
                                          offsets[region + 1] - offsets[region]);
  }
  std::size_t regions() const { return offsets.empty() ? 0 : offsets.size() - 1; }

  // Scratch reused between frames (light directions as structure-of-arrays).
  std::vector<float> x, y, z;
  std::vector<std::uint8_t> keep;
};

/// Fills `out` with, per region, every light d with c.d >= cos(beta()) (see above). Uses SSE2
/// where the target has it, else buildRegionLightsPortable; both give identical lists.
void buildRegionLights(const AngularRegions& regions, const LightSet& lights, RegionLights& out);
/// The same in plain C++ (no intrinsics): the fallback, and the reference the tests compare to.
void buildRegionLightsPortable(const AngularRegions& regions, const LightSet& lights,
                               RegionLights& out);

/// Glossy: the lights within gamma/2 radians of `axis` (d.axis >= cos(gamma/2) |axis|),
/// ascending, into `out` (cleared first). gamma/2 >= pi takes every light.
void lightsWithinCone(const LightSet& lights, const glm::vec3& axis, double gamma,
                      std::vector<std::uint32_t>& out);

}  // namespace ls
