#include "ls/render/tonemap.h"

#include <algorithm>
#include <cmath>

namespace ls::render {

double reinhardScale(double logAverage, std::optional<double> exposureEv) {
  if (exposureEv && std::isfinite(*exposureEv)) return std::exp2(*exposureEv);
  const double avg = std::isfinite(logAverage) ? std::exp(logAverage) : 1.0;
  return kReinhardKey / std::max(avg, kLogAverageDelta);
}

ToneAdaptation::ToneAdaptation(double timeConstantSeconds)
    : tau_(std::isfinite(timeConstantSeconds) && timeConstantSeconds > 0 ? timeConstantSeconds
                                                                          : 0.5) {}

double ToneAdaptation::update(double logAverage, double dtSeconds) {
  if (!std::isfinite(logAverage)) return adapted_;
  if (!initialised_) {
    adapted_ = logAverage;
    initialised_ = true;
    return adapted_;
  }
  if (!(dtSeconds > 0) || !std::isfinite(dtSeconds)) return adapted_;
  // Exact discretisation of d(adapted)/dt = (target - adapted) / tau over dt.
  adapted_ += (logAverage - adapted_) * (1.0 - std::exp(-dtSeconds / tau_));
  return adapted_;
}

double ToneAdaptation::timeToReach(double fraction) const {
  if (!(fraction > 0)) return 0.0;
  if (fraction >= 1) return INFINITY;
  return -tau_ * std::log1p(-fraction);
}

}  // namespace ls::render
