#include "ls/client/budget_controller.h"

#include <algorithm>
#include <cmath>

namespace ls::client {

BudgetController::BudgetController(BudgetOptions options) : options_(options) {
  options_.stepRatio = std::max(options_.stepRatio, 1.01);
  options_.window = std::max(options_.window, 1);
  options_.minLights = std::max<std::size_t>(options_.minLights, 1);
  options_.holdFrames = std::max(options_.holdFrames, 0);
  options_.maxHoldDoublings = std::clamp(options_.maxHoldDoublings, 0, 30);
  window_.reserve(static_cast<std::size_t>(options_.window));
  ladder_.push_back({});  // nothing available yet
}

void BudgetController::setAvailable(std::size_t lights) {
  if (started_ && lights == available_) return;
  // Start (or restart after an empty stream) at the top; otherwise keep the light count.
  const std::size_t current = started_ && available_ > 0 ? level().lights : lights;
  started_ = true;
  available_ = lights;
  ladder_.clear();
  const std::size_t maxShadows = std::min(options_.maxShadows, lights);
  // Level i: L = round(Lmax r^-i), S = round(Smax r^-i); only distinct levels are kept.
  for (int i = 0;; ++i) {
    const double k = std::pow(options_.stepRatio, -static_cast<double>(i));
    BudgetLevel l;
    l.lights = std::max(static_cast<std::size_t>(std::llround(static_cast<double>(lights) * k)),
                        std::min(options_.minLights, lights));
    l.shadows = std::min(static_cast<std::size_t>(std::llround(static_cast<double>(maxShadows) * k)),
                         l.lights);
    if (ladder_.empty() || !(l == ladder_.back())) ladder_.push_back(l);
    if (l.lights <= std::min(options_.minLights, lights) && l.shadows == 0) break;
    if (i > 10000) break;  // unreachable: k -> 0 ends the ladder long before
  }
  index_ = enabled() ? indexForLights(std::min(current, lights)) : 0;
  window_.clear();
  ceiling_.reset();
  failures_ = 0;
}

int BudgetController::indexForLights(std::size_t lights) const {
  for (std::size_t i = 0; i < ladder_.size(); ++i) {
    if (ladder_[i].lights <= lights) return static_cast<int>(i);
  }
  return static_cast<int>(ladder_.size()) - 1;
}

BudgetLevel BudgetController::level() const { return ladder_[static_cast<std::size_t>(index_)]; }

bool BudgetController::blocked(int index) const {
  return ceiling_ && index <= *ceiling_ && frame_ < blockedUntil_;
}

bool BudgetController::update(double frameMs) {
  ++frame_;
  if (!enabled() || !std::isfinite(frameMs) || frameMs < 0.0) return false;
  window_.push_back(frameMs);
  if (window_.size() < static_cast<std::size_t>(options_.window)) return false;
  std::vector<double> sorted = window_;
  window_.clear();
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                   sorted.end());
  const double m = sorted[sorted.size() / 2];
  lastMedian_ = m;
  ++windows_;
  const double target = options_.targetMs;
  const int lowest = static_cast<int>(ladder_.size()) - 1;
  const double logR = std::log(options_.stepRatio);

  if (m > target * options_.upperBand && index_ < lowest) {
    // Over budget: as many steps as a cost proportional to the level needs, at least one.
    const double need = std::log(m / (target * options_.downTarget)) / logR;
    int steps = std::max(1, static_cast<int>(std::ceil(need)));
    // Ladder indices are distinct levels; convert the step count on the geometric scale to the
    // level whose light count is at most L * r^-steps.
    const double aim = static_cast<double>(level().lights) * std::pow(options_.stepRatio, -steps);
    int next = std::max(index_ + 1, indexForLights(static_cast<std::size_t>(std::floor(aim))));
    next = std::min(next, lowest);
    failures_ = ceiling_ && *ceiling_ == index_ ? std::min(failures_ + 1, options_.maxHoldDoublings)
                                                : 0;
    ceiling_ = index_;
    blockedUntil_ = frame_ + (static_cast<std::uint64_t>(options_.holdFrames) << failures_);
    index_ = next;
    ++changes_;
    return true;
  }
  if (m < target * options_.lowerBand && index_ > 0 && !blocked(index_ - 1)) {
    const BudgetLevel up = ladder_[static_cast<std::size_t>(index_ - 1)];
    const BudgetLevel now = level();
    // Proportional prediction of the cost one level up (over-estimates a frame with a fixed part).
    const double ratio = std::max(
        static_cast<double>(up.lights) / static_cast<double>(std::max<std::size_t>(now.lights, 1)),
        now.shadows > 0 ? static_cast<double>(up.shadows) / static_cast<double>(now.shadows) : 1.0);
    if (options_.predictUp && m * ratio >= target * options_.upperBand) return false;
    --index_;
    ++changes_;
    return true;
  }
  return false;
}

}  // namespace ls::client
