#include "ls/core/cluster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <glm/geometric.hpp>
#include <nanoflann.hpp>

#include "ls/core/mapping.h"

namespace ls {
namespace {

constexpr double kLumR = 0.2126;
constexpr double kLumG = 0.7152;
constexpr double kLumB = 0.0722;
// A weighted mean shorter than this fraction of the total weight "nearly cancels".
constexpr double kCancelFraction = 1e-6;
// Radius growth per retry: at least this factor, or 1.02 sqrt(count/Q) if larger.
constexpr double kMinGrowth = 1.05;
constexpr double kGrowthMargin = 1.02;

// Unit directions as a flat xyz array in double (the KD-tree reads the same array).
struct Points {
  std::vector<double> xyz;
  std::size_t size() const { return xyz.size() / 3; }
  const double* at(std::size_t i) const { return xyz.data() + 3 * i; }

  // nanoflann dataset adaptor.
  std::size_t kdtree_get_point_count() const { return size(); }
  double kdtree_get_pt(std::size_t i, std::size_t dim) const { return xyz[3 * i + dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;
  }
};

// The one membership test both searches use, so that they agree bit for bit:
// squared chord |a - b|^2 <= r2, summed in a fixed order.
inline double chord2(const double* a, const double* b) {
  const double dx = a[0] - b[0];
  const double dy = a[1] - b[1];
  const double dz = a[2] - b[2];
  return (dx * dx + dy * dy) + dz * dz;
}

// Clusters as CSR over input indices, before power and direction are attached.
struct Grouping {
  std::vector<std::uint32_t> offsets;
  std::vector<std::uint32_t> members;
  std::size_t count() const { return offsets.size() - 1; }
  void reset(std::size_t n) {
    offsets.assign(1, 0);
    members.clear();
    members.reserve(n);
  }
};

// Brute force: a list of the still-unassigned lights in ascending order; each seed takes the
// matches out of it and the rest is compacted in place (order kept).
void groupBruteForce(const Points& pts, double r2, Grouping& g) {
  const std::size_t n = pts.size();
  g.reset(n);
  std::vector<std::uint32_t> remaining(n);
  for (std::size_t i = 0; i < n; ++i) remaining[i] = static_cast<std::uint32_t>(i);
  std::size_t left = n;
  while (left > 0) {
    const std::uint32_t seed = remaining[0];
    const double* s = pts.at(seed);
    g.members.push_back(seed);
    std::size_t kept = 0;
    for (std::size_t j = 1; j < left; ++j) {
      const std::uint32_t i = remaining[j];
      if (chord2(s, pts.at(i)) <= r2) {
        g.members.push_back(i);
      } else {
        remaining[kept++] = i;
      }
    }
    left = kept;
    g.offsets.push_back(static_cast<std::uint32_t>(g.members.size()));
  }
}

using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Points>, Points, 3,
                                        std::uint32_t>;

// nanoflann result set: keeps unassigned lights passing the exact test chord2 <= r2. The tree
// prunes with a slightly larger radius so that its own rounding never drops a light that the
// exact test would take.
class UnassignedWithin {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;

  UnassignedWithin(const Points& pts, const std::vector<char>& assigned, const double* seed,
                   double r2, std::vector<std::uint32_t>& out)
      : pts_(pts), assigned_(assigned), seed_(seed), r2_(r2), out_(out) {
    prune_ = std::isinf(r2) ? r2 : r2 * (1.0 + 1e-9) + 1e-12;
  }
  void init() {}
  void clear() {}
  std::size_t size() const { return out_.size(); }
  bool full() const { return true; }
  double worstDist() const { return prune_; }
  bool addPoint(double /*dist*/, std::uint32_t index) {
    if (!assigned_[index] && chord2(seed_, pts_.at(index)) <= r2_) out_.push_back(index);
    return true;
  }

