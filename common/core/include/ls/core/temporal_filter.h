#pragma once
// Temporal filter of the light stream (paper section 3.3): removes flicker from a sequence of
// LightSets by low-pass filtering, per light index, the direction, and, per frame, the total
// power (RGB). One TemporalFilter per stream; its state is the history.
//
// Per frame, input: a LightSet (light i keeps identity i across frames), the frame's total power
// P = Sum rgb (RGB, irradiance) and the capture timestamp [ns]. Output: a LightSet of the same
// size where
//   direction_i = normalise(Sum_k w_k d_i[t-k])                       (the filtered 3D vector)
//   rgb_i,c     = in_rgb_i,c * Pf_c / Sum_j in_rgb_j,c,  Pf = Sum_k w_k P[t-k]   (per channel c)
// so Sum rgb_out = Pf (the filtered power) and the lights keep their relative colours. (The IIR
// applies its recursion to d_i and P in the same way; None passes both through.) `power` may
// differ from Sum in_rgb (e.g. an exact integral of the map): it is what is filtered, and the
// output sums to its filtered value either way. Directions are kept in float, power in double.
// With Options::perLightPower each light's rgb is filtered too, and the total still comes from P:
//   f_i,c       = max(0, Sum_k w_k in_rgb_i,c[t-k])        (clamped: the FIR's taps undershoot)
//   rgb_i,c     = f_i,c * Pf_c / Sum_j f_j,c               (Pf_c / N if Sum_j f_j,c = 0)
// so a light's share of the power is as steady as its direction (lights whose power follows
// noise in the frame, e.g. cell-integrated ones, keep steady powers) and Sum rgb_out = Pf still.
// With Options::perLightExtent (and perLightPower) each light also carries an angular extent
// alpha (radians, the process overload with extents), filtered as its second moment with the
// same taps or recursion, clamped like the power: extent_out_i = sqrt(max(0, Sum_k w_k
// alpha_i[t-k]^2)), so a shadow's penumbra is as steady as its light (a missing, negative or
// non-finite input extent counts as 0).
// Storage is structure-of-arrays: one contiguous slot of 3N floats per tap (6N with per-light
// power: x, y, z, r, g, b per light) in a ring buffer; nothing is allocated per frame once the
// largest light count has been seen.
//
// Alignment: a linear-phase FIR of order M (M + 1 symmetric taps) delays every frequency by
// exactly M/2 frames, so the output produced at input frame t estimates the scene at frame
// t - M/2, i.e. at capture time t_ns - delayMs() * 1e6. The output is not shifted back in time
// (that would need future frames): a consumer that wants sync with another stream delays that
// stream by delayFrames(). The paper's 9 taps at 21 fps: M/2 = 4 frames = 190.5 ms. The IIR
// is not linear phase; delayFrames() is its group delay at DC (low frequencies, i.e. slow
// lighting changes, lag by that much; faster ones by less).
//
// Defined behaviour (each is tested in tests/core/temporal_filter_test.cpp):
// - Start-up: the first frame (and the first frame after a reset) fills the whole history, so a
//   constant input is reproduced exactly from frame 0 and the start has no ramp from black.
// - Dropped frames: a capture-time step dt > Options::gapFactor (1.5) frame periods of
//   Options::fps means k = round(dt / period) - 1 frames are missing. If
//   k <= gapFillLimitFrames() the last frame is repeated k times (the filter runs as if the
//   camera had held the picture: the FIR pushes it k times, the IIR steps k times on it), else
//   the history is reset and the new frame starts it again as at start-up. A timestamp earlier
//   than the previous one (a stream restart or a replay loop) also resets; an equal one counts
//   as the next frame. None only counts missing frames (it has no history).
// - Light count changes: lights with index >= the previous count start their own history,
//   filled with their first value (as at start-up); lights beyond the new count are dropped
//   (if they come back they are new lights). An empty set is valid and gives an empty output.
// - Cancelling directions: when |Sum_k w_k d_i[t-k]| < Options::minFilteredNorm (a light that
//   jumps to the antipode, opposite directions cancel) the output direction is the newest
//   sanitised input direction of that light.
// - Zero power: the power filter takes 0 like any value. Pf is clamped to >= 0 per channel (the
//   FIR's negative taps undershoot after a step down to black). If a channel's Sum in_rgb is 0
//   but Pf > 0 (the scene just went black, the filtered power fades out), Pf is shared equally
//   among the lights, so Sum rgb_out = Pf still holds; with no lights nothing carries it.
// - Non-finite input is sanitised, never propagated: a direction whose squared length is off 1
//   by more than 1e-4 is renormalised; one with a NaN/Inf component or length < 1e-6 is replaced by that light's previous input direction (+z for a new light); an
//   rgb component that is NaN, Inf or negative becomes 0; a power component that is NaN, Inf or
//   negative is replaced by Sum rgb of that channel (after sanitising). Output rgb is clamped to
//   the largest finite float. lastFrame() counts what was sanitised.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/fir_design.h"
#include "ls/core/light_set.h"
#include "ls/core/names.h"

