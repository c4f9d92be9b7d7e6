#pragma once
// Cell-integrated light weights: for n light directions, each light's rgb is the integral of the
// PolarMap's radiance over its spherical Voronoi cell (the map cells nearer to it than to any
// other of the n lights), so the lights carry the map's power exactly whatever n is, and a light
// in a dark region carries little while one in a bright region carries its region's power.
//
// Assignment: each map cell (or, with subdivision s > 1, each of its s x s sub-cells, with the
// cell's radiance and its own exact solid angle) goes wholly to the light nearest its centre
// (largest dot product; ties to the lower index). The search is exact and hierarchical: the map
// is cut into a fixed tree of (theta, phi) blocks, each with a bounding cap (centre t, angular
// radius rho). A block keeps, of its parent's candidates, those that can be nearest to some point
// of its cap: with b the candidate nearest to t, light k survives only if (triangle bound) its
// angle to t is at most angle(b, t) + 2 rho and (CellSearch::Bisector, the default) the half-space
// where k beats b, (d_k - d_b) . p > 0, meets the cap: (d_k - d_b) . t > -|d_k - d_b| sin rho. A
// block left with one candidate is given to it whole (its power is the block's sum, kept per
// frame), and small blocks compare their cells with the few candidates left.
//
// Per frame (setMap): the map is read once into the tree's leaf order (each cell's power L omega
// and luminance moment) and every block's sums are formed, so the lights of any number of
// levels on one map cost only their searches. The tree and every per-cell factor depend only on
// the map size and are built once per CellWeighter.
//
// Power: per light, Sum over its cells of L * solid angle, accumulated in double, so
// Sum_k power_k equals the map's integral of L (radiance that is negative or not finite counts as
// 0) to double rounding. The float rgb of the LightSet carries the rounding remainder forward in
// index order over the lights with power (error diffusion; a light of a black cell stays black),
// so Sum rgb is within half a float ulp of the last such light of the double total.
//
// Direction: CellDirection::Centroid gives the cell's power-weighted mean direction (luminance
// weights), normalised: each map cell contributes Y * solid angle * its mean direction m, the one
// the map carries from its source pixels (PolarMap::meanDirection: a sun smaller than a map cell
// lands where it is, at any map size), else the exact integral of w dw over the (sub-)cell.
// Sampled keeps the input direction. A light whose cell has no power keeps its input direction
// either way. Assignment uses the cell centres either way (the same cells with or without m).
//
// Extent (extents()): the angular radius of the uniform disc whose power is spread as the
// light's cell's is, for the penumbra of the light's shadow. With M = Sum Y omega m over the
// light's (sub-)cells (the moment the centroid is formed from) and P = Sum Y omega, the resultant
// length |M| / P = E[cos theta] about the centroid, so E[theta^2] ~= 2 (1 - |M| / P), and the
// disc of that second moment (E[theta^2] = alpha^2 / 2) has alpha = 2 sqrt(1 - |M| / P): for a
// uniform cap of radius a exactly 2 sin(a / 2) = sqrt(Omega / pi) (its chord radius, within 1 %
// of a up to a = 28 deg). 1 - |M| / P is formed as (P^2 - |M|^2) / (P (P + |M|)) in double and
// clamped to [0, 1], so alpha is in [0, 2], finite, and 0 for a light without power. A source
// smaller than a map cell keeps its own spread as far as the map's mean directions resolve it
// (|m| < 1 carries the spread of the source pixels inside the cell; float m floors alpha at
// about 5e-4 rad); without mean directions a map cell counts as uniform (the integral of w dw),
// so a lone hot cell has the cell's own size.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <optional>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/names.h"
#include "ls/core/polar_map.h"

namespace ls {

enum class CellDirection {
  Centroid,  ///< the cell's power-weighted mean direction
  Sampled,   ///< the input direction
};
/// centroid, sampled (names.h).
NameTable<CellDirection> cellDirectionNames();
std::string_view cellDirectionName(CellDirection d);  ///< "centroid", "sampled"
std::optional<CellDirection> parseCellDirection(std::string_view name);

/// How a block's candidates are pruned (every choice gives the same cells; they differ in time).
enum class CellSearch {
  Bisector,  ///< the triangle bound, then each candidate's bisector with the best against the cap
  Triangle,  ///< the triangle bound alone: angle(k, t) <= angle(b, t) + 2 rho
  Brute,     ///< no pruning: every cell against every light (the reference)
};
std::string_view cellSearchName(CellSearch s);  ///< "bisector", "triangle", "brute"
std::optional<CellSearch> parseCellSearch(std::string_view name);

struct CellWeightOptions {
  CellDirection direction = CellDirection::Centroid;
  /// Each map cell is split into s x s sub-cells assigned on their own (1: whole cells; clamped
  /// to [1, 8]).
  int subdivision = 1;
  CellSearch search = CellSearch::Bisector;
};

class CellWeighter {
 public:
  /// For maps of width x height cells (each >= 1; smaller sizes give a weighter that returns
  /// lights of zero power).
  CellWeighter(int width, int height, const CellWeightOptions& options = {});

