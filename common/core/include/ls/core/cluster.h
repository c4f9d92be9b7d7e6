#pragma once
// Greedy clustering of an ordered LightSet down to a light budget Q (paper section 4.3).
//
// Lights are visited in sequence order (sample index). The first unassigned light seeds a
// cluster that takes every still-unassigned light within angular radius eps of the seed,
// eps = c_f asin(sqrt(2/Q)); its rgb is the members' summed rgb and its direction the
// normalised luminance-weighted mean of the members' directions. If more than Q clusters come
// out, eps grows (eps *= max(1.05, 1.02 sqrt(count/Q)), since the count of eps-separated seeds
// falls like 1/eps^2) and the whole clustering is redone, until count <= Q; at eps >= pi every
// light joins the first seed, so the loop always ends with count <= Q (eps starts at >= 1e-6
// and grows by >= 1.05 per pass: at most ~300 passes, in practice one pass for hemisphere
// inputs at c_f = 1.85 and a few for lights spread evenly over the whole sphere). Growing eps (rather
// than merging clusters afterwards) keeps every cluster a disc of one radius around its seed,
// and the seeds, taken in sample order, stay the same lights from frame to frame.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"

namespace ls {

/// How the radius search of the clustering is done. Both give bit-identical results.
enum class ClusterSearch {
  Auto,        ///< the faster one for the input size (measured, see bench/cluster_bench.cpp)
  BruteForce,  ///< a linear scan over the still-unassigned lights per seed
  KdTree,      ///< a nanoflann KD-tree over all lights, queried once per seed
};

struct ClusterOptions {
  std::size_t budget = 64;     ///< Q, the most clusters returned (0 is treated as 1)
  double radiusScale = 1.85;   ///< c_f in eps = c_f asin(sqrt(2/Q)) (paper: about 1.85)
  ClusterSearch search = ClusterSearch::Auto;
};

/// Clusters plus, per cluster, the indices of its member lights (CSR: the members of cluster c
/// are members[memberOffsets[c] .. memberOffsets[c+1]), ascending input indices). Cluster c is
/// seeded by light members[memberOffsets[c]], and clusters are ordered by their seed's index.
struct ClusterResult {
  LightSet lights;                          ///< one light per cluster
  std::vector<glm::dvec3> power;            ///< per cluster, the members' rgb summed in double
  std::vector<std::uint32_t> memberOffsets; ///< size clusters + 1 (size 1 for no lights)
  std::vector<std::uint32_t> members;       ///< every input index exactly once
  double radius = 0.0;                      ///< eps actually used, radians (after any growth)
  int passes = 0;                           ///< clusterings run (1 when eps did not grow)

  std::size_t size() const { return lights.size(); }
  std::span<const std::uint32_t> membersOf(std::size_t c) const {
    return std::span<const std::uint32_t>(members).subspan(
        memberOffsets[c], memberOffsets[c + 1] - memberOffsets[c]);
  }
};

/// eps = c_f asin(sqrt(2/Q)) in radians; Q <= 2 gives c_f pi/2 (asin(1)). Q = 0 is taken as 1.
double clusterRadius(std::size_t budget, double radiusScale);

/// Auto's choice: the KD-tree when budget >= 192 and lights <= 2048, or budget >= 512; else the
/// brute force. Measured (bench/cluster_bench.cpp, Grid/*): the brute force costs about
/// N x clusters distance tests, the KD-tree its build (superlinear in N) plus a query per seed;
/// at Q = 64 the brute force wins for 300..2048 lights (7 vs 11 us at 300), at Q = 128 they
/// tie, at Q = 256 the KD-tree wins up to 2048 lights (48 vs 73 us at 1024) and loses from
/// 3000 on, at Q >= 512 the KD-tree wins.
bool preferKdTree(std::size_t lights, std::size_t budget);

/// Clusters `lights` (unit directions, rgb >= 0 and finite) to at most max(1, Q) clusters.
/// Sum of power equals Sum of input rgb (double, up to summation order); an empty input gives
/// an empty result. Directions that are zero or not finite are taken as +z; output never NaN.
ClusterResult clusterLights(const LightSet& lights, const ClusterOptions& options);

/// Per cluster of `clusters` (clusterLights of `lights`), the angular extent (radians) of the
/// uniform disc equivalent to its members: with P_i the luminance of member i, alpha_i its
/// extent (`extents`, one per light of `lights`; empty or a missing, negative or non-finite
/// value: 0, a point light) and theta_ic the angle from its direction to the cluster's,
///   alpha_c = sqrt(2 Sum_i P_i (alpha_i^2 / 2 + theta_ic^2) / Sum_i P_i),
/// the disc of the members' power-weighted second moment about the cluster's direction (a
/// disc of radius a has E[theta^2] = a^2 / 2): one member gives its own extent, two point
/// lights of equal power 2 theta apart theta sqrt 2. A cluster without power weights its
/// members equally. Never NaN; the renderer sizes a clustered shadow's penumbra with it.
std::vector<float> mergedExtents(const LightSet& lights, std::span<const float> extents,
                                 const ClusterResult& clusters);

}  // namespace ls