namespace ls {

enum class FilterKind {
  PaperFir21Hz,  ///< the paper's 9 taps (designed for 21 fps), delay 4 frames
  DesignedFir,   ///< Parks-McClellan for Options::fps (see firSpecFor, designLowpassFir)
  Iir,           ///< critically damped 2nd order low-pass (two equal real poles), -3 dB at
                 ///< min(7 Hz, fps / 3); low latency, not linear phase, no overshoot
  None,          ///< identity (sanitising only), delay 0
};

/// The FIR for a frame rate: PaperFir21Hz within 21 +- 0.5 fps, DesignedFir otherwise.
FilterKind kindFor(double fps);

/// The filter a user names (--filter): the FIR (whose kind depends on the frame rate, kindFor),
/// the IIR, or none. FilterKind is what runs; this is what is asked for.
enum class FilterChoice { Fir, Iir, None };
/// fir, iir, none (names.h).
NameTable<FilterChoice> filterChoiceNames();
std::string_view filterChoiceName(FilterChoice c);
std::optional<FilterChoice> parseFilterChoice(std::string_view name);
/// The kind that runs for a choice at `fps`: Fir -> kindFor(fps), Iir, None.
FilterKind filterKindFor(FilterChoice choice, double fps);

struct TemporalFilterOptions {
  /// Nominal frame rate [Hz], clamped to [1, 1000] (non-finite: 21). Sets the design of
  /// DesignedFir, the IIR's cutoff and the frame period for gap detection.
  double fps = kPaperFps;
  /// Filter to run; kindFor(fps) picks the FIR that fits fps.
  FilterKind kind = FilterKind::PaperFir21Hz;
  /// Below this length of the filtered direction vector the newest input direction is output
  /// (>= 0; negative or NaN gives 1e-3).
  float minFilteredNorm = 1e-3f;
  /// A capture-time step above gapFactor frame periods means frames are missing (>= 1, else 1.5).
  double gapFactor = 1.5;
  /// Filter each light's rgb too (with the same taps or recursion as its direction), not only
  /// the total: a light's power then does not follow noise in its share (see the header note).
  bool perLightPower = false;
  /// With perLightPower: filter a per-light extent beside it (see the header note).
  bool perLightExtent = false;
};

/// What happened to the last frame (for tests and the server's log).
struct TemporalFilterFrame {
  std::size_t missingFrames = 0;      ///< frames missing before this one (from timestamps)
  std::size_t filledFrames = 0;       ///< of those, repeated from the previous frame
  bool historyReset = false;          ///< start-up, long gap or time going backwards
  std::size_t newLights = 0;          ///< lights that started their own history this frame
  std::size_t sanitizedValues = 0;    ///< directions / rgb / power components replaced
  std::size_t directionFallbacks = 0; ///< lights whose filtered vector cancelled
};

class TemporalFilter {
 public:
  explicit TemporalFilter(const TemporalFilterOptions& options = {});

  /// Filter one frame into `out` (its storage is reused: no allocation once the light count
  /// has been seen). `power` is the frame's total power, normally in.totalRgb().
  void process(const LightSet& in, const glm::dvec3& power, std::uint64_t capture_time_ns,
               LightSet& out);
  /// The same with each light's extent (radians, `extent` one per light or empty: 0) filtered
  /// into `extentOut` (resized to the light count; storage reused) when Options::perLightExtent
  /// is set; without it `extentOut` is cleared.
  void process(const LightSet& in, std::span<const float> extent, const glm::dvec3& power,
               std::uint64_t capture_time_ns, LightSet& out, std::vector<float>& extentOut);
  /// As above, returning a new LightSet.
  LightSet process(const LightSet& in, const glm::dvec3& power, std::uint64_t capture_time_ns);

  /// Forget the history: the next frame starts as the first.
  void reset();

