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
// radius rho); a light can be nearest to a point of a block only if its angle to t is at most
// delta + 2 rho, delta the angle from t to the nearest candidate, so a block keeps only those
// candidates, a block left with one candidate is given to it whole, and small blocks compare
// their cells with the few candidates left. The tree and every per-cell factor depend only on the
// map size and are built once per CellWeighter.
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
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <optional>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/polar_map.h"

namespace ls {

enum class CellDirection {
  Centroid,  ///< the cell's power-weighted mean direction
  Sampled,   ///< the input direction
};
std::string_view cellDirectionName(CellDirection d);  ///< "centroid", "sampled"
std::optional<CellDirection> parseCellDirection(std::string_view name);

struct CellWeightOptions {
  CellDirection direction = CellDirection::Centroid;
  /// Each map cell is split into s x s sub-cells assigned on their own (1: whole cells; clamped
  /// to [1, 8]).
  int subdivision = 1;
};

class CellWeighter {
 public:
  /// For maps of width x height cells (each >= 1; smaller sizes give a weighter that returns
  /// lights of zero power).
  CellWeighter(int width, int height, const CellWeightOptions& options = {});

  /// The cell-integrated lights of `directions` (unit vectors, any hemisphere) on `map` (of the
  /// weighter's size; another size gives zero power) into `out` (n lights, storage reused:
  /// nothing is allocated once the largest n has been seen).
  void weight(const PolarMap& map, std::span<const glm::vec3> directions, LightSet& out);
  LightSet weight(const PolarMap& map, std::span<const glm::vec3> directions);

  /// The last call's power per light, in double (Sum = the map's integral of L).
  std::span<const glm::dvec3> power() const { return power_; }
  /// The last call's light index of every (sub-)cell, row-major on the (W s) x (H s) grid.
  std::span<const std::uint32_t> labels() const { return labels_; }
  /// Dot products evaluated by the last call's search (for the benchmark).
  std::size_t lastDotProducts() const { return dots_; }

  const CellWeightOptions& options() const { return options_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Node {
    int i0, i1, j0, j1;     // fine rows [i0, i1), columns [j0, j1)
    glm::dvec3 centre;      // bounding cap centre
    double rho;             // bounding cap angular radius (>= pi: no pruning)
    int left = -1, right = -1;  // children; -1: a leaf
  };
  int build(int i0, int i1, int j0, int j1, std::size_t depth);
  void search(int node, std::size_t depth, std::size_t count);

  CellWeightOptions options_;
  int width_ = 0, height_ = 0;  // map size
  int fw_ = 0, fh_ = 0;         // fine grid
  std::vector<Node> nodes_;
  std::size_t depth_ = 0;           // the tree's depth
  std::vector<glm::dvec3> centre_;  // fine cell centres
  std::vector<double> rowOmega_;    // fine row solid angle (one cell)
  std::vector<double> rowSin2_;     // per fine row: integral of sin^2 theta d theta
  std::vector<double> rowCosSin_;   // per fine row: integral of cos theta sin theta d theta
  std::vector<double> colCos_, colSin_;  // per fine column: integrals of cos phi, sin phi
  double colWidth_ = 0.0;                // per fine column: d phi

  // Per call.
  std::vector<glm::dvec3> dir_;             // light directions (double, normalised)
  std::vector<std::vector<std::uint32_t>> cand_;  // candidate lists per depth
  std::vector<double> dot_;                 // scratch dot products
  std::vector<std::uint32_t> labels_;
  std::vector<glm::dvec3> power_;
  std::vector<glm::dvec3> moment_;          // Sum Y * integral of w dw
  std::size_t dots_ = 0;
};

}  // namespace ls
