#pragma once
// FrameProcessor: the per-frame light computation every command shares. One PolarMap in, the
// frame's lights out: sample (lights.h) -> filter in time (temporal_filter.h) -> the complete
// lists of the requested light levels. `sample`, `serve`, `bench` and the stream server all run
// this object, so the same map and options give the same lights whichever command computed them.
//
// Every frame also gets the SH L2 of its map (FrameLights::sh). With Weighting::Cells each level
// is cell-integrated (cell_weights.h) and filtered on its own, direction and power of every light
// (TemporalFilterOptions::perLightPower), so what a node draws is steady on a steady scene.
//
// Storage is kept between frames: with Havran or Standard sampling, process() allocates nothing
// once it has seen one frame (of that map size) (tests/core/frame_processor_test.cpp counts allocations); median cut
// builds its summed-area tables per frame.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/cell_weights.h"
#include "ls/core/light_set.h"
#include "ls/core/lights.h"
#include "ls/core/names.h"
#include "ls/core/polar_map.h"
#include "ls/core/result.h"
#include "ls/core/sh.h"
#include "ls/core/temporal_filter.h"

namespace ls {

/// How a level's lights get their power.
enum class Weighting {
  /// Every light of the progressive list carries Phi_Y / N; level n is the first n lights of the
  /// filtered list with rgb scaled by N / n (the progressive prefix).
  Equal,
  /// Cell-integrated ("cells"): level n gives each of n generators the integral of the
  /// PolarMap over its spherical Voronoi cell (the map cells nearer to it than to any other of
  /// the n generators), so every level carries the map's power exactly; see cell_weights.h.
  /// The positions are sampled from the tempered density (FrameProcessorOptions::
  /// cellSampleExponent), not the equal layers' own. The generators of a start (the first
  /// frame, or after the filter's history reset) are the first n of them, so one frame gives
  /// what `sample` writes. Afterwards light i's
  /// generator is the new sampled position i where it lies within
  /// FrameProcessorOptions::cellFollowDeg of light i's last generator (the scene moved it), else
  /// light i's last unfiltered cell centroid (one Lloyd step: inverse-transform positions in dim
  /// regions jump with noise, dx = du / pdf, and a light should not follow them). Levels are not
  /// prefixes of each other; each level is filtered in time on its own, each light's direction
  /// and rgb (index k of a level is the same light from frame to frame).
  Cells,
};
/// equal, cells (names.h).
NameTable<Weighting> weightingNames();
std::string_view weightingName(Weighting w);
/// "equal" or "cells"; an error naming the choices otherwise.
Result<Weighting> weightingFromName(std::string_view name);

/// The weighting by default: cells, chosen on the bench's tuning half (issue 11).
inline constexpr Weighting kDefaultWeighting = Weighting::Cells;

struct FrameProcessorOptions {
  SampleOptions sample;          ///< N (the whole list), method, pattern
  TemporalFilterOptions filter;  ///< frame rate and filter kind
  /// Cells by default (chosen on the bench's tuning half, issue 11); FrameLights::lights is the
  /// equal-power progressive list whatever the weighting, so only `levels` depend on it.
  Weighting weighting = kDefaultWeighting;
  /// With Weighting::Cells: how cells are assigned and where a light points (cell_weights.h).
  CellWeightOptions cells;
  /// With Weighting::Cells: a light's generator follows its newly sampled position when that
  /// moved by at most this angle [deg] since the last frame (see Weighting::Cells; 180: always,
  /// the positions of every frame's sampling). 5 was chosen on the temporal bench's tuning
  /// half (apartment, park, studio; noise, rotate, seam-sun): smaller ones lose the moving sun.
  double cellFollowDeg = 5.0;
  /// With Weighting::Cells: the levels' positions are sampled (same method and pattern) from
  /// the map with each cell's luminance raised to this power (temperMap in polar_map.h; 1: the
  /// radiance itself, the equal layers' density). A compact source can give power to only as
  /// many lights as it has map cells, so under Y^1 most lights of a sunny map crowd onto the
  /// sun and carry nothing (160 of 256 on park); a flatter density spreads them over the sky
  /// and the sun still gets the lights its cells can feed. 0.75 ranked first of {1, 0.75, 0.5}
  /// on the bench's tuning half and second (2 % behind 0.5) on the checking half, at half the
  /// score of 1 on both (docs/results.md, "Issue 17").
  double cellSampleExponent = 0.75;
  /// Light counts of the complete lists to produce besides the whole list, each in [1, N]
  /// (larger ones are clipped to N). Empty: none.
  std::vector<std::size_t> levels;
};

/// One complete light list of `count` lights.
struct LightLevel {
  std::size_t count = 0;
  LightSet lights;
  /// False when this frame did not compute the level (FrameProcessor::setDemand): `lights` is
  /// then the last list computed, and is not to be published for this frame.
  bool computed = true;
  /// Weighting::Cells: each light's angular extent, radians, one per light: the radius of the
  /// uniform disc whose power is spread as that of the light's cell (CellWeighter::extents;
  /// the size of its shadow's penumbra), filtered in time with the light (its square with the
  /// level's taps, TemporalFilterOptions::perLightExtent), so it does not flicker. Empty for
  /// Weighting::Equal (not known: the lights are samples, not cells).
  std::vector<float> extent;
};

/// What one frame gives.
struct FrameLights {
  std::uint64_t captureTimeNs = 0;
  glm::dvec3 mapPower{0.0};      ///< the map's integral of L_rgb (before filtering)
  double mapLuminance = 0.0;     ///< its luminance Phi_Y
  /// The whole filtered progressive list (N equal-power lights), whatever the weighting: the
  /// progressive layers are cut from it.
  LightSet lights;
  /// False when this frame did not compute the progressive list (FrameProcessor::setDemand:
  /// Weighting::Cells and no one takes the layers); `lights` is then the last one computed.
  bool lightsComputed = true;
  /// One per FrameProcessorOptions::levels, in that order. Equal: the rescaled prefixes of
  /// `lights`. Cells: the cell-integrated lights of count generators (Weighting::Cells), each
  /// level filtered in time by its own TemporalFilter (same options, with per-light power), so
  /// index k of a level is one light from frame to frame and Sum rgb is the filtered map power.
  std::vector<LightLevel> levels;
  /// SH L2 of the frame's upper-hemisphere radiance (lower hemisphere taken as black), real
  /// basis, DESIGN.md order (0,0),(1,-1),(1,0),(1,1),(2,-2),(2,-1),(2,0),(2,1),(2,2):
  /// L_lm = integral over the hemisphere of L(w) Y_lm(w) dw, per channel. Irradiance-ready by
  /// the Ramamoorthi-Hanrahan convolution: E(n) = Sum_lm A_l L_lm Y_lm(n) with A_0 = pi,
  /// A_1 = 2pi/3, A_2 = pi/4 (sh.h: shIrradiance). Computed from the unfiltered map.
  std::array<glm::dvec3, 9> sh{};
  TemporalFilterFrame filter;    ///< what the temporal filter did with this frame
  double sampleUs = 0.0;         ///< time spent sampling this frame (0 for hold())
  double filterUs = 0.0;         ///< time spent filtering and cutting the levels
  double cellsUs = 0.0;          ///< time spent on cell weights of all levels and the SH
};

/// Options for one complete list of options.sample.count lights in options.weighting, as
/// `sample` writes it for one map: with Cells, levels = {N} (the cell-integrated list of all N
/// positions); with Equal, no levels (the list is FrameLights::lights).
FrameProcessorOptions singleListOptions(FrameProcessorOptions options);
/// That list from a frame processed with singleListOptions: levels[0] with Cells (lights when
/// there is no level), else lights.
const LightSet& singleList(const FrameLights& frame, Weighting weighting);
/// That list's extents (LightLevel::extent of levels[0] with Cells; empty otherwise).
std::span<const float> singleListExtent(const FrameLights& frame, Weighting weighting);

class FrameProcessor {
 public:
  explicit FrameProcessor(const FrameProcessorOptions& options);