  FilterKind kind() const { return kind_; }
  double fps() const { return fps_; }
  /// The FIR taps in use (Sum = 1); empty for Iir and None.
  std::span<const double> taps() const { return taps_; }
  /// Group delay [frames]: M/2 for an FIR of order M (M + 1 taps); for the IIR its group delay
  /// at DC, 2p/(1-p) with p = 1 - iirAlpha(); 0 for None. Output at frame t ~ scene at t - delay.
  double delayFrames() const;
  /// Group delay [ms] at a frame rate: delayFrames() * 1000 / fps.
  double delayMs(double fps) const { return delayFrames() * 1000.0 / fps; }
  /// Group delay [ms] at the configured frame rate.
  double delayMs() const { return delayMs(fps_); }
  /// Attenuation [dB] of this filter at a frequency (see attenuationDb in fir_design.h).
  double attenuationDb(double freqHz) const;
  /// Longest run of missing frames that is filled rather than reset: the tap count of the
  /// FIR; for the IIR the frames until its pole's memory p^k falls below 1e-3; 0 for None.
  std::size_t gapFillLimitFrames() const;
  /// The IIR's per-stage smoothing factor a in y += a (x - y) (0 for the other kinds).
  double iirAlpha() const { return alpha_; }

  /// Filtered power Pf of the last frame (after clamping to >= 0): Sum of its output rgb
  /// (0 for an empty frame, which has no light to carry it).
  glm::dvec3 filteredPower() const { return lastPower_; }
  const TemporalFilterFrame& lastFrame() const { return frame_; }

 private:
  // History access: slot s holds w_ * capacity_ floats (x, y, z of each light, and with
  // perLightPower its r, g, b, with perLightExtent its extent squared, interleaved).
  float* slot(std::size_t s) { return hist_.data() + s * w_ * capacity_; }
  std::size_t slotBack(std::size_t k) const { return (head_ + length_ - k) % length_; }

  void handleTime(std::uint64_t t_ns);
  void ensureCapacity(std::size_t n);
  void sanitizeInput(const LightSet& in, std::span<const float> extent, const glm::dvec3& power,
                     const float* prev);
  void pushFir(bool restart);
  void stepIir(const float* x, const glm::dvec3& p);
  void writeOutput(const LightSet& in, const float* filtered, const float* newest,
                   const glm::dvec3& pf, LightSet& out);
  void writePerLightPower(const float* filtered, const glm::dvec3& pf, LightSet& out);
  void run(const LightSet& in, std::span<const float> extent, const glm::dvec3& power,
           std::uint64_t capture_time_ns, LightSet& out, std::vector<float>* extentOut);

  TemporalFilterOptions options_;
  FilterKind kind_;
  double fps_;
  std::vector<double> taps_;   // FIR taps (double, for the power)
  std::vector<float> tapsF_;   // the same in float (for directions)
  std::size_t length_ = 1;     // history slots (FIR taps; 1 otherwise)
  double alpha_ = 0.0;         // IIR smoothing factor per stage
  std::size_t w_ = 3;          // floats per light: 3 (direction), 6 (and rgb), 7 (and extent^2)

  std::size_t capacity_ = 0;   // lights the buffers hold
  std::size_t count_ = 0;      // lights in the history (last frame's size)
  std::size_t countNew_ = 0;   // lights in this frame
  std::size_t head_ = 0;       // slot of the newest frame
  std::vector<float> hist_;    // FIR: length_ slots of 3 * capacity_
  std::vector<glm::dvec3> powerHist_;  // FIR: length_ powers
  std::vector<float> cur_;     // sanitised input directions of this frame
  std::vector<float> prev_;    // IIR / None: last sanitised input directions
  std::vector<float> acc_;     // filtered vectors
  std::vector<float> s1_, s2_; // IIR stage states
  glm::dvec3 pw1_{0.0}, pw2_{0.0};  // IIR power states
  glm::dvec3 curPower_{0.0};   // sanitised power of this frame
  glm::dvec3 sumRgb_{0.0};     // Sum of sanitised input rgb of this frame
  bool rgbClean_ = true;       // this frame's rgb needed no sanitising
  glm::dvec3 lastPower_{0.0};
  std::uint64_t lastTime_ = 0;
  bool started_ = false;
  bool restart_ = false;       // set by handleTime: this frame restarts the history
  TemporalFilterFrame frame_;
};

}  // namespace ls
