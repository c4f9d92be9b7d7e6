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
#include <map>
#include <optional>
#include <string>
#include <utility>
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

// ---------------------------------------------------------------------------------------------
// LevelBudget: the same frame-time target (--frame-ms T) and a byte-rate budget (--rate B) on a
// stream with light levels, by changing the subscription: the lights are the stream's levels
// (8, 24, 72, 216, 648 ...), complete cell-weighted lists, so fewer lights means a smaller
// level, not a prefix; the shadow maps are a ladder of their own (Smax = --shadows, then
// round(Smax r^-i), r = shadowStepRatio, down to 0), at most the lights of the level.
//
// A slow node keeps its shadows before it keeps far lights. Every `window` frames measured at the
// current (level, shadows) it takes their median m:
//   - m > T * upperBand: the light level steps down (shadow maps stay, clipped to the lights of
//     the smaller level) to the first level the measured cost per light predicts within
//     T * downTarget (one step while the cost per light is not yet measured), down to the
//     floor (level 0); only at the floor, or when the measurement says fewer lights would not
//     help (going to the floor would save less than noHelpFraction of m), shadow maps go, by
//     the measured cost per map (one ladder step while unmeasured). The (level, shadows) left
//     is blocked for holdFrames frames, doubled each time it fails again (today's back-off).
//   - m < T * lowerBand: shadow maps come back first (up to min(Smax, lights)), then the light
//     level, one level at a time, each only when not blocked and the predicted cost (m plus the
//     measured cost per light / per map, or a proportional guess while unmeasured, which
//     over-estimates) is within T * downTarget;
//   - otherwise it holds.
// The costs per light and per map are measured from consecutive windows that differ in one of
// the two (m = a L + b S + c locally; a change of both is attributed with the other's slope).
//
// The byte rate sets the highest level the node may take: once a rate window has been measured
// on the level subscribed alone (updateRate), it steps down when that level's measured bytes/s
// plus the other topics' exceed B (to the largest level whose expected rate fits, the expected
// rate of level k being the measured one scaled by the light count: by the bytes per light
// measured between two levels, before that by the stream's estimates' ratio (or n_k / n)), and up by one
// level when the next level's expected rate fits within rateUpMargin * B. The frame-time budget
// moves below it.
//
// level() is what to subscribe to; the frames rendered lag behind it while the subscription
// changes (StreamClient::requestLevel): update() ignores frames of another level or shadow
// count than the controller's, so a window measures one configuration only.
struct LevelBudgetOptions {
  double targetMs = 0.0;          ///< frame-time target T (ms); 0: the frame time moves nothing
  double bytesPerSecond = 0.0;    ///< byte-rate budget B; 0: off
  std::size_t maxShadows = 16;    ///< Smax (--shadows)
  double shadowStepRatio = 1.414214;  ///< r of the shadow ladder: 2^(1/2)
  int window = 8;
  double upperBand = 1.0;
  double lowerBand = 0.8;
  double downTarget = 0.9;        ///< steps (down and up) aim at T * downTarget
  int holdFrames = 60;
  int maxHoldDoublings = 8;
  double noHelpFraction = 0.05;   ///< fewer lights "do not help" below this saving (measured)
  double rateUpMargin = 0.8;      ///< the next level's expected bytes/s must fit B * this
};

/// One change of the level or the shadow count, and why (the log line and the stats trace).
struct LevelChange {
  std::uint64_t frame = 0;  ///< frames measured (update() calls) when it was decided
  int level = 0;
  std::size_t lights = 0;
  std::size_t shadows = 0;
  std::string why;
};

class LevelBudget {
 public:
  explicit LevelBudget(LevelBudgetOptions options);

  /// The stream's levels (light counts, smallest first), the level taken now (`start`) and the
  /// highest the node may take (`ceiling`, the stream budget's choice: --lights, --layers,
  /// --target-error, or the top). Starts at `start` with min(Smax, n_start) shadow maps and
  /// forgets what it measured (a new stream segment). `estimatedBytesPerSecond` (optional, one
  /// per level: the stream's own estimate from StreamInfo) shapes a rate budget's first step up
  /// before two levels have been measured. False when `lights` is empty.
  bool setLevels(std::vector<std::size_t> lights, int start, int ceiling,
                 std::vector<double> estimatedBytesPerSecond = {});
  /// One displayed frame: its time (ms), the level its lights came from and the shadow maps it
  /// used. True when level() or shadows() changed (changes().back() says why).
  bool update(double frameMs, int renderedLevel, std::size_t renderedShadows);
  /// A rate window measured on level() alone: its bytes/s and the other topics' bytes/s. True
  /// when level() changed.
  bool updateRate(double levelBytesPerSecond, double otherBytesPerSecond);

  /// The highest level the node may take (the window's + / - keys); a level above it goes
  /// down to it at once. True when level() changed.
  bool setCeiling(int ceiling);
  int ceiling() const { return ceiling_; }
  bool active() const { return !lights_.empty(); }
  int level() const { return level_; }
  std::size_t lights() const { return lights_.empty() ? 0 : lights_[static_cast<std::size_t>(level_)]; }
  std::size_t shadows() const { return shadows_; }
  /// The highest level the byte rate allows now (the ceiling without --rate).
  int rateLevel() const { return rateLevel_; }
  const std::vector<std::size_t>& shadowLadder() const { return shadowLadder_; }
  const std::vector<LevelChange>& changes() const { return changes_; }
  std::uint64_t windows() const { return windows_; }
  std::optional<double> lastMedianMs() const { return lastMedian_; }
  /// Measured ms per light / per shadow map (nullopt until two windows tell).
  std::optional<double> msPerLight() const { return perLight_; }
  std::optional<double> msPerShadow() const { return perShadow_; }
  const LevelBudgetOptions& options() const { return options_; }

 private:
  using Config = std::pair<int, std::size_t>;  // (level, shadows)
  std::size_t lightsOf(int level) const { return lights_[static_cast<std::size_t>(level)]; }
  std::size_t shadowCap(int level) const;
  std::size_t shadowBelow(std::size_t s) const;  // next ladder value below s (0 stays 0)
  std::size_t shadowAbove(std::size_t s) const;  // next ladder value above s (Smax stays)
  bool blocked(const Config& c) const;
  void block(const Config& c);
  void learn(double m);
  bool frameDecision(double m);
  void change(int level, std::size_t shadows, std::string why);

  LevelBudgetOptions options_;
  std::vector<std::size_t> lights_;
  std::vector<std::size_t> shadowLadder_;  // Smax first, 0 last
  int level_ = 0;
  int ceiling_ = 0;
  int rateLevel_ = 0;
  std::size_t shadows_ = 0;
  std::vector<double> window_;
  std::optional<double> lastMedian_;
  std::uint64_t frame_ = 0;
  std::uint64_t windows_ = 0;
  std::vector<LevelChange> changes_;
  // The previous window's configuration and median (the slopes come from consecutive windows)
  std::optional<Config> prevConfig_;
  double prevMedian_ = 0.0;
  std::optional<double> perLight_, perShadow_;
  struct Block {
    std::uint64_t until = 0;
    int failures = 0;
  };
  std::map<Config, Block> blocks_;
  std::map<int, double> measuredRate_;  // level -> its latest measured bytes/s
  std::vector<double> estimatedRate_;   // per level, the stream's estimate (or empty)
};

}  // namespace ls::client