  /// Reads `map` (of the weighter's size; another size gives lights of zero power) for the
  /// following weight(directions, out) calls: one pass over its cells and the block sums.
  /// Nothing is allocated after the first call.
  void setMap(const PolarMap& map);
  /// The cell-integrated lights of `directions` (unit vectors, any hemisphere) on the map of the
  /// last setMap (none yet: zero power) into `out` (n lights, storage reused: nothing is
  /// allocated once the largest n has been seen).
  void weight(std::span<const glm::vec3> directions, LightSet& out);
  /// setMap(map), then weight(directions, out).
  void weight(const PolarMap& map, std::span<const glm::vec3> directions, LightSet& out);
  LightSet weight(const PolarMap& map, std::span<const glm::vec3> directions);

  /// The integral of L over the map of the last setMap (non-finite and negative radiance as 0),
  /// in double: what every call's Sum power() equals to double rounding.
  const glm::dvec3& mapPower() const { return mapPower_; }
  /// The last call's power per light, in double (Sum = the map's integral of L).
  std::span<const glm::dvec3> power() const { return power_; }
  /// The last call's extent per light, radians (see the header note: the radius of the disc
  /// whose power is spread as the cell's; 0 for a light without power; never NaN).
  std::span<const float> extents() const { return extent_; }
  /// The last call's light index of every (sub-)cell, row-major on the (W s) x (H s) grid
  /// (formed on the first request after a call).
  std::span<const std::uint32_t> labels() const;
  /// Dot products evaluated by the last call's search (for the benchmark).
  std::size_t lastDotProducts() const { return dots_; }
  /// Candidates the last call's blocks received from their parents, summed over the blocks
  /// searched (the search's work; a perfect pruning approaches the cells' own count).
  std::size_t lastCandidates() const { return candidates_; }

  const CellWeightOptions& options() const { return options_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Node {
    int i0, i1, j0, j1;         // fine rows [i0, i1), columns [j0, j1)
    std::uint32_t begin, end;   // its cells in leaf order
    glm::dvec3 centre;          // bounding cap centre
    double rho;                 // bounding cap angular radius (>= pi: no pruning)
    double cos2Rho, sin2Rho, sinRho;
    int left = -1, right = -1;  // children; -1: a leaf
  };
  int build(int i0, int i1, int j0, int j1, std::size_t depth);
  struct Candidates;
  std::size_t prune(const Node& node, const Candidates& in, std::size_t count, Candidates& out);
  void search(int node, std::size_t depth, std::size_t count);
  void assignBlock(const Node& node, std::uint32_t light);
  // The cells of a leaf against its candidates.
  void assignCells(const Node& node, const Candidates& candidates, std::size_t count);

  CellWeightOptions options_;
  int width_ = 0, height_ = 0;  // map size
  int fw_ = 0, fh_ = 0;         // fine grid
  std::vector<Node> nodes_;
  std::size_t depth_ = 0;                 // the tree's depth
  std::vector<std::uint32_t> order_;      // leaf-order position -> row-major fine cell
  std::vector<double> cx_, cy_, cz_;      // fine cell centres, leaf order
  std::vector<float> fx_, fy_, fz_;       // the same in float (padded by one leaf)
  std::vector<std::uint32_t> source_;     // leaf order: the map cell's offset in rgb / meanDirection
  std::vector<double> omega_;             // leaf order: the (sub-)cell's solid angle
  std::vector<glm::dvec3> analyticMoment_;  // leaf order: the integral of w dw over it

  // Per map (setMap), leaf order.
  bool usable_ = false;
  std::vector<glm::dvec3> cellPower_;   // L omega
  std::vector<glm::dvec3> cellMoment_;  // Y omega m (or Y times the integral of w dw)
  std::vector<glm::dvec3> nodePower_, nodeMoment_;  // per block: the sums over its cells
  glm::dvec3 mapPower_{0.0};

  // Per call.
  std::vector<glm::dvec3> dir_;             // light directions (double, normalised)
  // Candidate lists per depth: light index and its direction in float (contiguous, so a
  // block's dot products are one vector loop).
  struct Candidates {
    std::vector<std::uint32_t> index;
    std::vector<float> x, y, z;
    void reserve(std::size_t n) {
      if (index.size() < n) {
        index.resize(n);
        x.resize(n);
        y.resize(n);
        z.resize(n);
      }
    }
  };
  std::vector<Candidates> cand_;
  std::vector<float> dot_, dotB_;           // scratch: dot with the block centre, with the best
  std::vector<std::uint32_t> cellLabel_;    // leaf order (cells of the leaves searched)
  struct Run {
    std::uint32_t begin, end, light;
  };
  std::vector<Run> runs_;                   // blocks given whole to one light
  mutable std::vector<std::uint32_t> labels_;  // row-major, formed by labels()
  mutable bool labelsCurrent_ = false;
  std::vector<glm::dvec3> power_;
  std::vector<glm::dvec3> moment_;          // Sum Y * integral of w dw
  std::vector<float> extent_;               // per light, radians (from power_ and moment_)
  std::size_t dots_ = 0;
  std::size_t candidates_ = 0;
};

}  // namespace ls
