#pragma once
// Inverse transforms of a PolarMap's luminance: unit square <-> upper hemisphere with a density
// proportional to luminance. Each offers sample (forward map with pdf), pdf and invert.
//
// StandardWarp: marginal CDF over theta rows (cell masses, sin-theta weighted), conditional
//   piecewise-constant CDF over phi within the row; theta within a row is uniform in cos theta.
//   The density is exactly the piecewise-constant map's luminance / total.
// HavranWarp: square -> concentric disc (s = r^2, alpha) -> marginal over s -> conditional over
//   phi -> area-preserving disc -> hemisphere (cos theta = 1 - s). Luminance is modelled linear
//   in s between ring centres (constant in phi within a cell, constant beyond the first and last
//   ring centre), so the conditional at s blends the two rings' unnormalised CDFs and the
//   marginal CDF over s is piecewise quadratic. The mapping is continuous wherever the map has
//   no zero-luminance region, and the pdf is the exact density of the model.
//   Sampling cost: the concentric step without unpredictable branches, a guide table for the
//   marginal, the blended conditional's column by a two-level count (16-column block starts,
//   then the block, two doubles per compare), and the azimuth's sin/cos from a per-column
//   table turned by the in-column angle (fast_trig.h).
#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/core/fast_trig.h"
#include "ls/core/mapping.h"
#include "ls/core/names.h"
#include "ls/core/polar_map.h"

namespace ls {

struct WarpSample {
  glm::dvec3 direction{0.0, 0.0, 1.0};  ///< unit, z >= 0
  double pdf = 0.0;                     ///< per steradian
};

class StandardWarp {
 public:
  /// Builds the CDFs of the map's luminance. A map of zero total luminance gives a warp with
  /// valid() == false, whose sample() is the uniform hemisphere mapping with pdf 1/(2pi).
  /// The warp copies what it needs (CDFs and the radiance, sanitised on read): the map may be
  /// destroyed or changed after the call. Cells whose luminance is negative or not finite count
  /// as black; radiance channels follow the sanitising rule (sanitize.h).
  explicit StandardWarp(const PolarMap& map);
  /// Rebuilds the warp for another map (the per-frame path), reusing the storage: no
  /// allocation once it has seen a map of the same size.
  void rebuild(const PolarMap& map);

  bool valid() const { return total_ > 0.0; }
  /// Total luminous power: integral of Y over the hemisphere of the piecewise-constant map.
  double totalLuminance() const { return total_; }
  /// u in [0,1]^2: u.y picks the row (marginal), u.x the column (conditional).
  WarpSample sample(const glm::dvec2& u) const;
  /// The same, also giving radiance() at the sampled direction without locating it again.
  WarpSample sample(const glm::dvec2& u, glm::dvec3& radiance) const;
  /// sample() of u[i] into out[i] for i < min(u.size(), out.size()), and radiance[i] when
  /// radiance holds that many entries (else it is left untouched); equal to the single calls.
  void sampleBatch(std::span<const glm::dvec2> u, std::span<WarpSample> out,
                   std::span<glm::dvec3> radiance = {}) const;
  double pdf(const glm::dvec3& w) const;
  glm::dvec2 invert(const glm::dvec3& w) const;
  /// rgb radiance the warp's model assigns to direction w (the cell's value; channels that are
  /// negative or not finite read as 0).
  glm::dvec3 radiance(const glm::dvec3& w) const;

 private:
  // The marginal step of one sample: row i, s = 1 - cos theta within it, sin theta.
  struct RowStep {
    int i = 0;
    double s = 0.0;
    double sinTheta = 0.0;
  };
  WarpSample sampleImpl(const glm::dvec2& u, Cell* where) const;
  RowStep rowStep(const glm::dvec2& u) const;
  // The conditional step's search: the column and the position within it.
  struct ColumnPick {
    int j = 0;
    double vx = 0.5;
  };
  WarpSample columnStep(double ux, const RowStep& m, Cell* where) const;
  ColumnPick columnPick(double ux, const RowStep& m) const;
  WarpSample finish(const RowStep& m, const ColumnPick& c) const;
  glm::dvec3 cellRgb(int j, int i) const;