 private:
  const Points& pts_;
  const std::vector<char>& assigned_;
  const double* seed_;
  double r2_;
  double prune_;
  std::vector<std::uint32_t>& out_;
};

void groupKdTree(const Points& pts, const KdTree& tree, double r2, Grouping& g) {
  const std::size_t n = pts.size();
  g.reset(n);
  std::vector<char> assigned(n, 0);
  std::vector<std::uint32_t> found;
  found.reserve(n);
  const nanoflann::SearchParams params(32, 0.0f, false);
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (assigned[seed]) continue;
    found.clear();
    UnassignedWithin result(pts, assigned, pts.at(seed), r2, found);
    tree.radiusSearchCustomCallback(pts.at(seed), result, params);
    // The seed always passes (chord 0); ascending order, as the brute force lists them.
    std::sort(found.begin(), found.end());
    for (std::uint32_t i : found) {
      assigned[i] = 1;
      g.members.push_back(i);
    }
    g.offsets.push_back(static_cast<std::uint32_t>(g.members.size()));
  }
}

// Squared chord of an angular radius: (2 sin(eps/2))^2; eps >= pi takes every light.
double chord2OfAngle(double eps) {
  if (eps >= kPi) return std::numeric_limits<double>::infinity();
  const double c = 2.0 * std::sin(0.5 * eps);
  return c * c;
}

}  // namespace

double clusterRadius(std::size_t budget, double radiusScale) {
  const double q = static_cast<double>(std::max<std::size_t>(budget, 1));
  return radiusScale * std::asin(std::min(1.0, std::sqrt(2.0 / q)));
}

bool preferKdTree(std::size_t lights, std::size_t budget) {
  // Crossovers measured in bench/cluster_bench.cpp (see cluster.h).
  return (budget >= 192 && lights <= 2048) || budget >= 512;
}

ClusterResult clusterLights(const LightSet& lights, const ClusterOptions& options) {
  ClusterResult out;
  const std::size_t n = lights.size();
  const std::size_t budget = std::max<std::size_t>(options.budget, 1);
  double eps = clusterRadius(budget, options.radiusScale);
  if (!(eps >= 0.0)) eps = 0.0;  // a negative or NaN scale clusters nothing together
  out.memberOffsets.assign(1, 0);
  out.radius = eps;
  if (n == 0) return out;

  // Unit directions in double; a zero or non-finite direction is taken as +z.
  Points pts;
  pts.xyz.resize(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    glm::dvec3 d(lights.direction[i]);
    const double len = glm::length(d);
    d = (std::isfinite(len) && len > 0.0) ? d / len : glm::dvec3(0.0, 0.0, 1.0);
    pts.xyz[3 * i] = d.x;
    pts.xyz[3 * i + 1] = d.y;
    pts.xyz[3 * i + 2] = d.z;
  }

  ClusterSearch search = options.search;
  if (search == ClusterSearch::Auto) {
    search = preferKdTree(n, budget) ? ClusterSearch::KdTree : ClusterSearch::BruteForce;
  }
  std::unique_ptr<KdTree> tree;
  if (search == ClusterSearch::KdTree) {
    tree = std::make_unique<KdTree>(3, pts, nanoflann::KDTreeSingleIndexAdaptorParams(32));
  }

  // Group, growing eps until at most Q clusters remain (ends: eps >= pi gives one cluster).
  Grouping g;
  for (;;) {
    ++out.passes;
    const double r2 = chord2OfAngle(eps);
    if (tree) {
      groupKdTree(pts, *tree, r2, g);
    } else {
      groupBruteForce(pts, r2, g);
    }
    if (g.count() <= budget) break;
    const double ratio = static_cast<double>(g.count()) / static_cast<double>(budget);
    eps = std::max(eps, 1e-6) * std::max(kMinGrowth, kGrowthMargin * std::sqrt(ratio));
  }
  out.radius = eps;

  // Power: members' rgb summed in double; direction: luminance-weighted mean, normalised,
  // or the seed's direction where the mean nearly cancels or the cluster is black.
  const std::size_t count = g.count();
  out.lights.reserve(count);
  out.power.reserve(count);
  for (std::size_t c = 0; c < count; ++c) {
    glm::dvec3 power(0.0);
    glm::dvec3 mean(0.0);
    double weight = 0.0;
    for (std::uint32_t k = g.offsets[c]; k < g.offsets[c + 1]; ++k) {
      const std::uint32_t i = g.members[k];
      const glm::dvec3 rgb(lights.rgb[i]);
      const double y = kLumR * rgb.x + kLumG * rgb.y + kLumB * rgb.z;
      power += rgb;
      weight += y;
      mean += y * glm::dvec3(pts.xyz[3 * i], pts.xyz[3 * i + 1], pts.xyz[3 * i + 2]);
    }
    const double len = glm::length(mean);
    glm::dvec3 dir;
    if (weight > 0.0 && std::isfinite(len) && len > kCancelFraction * weight) {
      dir = mean / len;
    } else {
      const double* s = pts.at(g.members[g.offsets[c]]);
      dir = glm::dvec3(s[0], s[1], s[2]);
    }
    out.power.push_back(power);
    out.lights.push(glm::vec3(dir), glm::vec3(power));
  }
  out.memberOffsets = std::move(g.offsets);
  out.members = std::move(g.members);
  return out;
}

std::vector<float> mergedExtents(const LightSet& lights, std::span<const float> extents,
                                 const ClusterResult& clusters) {
  const std::size_t count = clusters.size();
  std::vector<float> out(count, 0.0f);
  const std::size_t n = lights.size();
  const auto unit = [](const glm::vec3& v) {
    const glm::dvec3 d(v);
    const double len = glm::length(d);
    return (std::isfinite(len) && len > 0.0) ? d / len : glm::dvec3(0.0, 0.0, 1.0);
  };
  for (std::size_t c = 0; c < count && c + 1 < clusters.memberOffsets.size(); ++c) {
    const glm::dvec3 dc = unit(clusters.lights.direction[c]);
    double sumP = 0.0, sumM = 0.0, sumEq = 0.0;
    std::size_t members = 0;
    for (const std::uint32_t i : clusters.membersOf(c)) {
      if (i >= n) continue;
      const glm::dvec3 rgb(lights.rgb[i]);
      double p = kLumR * rgb.x + kLumG * rgb.y + kLumB * rgb.z;
      if (!(p > 0.0) || !std::isfinite(p)) p = 0.0;
      const float e = i < extents.size() ? extents[i] : 0.0f;
      const double a = (e > 0.0f && std::isfinite(e)) ? static_cast<double>(e) : 0.0;
      // theta from the cross and dot products (accurate for small and large angles)
      const glm::dvec3 d = unit(lights.direction[i]);
      const double theta = std::atan2(glm::length(glm::cross(d, dc)), glm::dot(d, dc));
      const double m = 0.5 * a * a + theta * theta;
      sumP += p;
      sumM += p * m;
      sumEq += m;
      ++members;
    }
    double second = 0.0;  // E[theta^2] of the cluster
    if (sumP > 0.0 && std::isfinite(sumP) && std::isfinite(sumM)) {
      second = sumM / sumP;
    } else if (members > 0) {
      second = sumEq / static_cast<double>(members);
    }
    const double alpha = std::sqrt(2.0 * std::max(second, 0.0));
    out[c] = std::isfinite(alpha) ? static_cast<float>(alpha) : 0.0f;
  }
  return out;
}

}  // namespace ls
