#pragma once
// Tone mapping on the CPU side: the Reinhard global operator's parameters and the temporal
// adaptation of the log-average luminance (paper section 5.1). The per-pixel operator runs on
// the GPU (renderer.cpp) with exactly reinhardScale().
#include <optional>

namespace ls::render {

/// Key value a of Reinhard et al. 2002: the log-average maps to a.
inline constexpr double kReinhardKey = 0.18;
/// delta in log-average = exp(mean log(delta + Y)): keeps black pixels finite.
inline constexpr double kLogAverageDelta = 1e-4;

/// Scale applied to scene luminance before L / (1 + L): with a fixed exposure EV the scale is
/// 2^EV (EV 0: radiance 1 maps to 0.5); else key / exp(logAverage).
double reinhardScale(double logAverage, std::optional<double> exposureEv);

/// Exponential adaptation of the log-average luminance (natural log):
///   adapted += (target - adapted) (1 - exp(-dt / tau)).
/// A step in the input reaches 1 - 1/e of its size after tau and 90 % after tau ln 10
/// (= 1.15 s at the default tau = 0.5 s); a constant input is a fixed point. The first update
/// (or the first after reset()) takes the input as it is. Non-finite input is ignored (the
/// adapted value is kept); dt <= 0 or non-finite changes nothing.
class ToneAdaptation {
 public:
  explicit ToneAdaptation(double timeConstantSeconds = 0.5);
  double update(double logAverage, double dtSeconds);
  double adapted() const { return adapted_; }
  bool initialised() const { return initialised_; }
  double timeConstant() const { return tau_; }
  /// Seconds for a step to reach `fraction` (0..1) of its size: -tau ln(1 - fraction).
  double timeToReach(double fraction) const;
  void reset() { initialised_ = false; }

 private:
  double tau_;
  double adapted_ = 0.0;
  bool initialised_ = false;
};

}  // namespace ls::render
