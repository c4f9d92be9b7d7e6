#pragma once
// BudgetController: holds a frame-time target (--frame-ms T) by choosing how many lights and
// shadow maps the renderer uses, from the frame times it measures.
//
// The controller moves along a geometric ladder of quality levels: level i renders
// L_i = max(minLights, round(Lmax r^-i)) lights and S_i = round(Smax r^-i) shadow maps (r =
// stepRatio, Lmax the lights available, Smax = min(--shadows, Lmax)), so lights and shadows
// shrink together and keep the ratio the user asked for. Every `window` frames measured at
// the current level it takes their median m and
//   - m > T * upperBand: steps down by the steps a cost proportional to the level predicts
//     (ceil(log(m / (T * target)) / log r), at least one) and remembers the level it left
//     as a ceiling;
//   - m < T * lowerBand and m * L_{i-1} / L_i < T * upperBand (the proportional model, which
//     over-estimates the cost of a step up when the frame has a fixed part) and the level above
//     is not blocked by a ceiling: one step up;
//   - otherwise it holds.
// Hysteresis: the band between lowerBand and upperBand holds, and a level that was over budget
// is not tried again for holdFrames frames, doubled every time it fails again (so a steady
// stream never oscillates between two counts: at worst a probe after 2^k * holdFrames frames).
// setAvailable() (the stream's light count changed) rebuilds the ladder at the nearest light
// count and forgets the ceilings. With targetMs = 0 the controller is off: it always returns
// Lmax lights and Smax shadows.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace ls::client {

struct BudgetOptions {
  double targetMs = 0.0;          ///< frame-time target T (ms); 0: off
  std::size_t maxShadows = 16;    ///< Smax before clipping to the light count (--shadows)
  std::size_t minLights = 1;      ///< never fewer lights than this (when available)
  double stepRatio = 1.189207;    ///< r: 2^(1/4) between ladder levels
  int window = 8;                 ///< frames measured per decision (median)
  double upperBand = 1.0;         ///< median above T * upperBand: step down
  double lowerBand = 0.8;         ///< median below T * lowerBand: consider one step up
  double downTarget = 0.9;        ///< a step down aims at T * downTarget
  bool predictUp = true;          ///< refuse a step up the proportional model says overshoots
  int holdFrames = 60;            ///< first back-off below a failed level (frames)
  int maxHoldDoublings = 8;       ///< back-off cap: holdFrames * 2^maxHoldDoublings
};

/// What to render now.
struct BudgetLevel {
  std::size_t lights = 0;
  std::size_t shadows = 0;
  bool operator==(const BudgetLevel&) const = default;
};

class BudgetController {
 public:
  explicit BudgetController(BudgetOptions options);

  /// The stream (or light list) now carries `lights` lights; the ladder follows. The first
  /// call starts at the top level (all lights, Smax shadows).
  void setAvailable(std::size_t lights);
  /// One measured frame (ms) at the current level; true when the level changed.
  bool update(double frameMs);

  BudgetLevel level() const;
  bool enabled() const { return options_.targetMs > 0.0; }
  std::size_t available() const { return available_; }
  /// Distinct levels of the ladder now.
  const std::vector<BudgetLevel>& ladder() const { return ladder_; }
  /// Level changes so far (for traces and tests).
  std::uint64_t changes() const { return changes_; }
  /// Windows measured so far (each gives one decision).
  std::uint64_t windows() const { return windows_; }
  /// The median of the last completed window (ms), if any.
  std::optional<double> lastMedianMs() const { return lastMedian_; }
  const BudgetOptions& options() const { return options_; }

 private:
  int indexForLights(std::size_t lights) const;
  bool blocked(int index) const;

  BudgetOptions options_;
  std::size_t available_ = 0;
  bool started_ = false;
  std::vector<BudgetLevel> ladder_;  // distinct levels, ladder_[0] the top
  int index_ = 0;
  std::vector<double> window_;
  std::optional<double> lastMedian_;
  std::uint64_t frame_ = 0;
  std::uint64_t changes_ = 0;
  std::uint64_t windows_ = 0;
  // The ceiling: the lowest level index that was over budget, blocked until blockedUntil_.
  std::optional<int> ceiling_;
  std::uint64_t blockedUntil_ = 0;
  int failures_ = 0;
};

}  // namespace ls::client