  int width_ = 0, height_ = 0;
  double total_ = 0.0;
  int lastRow_ = 0;              // last row of positive mass
  std::vector<double> rowCdf_;   // H + 1 values, unnormalised (Y sr), rowCdf_[0] = 0
  std::size_t stride_ = 0;       // row pitch of cellCdf_: W + 1
  std::vector<double> cellCdf_;  // H * (W + 1) values, per row unnormalised sum of Y, first = 0
  std::vector<double> ringS_;    // H + 1 ring boundaries in s = 1 - cos theta
  std::vector<int> guide_;       // guide table of rowCdf_ (2H + 1 entries)
  double columnStep_ = 0.0;      // 2pi / W
  std::vector<SinCos> columnTrig_;  // sin, cos of 2pi j / W (W >= 128, else empty)
  std::vector<float> rgb_;        // 3 W H radiance, the map's as it was (sanitised on read)
  double lumAt(std::size_t cell) const;  // the sanitised luminance of a cell of rgb_
};

class HavranWarp {
 public:
  /// The warp copies what it needs (CDFs and the radiance, sanitised on read): the map may be
  /// destroyed or changed after the call. A map of zero total luminance gives valid() == false
  /// and the plain concentric hemisphere mapping. Cells whose luminance is negative or not
  /// finite count as black; radiance channels follow the sanitising rule (sanitize.h).
  explicit HavranWarp(const PolarMap& map);
  /// Rebuilds the warp for another map (the per-frame path), reusing the storage: no
  /// allocation once it has seen a map of the same size.
  void rebuild(const PolarMap& map);

  bool valid() const { return total_ > 0.0; }
  /// Total luminous power of the interpolated model (integral over s in [0,1], phi in [0,2pi)).
  double totalLuminance() const { return total_; }
  WarpSample sample(const glm::dvec2& u) const;
  /// The same, also giving radiance() at the sampled direction without locating it again.
  WarpSample sample(const glm::dvec2& u, glm::dvec3& radiance) const;
  /// sample() of u[i] into out[i] for i < min(u.size(), out.size()), and radiance[i] when
  /// radiance holds that many entries (else it is left untouched); bit for bit equal to the
  /// single-sample calls. The marginal steps of a block of samples run back to back, then the
  /// conditional steps, so independent latency chains overlap (about 1.5x the throughput).
  void sampleBatch(std::span<const glm::dvec2> u, std::span<WarpSample> out,
                   std::span<glm::dvec3> radiance = {}) const;
  double pdf(const glm::dvec3& w) const;
  glm::dvec2 invert(const glm::dvec3& w) const;
  /// The model's rgb radiance at w: the same linear blend in s of the two rings' cells as the
  /// luminance (channels that are negative or not finite read as 0).
  glm::dvec3 radiance(const glm::dvec3& w) const;

 private:
  struct Located {
    int k = 0;       // segment [knotS_[k], knotS_[k+1]]
    double a = 0.0;  // blend factor within the segment
    int j = 0;       // column
  };
  // The marginal step of one sample: segment k, blend x within it, s and u_phi.
  struct Marginal {
    int k = 0;
    double x = 0.0;
    double s = 0.0;
    double uPhi = 0.0;
  };
  Located locate(const glm::dvec3& w, double* s, double* phi) const;
  WarpSample sampleImpl(const glm::dvec2& u, Located* where) const;
  Marginal marginalStep(const glm::dvec2& u) const;
  const double* ringCdf(int knot) const {
    return rowCdf_.data() + static_cast<std::size_t>(knotRow(knot)) * stride_;
  }
  WarpSample conditionalStep(const Marginal& m, Located* where) const;
  glm::dvec3 blendRgb(const Located& at) const;
  int knotRow(int k) const { return k <= 0 ? 0 : (k > height_ ? height_ - 1 : k - 1); }

  int width_ = 0, height_ = 0;
  double total_ = 0.0;
  int lastSegment_ = 0;           // last segment of positive mass
  std::vector<double> knotS_;     // H + 2 knots in s: 0, ring centres, 1
  std::vector<double> knotMass_;  // per knot: integral over phi of the knot's row (M_k)
  double invTotal_ = 0.0;         // 1 / total_
  double columnStep_ = 0.0;       // 2pi / W
  std::vector<double> marginal_;  // H + 2 values: unnormalised CDF over s at each knot
  std::vector<double> invSpan_;   // per segment 1 / (t_{k+1} - t_k)
  std::size_t stride_ = 0;        // row pitch of rowCdf_: whole 16-column blocks + 1
  int nCoarse_ = 0;               // block starts per row in coarse_ (padded to 8)
  std::vector<double> rowCdf_;    // H * stride_: unnormalised CDF (sum of Y) over phi per ring,
                                  // +inf past column W
  std::vector<double> coarse_;    // H * nCoarse_: rowCdf_ at each block start, +inf padding
  std::vector<int> guide_;        // guide table of marginal_ (4(H + 1) + 1 entries)
  std::vector<SinCos> columnTrig_;  // sin, cos of 2pi j / W (W >= 128, else empty)
  std::vector<float> rgb_;        // 3 W H radiance, the map's as it was (sanitised on read)
  double lumAt(std::size_t cell) const;  // the sanitised luminance of a cell of rgb_
};

enum class Method {
  Havran,     ///< HavranWarp over a sample pattern
  Standard,   ///< StandardWarp over a sample pattern
  MedianCut,  ///< Debevec 2005 median cut (see median_cut.h); not progressive
};

/// havran, standard, median-cut (names.h).
NameTable<Method> methodNames();
std::string_view methodName(Method m);
std::optional<Method> parseMethod(std::string_view name);

}  // namespace ls