  /// Processes one captured map. The result stays valid until the next call.
  const FrameLights& process(const PolarMap& map, std::uint64_t capture_time_ns);
  /// Repeats the last frame's sampled lights (and cell levels) at a later time (a camera
  /// holding its picture: used to flush the filter's delay at the end of a sequence). Before
  /// any frame: an empty set.
  const FrameLights& hold(std::uint64_t capture_time_ns);
  /// The last result (empty before the first frame).
  const FrameLights& last() const { return frame_; }
  /// Forgets the filter's history: the next frame starts as the first.
  void reset();
  /// What the next frames must compute (the stream server sets it from its subscriptions and
  /// recorder before each frame): the progressive list where `lights`, level k where levels[k]
  /// (levels beyond the span: computed). With Weighting::Equal the levels are prefixes of the
  /// progressive list, which is then computed whenever a level is. A level not computed for a
  /// frame starts again (its filter's history and generators forgotten) when it is next
  /// computed, as at the first frame. Nothing is allocated. Default: everything.
  void setDemand(bool lights, std::span<const bool> levels);

  const FrameProcessorOptions& options() const { return options_; }
  const TemporalFilter& filter() const { return filter_; }
  /// The filter's group delay: output at frame t estimates the scene at t - delayFrames(). Cell
  /// levels have it too: their cells are integrated on the current map and then filtered (the
  /// temporal bench's "best delay" column checks it).
  double delayFrames() const { return filter_.delayFrames(); }
  double delayMs() const { return filter_.delayMs(); }
  /// The frames processed (process() calls; hold() not counted).
  std::uint64_t frames() const { return frames_; }

 private:
  void filterWhole(std::uint64_t capture_time_ns);
  void weightCells(const PolarMap& map);
  void filterLevels(std::uint64_t capture_time_ns);

  FrameProcessorOptions options_;
  LightSampler sampler_;
  TemporalFilter filter_;
  std::optional<CellWeighter> cells_;       // for the last map size (rebuilt if it changes)
  std::optional<ShProjector> sh_;           // likewise
  std::vector<TemporalFilter> levelFilters_;  // Cells: one per level
  std::vector<LightSet> levelRaw_;          // Cells: each level's unfiltered lights
  std::vector<std::vector<float>> levelRawExtent_;  // Cells: and their extents
  std::vector<std::vector<glm::vec3>> generators_;  // Cells: each level's cell generators
  SampleResult sampled_;
  LightSampler cellSampler_;   // Cells: the levels' positions, from tempered_
  PolarMap tempered_;          // Cells: the map with luminance^cellSampleExponent
  SampleResult cellSampled_;
  FrameLights frame_;
  std::uint64_t frames_ = 0;
  bool wantLights_ = true;
  glm::dvec3 levelPower_{0.0};   // Cells: the map's integral, what the levels carry
  std::vector<char> wantLevel_;  // per level (setDemand)
};

}  // namespace ls
