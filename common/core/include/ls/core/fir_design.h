#pragma once
// Low-pass FIR taps for the temporal filter of the light stream (paper section 3.3): the paper's
// 9 taps for 21 fps, a Parks-McClellan design for any other frame rate, and the magnitude
// response used to check both.
//
// Frequencies are in Hz of the frame rate: a signal that repeats every k frames at `fps` frames
// per second has frequency fps / k; the Nyquist frequency is fps / 2.
#include <cstddef>
#include <span>
#include <vector>

namespace ls {

/// Frame rate [Hz] for which the paper's taps were designed.
inline constexpr double kPaperFps = 21.0;
/// Pass-band edge [Hz] of the paper's design (lighting changes slower than this are kept).
inline constexpr double kPassEdgeHz = 7.0;
/// Stop-band edge [Hz] of the paper's design (flicker faster than this is removed).
inline constexpr double kStopEdgeHz = 9.0;
/// Peak-to-peak pass-band ripple [dB] the designed filters promise.
inline constexpr double kPassRippleDb = 1.0;
/// Minimum stop-band attenuation [dB] the designed filters promise: the paper's taps reach
/// 21.4 dB (their worst point over 9..10.5 Hz at 21 fps), so a designed filter is at least as good.
inline constexpr double kStopAttenuationDb = 21.0;
/// Longest FIR the designer returns (taps); 1000 fps needs about 350.
inline constexpr std::size_t kMaxFirLength = 511;

/// The paper's 9 taps w1..w9 = 0.06216, 0.01296, -0.13816, 0.28315, 0.65223 (symmetric),
/// divided by their sum 1.09245 so the DC gain is exactly 1.
std::span<const double> paperTaps();

/// Attenuation [dB] of an FIR at `freqHz` when run at `fps`: -20 log10 |H(e^{j 2 pi f / fps})|
/// with H(z) = Sum_k taps[k] z^-k. Positive where the filter attenuates, 0 dB at unit gain,
/// negative where it amplifies; |H| is floored at 1e-15, so the result is at most 300 dB.
double attenuationDb(std::span<const double> taps, double freqHz, double fps);

/// What a designed low-pass promises at one frame rate.
struct FirSpec {
  double fps = kPaperFps;                          ///< frame rate [Hz]
  double passHz = kPassEdgeHz;                     ///< pass-band edge [Hz]
  double stopHz = kStopEdgeHz;                     ///< stop-band edge [Hz]
  double passRippleDb = kPassRippleDb;             ///< peak-to-peak gain over [0, passHz] [dB]
  double stopAttenuationDb = kStopAttenuationDb;   ///< min attenuation over [stopHz, fps/2] [dB]
};

/// The spec used at `fps` (clamped to [1, 1000] Hz; non-finite gives kPaperFps).
/// Edge rule: passHz = min(7, fps / 3), stopHz = min(9, 3 fps / 7). At 21 fps and above the
/// paper's 7 / 9 Hz edges are kept; below 21 fps both edges scale with the frame rate so the
/// normalised spec (1/3 and 3/7 of fps, i.e. 2/3 and 6/7 of Nyquist) equals the paper's own,
/// which keeps the stop edge below Nyquist and the filter short.
FirSpec firSpecFor(double fps);

/// Herrmann's estimate of the length (taps) a Parks-McClellan low-pass needs, rounded up to odd
/// (type I, integer group delay): L = Dinf(dp, ds) / df - f(dp, ds) df + 1, with
/// dp = (10^(r/20) - 1) / (10^(r/20) + 1), ds = 10^(-As/20), df = (stop - pass) / fps. For this
/// loose spec (1 dB, 21 dB) it runs about 10 % short, which designLowpassFir corrects.
std::size_t estimateFirLength(const FirSpec& spec);

/// A designed low-pass and what it achieves.
struct FirDesign {
  std::vector<double> taps;   ///< odd length, symmetric (linear phase), Sum = 1 (DC gain 1)
  FirSpec spec;               ///< what was asked
  double passRippleDb = 0.0;  ///< achieved peak-to-peak gain over [0, passHz] [dB]
  double stopAttenuationDb = 0.0;  ///< achieved min attenuation over [stopHz, fps/2] [dB]
  bool meetsSpec = false;     ///< passRippleDb <= spec and stopAttenuationDb >= spec
};

/// Parks-McClellan (liquid-dsp firdespm) equiripple low-pass for `spec`, pass weight 1, stop
/// weight dp/ds, of the shortest odd length that meets the spec: starting at 1.08 x
/// estimateFirLength(spec) (made odd) it adds 2 taps until the response, measured on a dense grid after
/// normalising to DC gain 1, meets the spec, or removes 2 while it still does. If kMaxFirLength
/// is reached the last design is returned with meetsSpec = false. Invalid specs (not
/// 0 < pass < stop < fps/2, ripple or attenuation <= 0) give the identity {1}. Never returns non-finite taps: if
/// every design run fails, the result is the single tap {1} (identity) with meetsSpec = false.
FirDesign designLowpassFir(const FirSpec& spec);

/// One Parks-McClellan run at a fixed length (the fixed-order design): same bands and weights as
/// designLowpassFir, normalised to Sum = 1 and made exactly symmetric. Empty if liquid-dsp fails
/// or returns non-finite taps.
std::vector<double> designLowpassFirOfLength(std::size_t length, const FirSpec& spec);

/// Measured response of `taps` against `spec` (fills passRippleDb, stopAttenuationDb, meetsSpec).
FirDesign measureFir(std::span<const double> taps, const FirSpec& spec);

}  // namespace ls
