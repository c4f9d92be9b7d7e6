#include "ls/core/fir_design.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <utility>

#include "remez.h"

namespace ls {
namespace {

constexpr std::array<double, 9> kPaperRaw = {0.06216, 0.01296, -0.13816, 0.28315, 0.65223,
                                             0.28315, -0.13816, 0.01296, 0.06216};

// Normalise to unit DC gain: w_k / Sum w.
std::array<double, 9> normalisedPaperTaps() {
  double sum = 0.0;
  for (double w : kPaperRaw) sum += w;
  std::array<double, 9> out{};
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = kPaperRaw[k] / sum;
  return out;
}

const std::array<double, 9> kPaperTaps = normalisedPaperTaps();

// Clamp a frame rate to the supported range.
double sanitizeFps(double fps) {
  if (!std::isfinite(fps)) return kPaperFps;
  return std::clamp(fps, 1.0, 1000.0);
}

// |H(e^{j w})| of an FIR, w = 2 pi f / fps: H = Sum_k w_k z^k with z = e^{-j w}, the powers by
// repeated multiplication, renormalised every 64 steps (error ~ L eps, far below 1e-9 here).
double magnitude(std::span<const double> taps, double omega) {
  const std::complex<double> step = std::polar(1.0, -omega);
  std::complex<double> z(1.0, 0.0), h(0.0, 0.0);
  for (std::size_t k = 0; k < taps.size(); ++k) {
    h += taps[k] * z;
    z *= step;
    if ((k & 63u) == 63u) z = std::polar(1.0, -omega * static_cast<double>(k + 1));
  }
  return std::abs(h);
}

// Pass-band ripple as a linear deviation: dp = (10^(r/20) - 1) / (10^(r/20) + 1).
double passDeviation(double rippleDb) {
  const double g = std::pow(10.0, rippleDb / 20.0);
  return (g - 1.0) / (g + 1.0);
}

}  // namespace

std::vector<double> designLowpassFirOfLength(std::size_t length, const FirSpec& spec) {
  if (length == 0 || length > 4 * kMaxFirLength) return {};
  const double dp = passDeviation(spec.passRippleDb);
  const double ds = std::pow(10.0, -spec.stopAttenuationDb / 20.0);
  std::vector<float> h(length);
  if (!detail::remezLowpass(h, static_cast<float>(spec.passHz / spec.fps),
                            static_cast<float>(spec.stopHz / spec.fps),
                            static_cast<float>(dp / ds))) {
    return {};
  }
  std::vector<double> taps(length);
  double sum = 0.0;
  for (std::size_t k = 0; k < length; ++k) {
    taps[k] = static_cast<double>(h[k]);
    if (!std::isfinite(taps[k])) return {};
    sum += taps[k];
  }
  if (!(std::abs(sum) > 1e-6)) return {};
  // Normalise to unit DC gain and make exactly symmetric: w_k = w_{L-1-k} = mean / Sum.
  for (std::size_t k = 0; k < length / 2; ++k) {
    const double m = 0.5 * (taps[k] + taps[length - 1 - k]);
    taps[k] = taps[length - 1 - k] = m;
  }
  sum = 0.0;
  for (double w : taps) sum += w;
  for (double& w : taps) w /= sum;
  return taps;
}

std::span<const double> paperTaps() { return kPaperTaps; }

double attenuationDb(std::span<const double> taps, double freqHz, double fps) {
  const double omega = 2.0 * std::numbers::pi * freqHz / fps;
  return -20.0 * std::log10(std::max(magnitude(taps, omega), 1e-15));
}

FirSpec firSpecFor(double fps) {
  FirSpec spec;
  spec.fps = sanitizeFps(fps);
  // Edge rule: never above the paper's normalised edges 1/3 and 3/7 of the frame rate.
  spec.passHz = std::min(kPassEdgeHz, spec.fps * kPassEdgeHz / kPaperFps);
  spec.stopHz = std::min(kStopEdgeHz, spec.fps * kStopEdgeHz / kPaperFps);
  return spec;
}

std::size_t estimateFirLength(const FirSpec& spec) {
  // Herrmann: L = Dinf(dp, ds) / df - f(dp, ds) df + 1, logs base 10.
  const double lp = std::log10(passDeviation(spec.passRippleDb));
  const double ls = -spec.stopAttenuationDb / 20.0;
  const double dinf = (0.005309 * lp * lp + 0.07114 * lp - 0.4761) * ls -
                      (0.00266 * lp * lp + 0.5941 * lp + 0.4278);
  const double f = 11.01217 + 0.51244 * (lp - ls);
  const double df = (spec.stopHz - spec.passHz) / spec.fps;
  const double len = dinf / df - f * df + 1.0;
  if (!std::isfinite(len)) return kMaxFirLength;
  std::size_t length = static_cast<std::size_t>(std::ceil(std::clamp(len, 3.0, 1e6)));
  if (length % 2 == 0) ++length;
  return std::min(length, kMaxFirLength);
}

FirDesign measureFir(std::span<const double> taps, const FirSpec& spec) {
  FirDesign d;
  d.taps.assign(taps.begin(), taps.end());
  d.spec = spec;
  // Dense grid: 16 points per tap per band, at least 1024.
  const std::size_t n = std::max<std::size_t>(1024, 16 * taps.size());
  double gMin = 1e300, gMax = 0.0;
  for (std::size_t i = 0; i <= n; ++i) {
    const double f = spec.passHz * static_cast<double>(i) / static_cast<double>(n);
    const double g = magnitude(taps, 2.0 * std::numbers::pi * f / spec.fps);
    gMin = std::min(gMin, g);
    gMax = std::max(gMax, g);
  }
  d.passRippleDb = 20.0 * std::log10(gMax / std::max(gMin, 1e-15));
  double sMax = 0.0;
  const double nyquist = 0.5 * spec.fps;
  for (std::size_t i = 0; i <= n; ++i) {
    const double f = spec.stopHz + (nyquist - spec.stopHz) * static_cast<double>(i) /
                                       static_cast<double>(n);
    sMax = std::max(sMax, magnitude(taps, 2.0 * std::numbers::pi * f / spec.fps));
  }
  d.stopAttenuationDb = -20.0 * std::log10(std::max(sMax, 1e-15));
  d.meetsSpec = d.passRippleDb <= spec.passRippleDb && d.stopAttenuationDb >= spec.stopAttenuationDb;
  return d;
}

FirDesign designLowpassFir(const FirSpec& spec) {
  FirDesign best = measureFir(std::array<double, 1>{1.0}, spec);
  best.meetsSpec = false;
  const bool valid = std::isfinite(spec.fps) && spec.fps > 0.0 && spec.passHz > 0.0 &&
                     spec.passHz < spec.stopHz && spec.stopHz < 0.5 * spec.fps &&
                     spec.passRippleDb > 0.0 && spec.stopAttenuationDb > 0.0;
  if (!valid) return best;
  // Shortest odd length that meets the spec, searched from the estimate: down while the
  // shorter design still meets it, else up.
  // Herrmann's formula runs 8-10 % short for this loose spec: start 8 % above it.
  std::size_t start = static_cast<std::size_t>(1.08 * static_cast<double>(estimateFirLength(spec)));
  start = std::min(start | 1u, kMaxFirLength);
  for (std::size_t length = start; length <= kMaxFirLength; length += 2) {
    std::vector<double> taps = designLowpassFirOfLength(length, spec);
    if (taps.empty()) continue;
    best = measureFir(taps, spec);
    if (best.meetsSpec) break;
  }
  if (best.meetsSpec && best.taps.size() == start) {
    for (std::size_t length = start - 2; length >= 3; length -= 2) {
      std::vector<double> taps = designLowpassFirOfLength(length, spec);
      if (taps.empty()) break;
      FirDesign shorter = measureFir(taps, spec);
      if (!shorter.meetsSpec) break;
      best = std::move(shorter);
    }
  }
  return best;
}

}  // namespace ls
