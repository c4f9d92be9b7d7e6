#pragma once
// Single-channel hot regions: bright light whose power is (almost) all in one of R, G, B.
//
// Real light is never that pure in linear Rec. 709 RGB: the sun, skies, sunsets, tungsten,
// candles, sodium street lamps (even low-pressure sodium's 589 nm line, clipped into Rec. 709,
// has 16% of its r + g + b outside red) spread over at least two channels. A hot region with
// one channel only is a capture or processing fault: a clipped or dead channel, a compression or
// resampling artefact (the bundled park map's sun was blue only, data/README.md), a broken
// debayer. The lights sampled from it carry
// its false colour into every render, so `sample` and `serve` say so.
//
// The rule, on a PolarMap (cell power = radiance x the cell's solid angle, per channel):
//   - a cell's brightness is r + g + b (not luminance: a blue-only cell would hide behind
//     luminance's 7% weight of blue); non-finite and negative channel values count as 0;
//   - a cell is hot when its brightness is at least `hotFactor` (default 10) times the map's
//     mean brightness (its r + g + b power over the hemisphere's 2 pi sr);
//   - hot cells form regions by 8-connectivity, wrapping in phi, the cells of row 0 all
//     touching at the zenith;
//   - a region's core is its cells at `coreFraction` (default 0.1) of its brightest cell or
//     more: the light itself, without the halo (scattered light, flare, the sky around) whose
//     colour is the sky's as much as the light's;
//   - a core is reported when it carries at least `minPowerShare` (default 1%) of the map's
//     r + g + b power and one channel holds at least `channelShare` (default 0.95) of the core's
//     own r + g + b power. Direction, power share and channel are the core's.
// 0.95 is the threshold because the most saturated real light stays below it: the bundled
// sunset's sun core is 0.87 red (measured), low-pressure sodium 0.84 red (its CIE chromaticity
// into Rec. 709), and the tests' tungsten, high-pressure sodium, deep red sun and deep blue sky
// colours 0.52-0.74 (and a sky is not hot); the bundled park map's damaged sun core was 1.000
// blue. A light
// outside the Rec. 709 gamut (a saturated red or blue LED) is one channel in RGB as well and is
// reported too: what the sampler gets from it is the same.
//
// Cost: two passes over the map (one to total the power, one to threshold it) plus a flood
// fill over the hot cells; no allocation once the detector has seen a map of the size (the
// regions it returns are capped at kMaxSingleChannelRegions, which the 1% floor cannot exceed).
// Black, empty, all-NaN or all-negative maps give no region.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/polar_map.h"

namespace ls {

struct SingleChannelOptions {
  double hotFactor = 10.0;      ///< hot: brightness >= hotFactor x the map's mean brightness
  double channelShare = 0.95;   ///< single-channel: one channel's share of the core's power
  double minPowerShare = 0.01;  ///< ignore regions below this share of the map's power
  double coreFraction = 0.1;    ///< a region's core: its cells at this fraction of its peak or more
};

/// One single-channel hot region.
struct SingleChannelRegion {
  glm::dvec3 direction{0.0, 0.0, 1.0};  ///< unit, r+g+b-power-weighted mean of its core's cells
  double powerShare = 0.0;   ///< its core's r + g + b power over the map's r + g + b power
  int channel = 0;           ///< the dominant channel: 0 red, 1 green, 2 blue
  double channelShare = 0.0; ///< that channel's share of the core's r + g + b power
  glm::dvec3 power{0.0};     ///< the core's power per channel (radiance x sr)
  std::size_t cells = 0;     ///< cells of its core
  std::size_t regionCells = 0;  ///< hot cells of the whole region
};

/// At most this many regions are returned (no more can reach the default minPowerShare of 1%).
inline constexpr std::size_t kMaxSingleChannelRegions = 100;

/// "red", "green", "blue" (anything else: "?").
const char* channelName(int channel);

/// Reusable detector: keeps its buffers between maps of the same size (one per stream).
class SingleChannelDetector {
 public:
  explicit SingleChannelDetector(SingleChannelOptions options = {});

  /// The single-channel hot regions of `map`, largest power share first. The reference stays
  /// valid until the next detect().
  const std::vector<SingleChannelRegion>& detect(const PolarMap& map);
  const std::vector<SingleChannelRegion>& regions() const { return regions_; }
  const SingleChannelOptions& options() const { return options_; }

 private:
  void resize(int width, int height);

  SingleChannelOptions options_;
  int width_ = 0;
  int height_ = 0;
  std::vector<double> rowSolidAngle_;        // per row, sr
  std::vector<double> sinTheta_, cosTheta_;  // per row, at the cell centre
  std::vector<double> cosPhi_, sinPhi_;      // per column, at the cell centre
  std::vector<float> brightness_;            // per cell: r + g + b, cleaned
  std::vector<std::uint8_t> state_;          // per cell: 0 cold, 1 hot, 2 taken
  std::vector<std::uint32_t> queue_;         // flood fill: every region's cells in turn
  std::vector<SingleChannelRegion> regions_;
};

/// Once-per-episode reporting over a stream of maps (`serve`'s frames, a `sample` sequence): the
/// detector on every map, an event when a single-channel region appears (none in the map before)
/// and when it clears, and the count of maps that had one. No allocation per map once sized.
class SingleChannelMonitor {
 public:
  enum class Event { None, Appeared, Cleared };
  explicit SingleChannelMonitor(SingleChannelOptions options = {}) : detector_(options) {}

  /// Detects on `map`. Appeared: this map has a region and the previous one had none (the first
  /// map counts as after none); Cleared: the reverse; None otherwise.
  Event update(const PolarMap& map);
  /// The regions of the last map given to update().
  const std::vector<SingleChannelRegion>& regions() const { return detector_.regions(); }
  /// describeSingleChannelRegion() of the largest region of the last map, ", and N more regions"
  /// when there are several; empty when there is none.
  std::string describe() const;
  /// Maps given to update() that had a region.
  std::uint64_t framesSeen() const { return framesSeen_; }
  bool active() const { return active_; }

 private:
  SingleChannelDetector detector_;
  bool active_ = false;
  std::uint64_t framesSeen_ = 0;
};

/// One-off form of SingleChannelDetector::detect().
std::vector<SingleChannelRegion> findSingleChannelRegions(const PolarMap& map,
                                                          SingleChannelOptions options = {});

/// One line for a log: "single-channel hot region (clipped or damaged channels?): blue holds
/// 100.0% of its core's power, 30.1% of the map's power, direction phi 216.1 deg theta 79.5 deg
/// (x -0.795, y -0.579, z 0.182), 6 cells".
std::string describeSingleChannelRegion(const SingleChannelRegion& region);

}  // namespace ls
