#include "ls/client/budget_controller.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "ls/core/stats.h"

namespace ls::client {

namespace {

// The median of a completed measurement window (its upper median for an even count,
// ls/core/stats.h), which is emptied for the next one.
double takeMedian(std::vector<double>& window) {
  const double m = ls::median(window);
  window.clear();
  return m;
}

}  // namespace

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
  const double m = takeMedian(window_);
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


// ---------------------------------------------------------------------------------------------
// LevelBudget

namespace {

std::string ms(double v) { return fmt::format("{:.3g} ms", v); }
std::string bps(double v) { return fmt::format("{:.4g} B/s", v); }

}  // namespace

LevelBudget::LevelBudget(LevelBudgetOptions options) : options_(options) {
  options_.shadowStepRatio = std::max(options_.shadowStepRatio, 1.01);
  options_.window = std::max(options_.window, 1);
  options_.holdFrames = std::max(options_.holdFrames, 0);
  options_.maxHoldDoublings = std::clamp(options_.maxHoldDoublings, 0, 30);
  // Smax, round(Smax r^-i) ..., 0: distinct counts, largest first.
  for (int i = 0;; ++i) {
    const double k = std::pow(options_.shadowStepRatio, -static_cast<double>(i));
    const auto s = static_cast<std::size_t>(std::llround(static_cast<double>(options_.maxShadows) * k));
    if (shadowLadder_.empty() || s < shadowLadder_.back()) shadowLadder_.push_back(s);
    if (s == 0 || i > 10000) break;
  }
  if (shadowLadder_.back() != 0) shadowLadder_.push_back(0);
}

bool LevelBudget::setLevels(std::vector<std::size_t> lights, int start, int ceiling,
                            std::vector<double> estimatedBytesPerSecond) {
  lights_ = std::move(lights);
  estimatedRate_ = std::move(estimatedBytesPerSecond);
  if (estimatedRate_.size() != lights_.size() ||
      std::any_of(estimatedRate_.begin(), estimatedRate_.end(),
                  [](double v) { return !(v > 0.0) || !std::isfinite(v); }))
    estimatedRate_.clear();
  window_.clear();
  prevConfig_.reset();
  perLight_.reset();
  perShadow_.reset();
  blocks_.clear();
  measuredRate_.clear();
  if (lights_.empty()) return false;
  const int top = static_cast<int>(lights_.size()) - 1;
  ceiling_ = std::clamp(ceiling, 0, top);
  level_ = std::clamp(start, 0, ceiling_);
  rateLevel_ = options_.bytesPerSecond > 0.0 ? level_ : ceiling_;
  shadows_ = shadowCap(level_);
  changes_.push_back({frame_, level_, lightsOf(level_), shadows_,
                      fmt::format("start: level {} of {} (the stream budget allows up to level {})",
                                  level_, lights_.size(), ceiling_)});
  return true;
}

bool LevelBudget::setCeiling(int ceiling) {
  if (!active()) return false;
  ceiling_ = std::clamp(ceiling, 0, static_cast<int>(lights_.size()) - 1);
  if (!(options_.bytesPerSecond > 0.0) || rateLevel_ > ceiling_) rateLevel_ = ceiling_;
  const bool frameBudget = options_.targetMs > 0.0;
  const int next = frameBudget ? std::min(level_, rateLevel_) : rateLevel_;
  if (next == level_) return false;
  change(next, frameBudget ? std::min(shadows_, shadowCap(next)) : shadowCap(next),
         fmt::format("the light budget: at most level {}", ceiling_));
  return true;
}

std::size_t LevelBudget::shadowCap(int level) const {
  return std::min(options_.maxShadows, lightsOf(level));
}

std::size_t LevelBudget::shadowBelow(std::size_t s) const {
  for (std::size_t v : shadowLadder_)
    if (v < s) return v;
  return 0;
}

std::size_t LevelBudget::shadowAbove(std::size_t s) const {
  std::size_t up = shadowLadder_.front();
  for (std::size_t v : shadowLadder_)
    if (v > s) up = v;
  return std::max(up, s);
}

bool LevelBudget::blocked(const Config& c) const {
  const auto it = blocks_.find(c);
  return it != blocks_.end() && frame_ < it->second.until;
}

void LevelBudget::block(const Config& c) {
  const auto [it, fresh] = blocks_.try_emplace(c);
  Block& b = it->second;
  b.failures = fresh ? 0 : std::min(b.failures + 1, options_.maxHoldDoublings);
  b.until = frame_ + (static_cast<std::uint64_t>(options_.holdFrames) << b.failures);
}

void LevelBudget::change(int level, std::size_t shadows, std::string why) {
  level_ = level;
  shadows_ = shadows;
  window_.clear();
  changes_.push_back({frame_, level_, lightsOf(level_), shadows_, std::move(why)});
}

bool LevelBudget::update(double frameMs, int renderedLevel, std::size_t renderedShadows) {
  ++frame_;
  if (!active() || !(options_.targetMs > 0.0) || !std::isfinite(frameMs) || frameMs < 0.0)
    return false;
  // A frame of the level being left, or before the shadow count took effect: not this window's.
  if (renderedLevel != level_ || renderedShadows != shadows_) {
    window_.clear();
    return false;
  }
  window_.push_back(frameMs);
  if (window_.size() < static_cast<std::size_t>(options_.window)) return false;
  const double m = takeMedian(window_);
  lastMedian_ = m;
  ++windows_;
  learn(m);
  return frameDecision(m);
}

void LevelBudget::learn(double m) {
  const Config now{level_, shadows_};
  if (prevConfig_ && *prevConfig_ != now) {
    const double dL = static_cast<double>(lightsOf(now.first)) -
                      static_cast<double>(lightsOf(prevConfig_->first));
    const double dS = static_cast<double>(now.second) - static_cast<double>(prevConfig_->second);
    const double dm = m - prevMedian_;
    if (dL != 0.0 && dS == 0.0) {
      perLight_ = std::max(0.0, dm / dL);
    } else if (dS != 0.0 && dL == 0.0) {
      perShadow_ = std::max(0.0, dm / dS);
    } else if (dL != 0.0 && perShadow_) {
      perLight_ = std::max(0.0, (dm - *perShadow_ * dS) / dL);
    } else if (dS != 0.0 && perLight_) {
      perShadow_ = std::max(0.0, (dm - *perLight_ * dL) / dS);
    }
  }
  prevConfig_ = now;
  prevMedian_ = m;
}

bool LevelBudget::frameDecision(double m) {
  const double target = options_.targetMs;
  const double aim = target * options_.downTarget;
  const double nowLights = static_cast<double>(lightsOf(level_));
  const double nowShadows = static_cast<double>(shadows_);
  const std::string over = fmt::format("frame time: median {} > {}", ms(m), ms(target * options_.upperBand));
  if (m > target * options_.upperBand) {
    // Lights first, while they help: the floor is level 0; "not helping" needs a measurement.
    bool lightsHelp = level_ > 0;
    std::string noHelp;
    if (lightsHelp && perLight_) {
      const double saving = *perLight_ * (nowLights - static_cast<double>(lightsOf(0)));
      if (saving < options_.noHelpFraction * m) {
        lightsHelp = false;
        noHelp = fmt::format(", fewer lights would save {} (measured {:.3g} ms a light)", ms(saving),
                             *perLight_);
      }
    }
    if (lightsHelp) {
      int next = level_ - 1;
      // The measured cost per light says how far (the shadow maps are kept, a pessimistic guess)
      while (perLight_ && *perLight_ > 0.0 && next > 0 &&
             m - *perLight_ * (nowLights - static_cast<double>(lightsOf(next))) > aim)
        --next;
      const std::size_t s = std::min(shadows_, shadowCap(next));
      block({level_, shadows_});
      change(next, s, over + ": fewer lights, the shadow maps kept" +
                          (s < shadows_ ? std::string(" (as many as the lights)") : std::string()));
      return true;
    }
    if (shadows_ > 0) {
      std::size_t s = shadowBelow(shadows_);
      // (a cost per map measured as nothing, noise, says nothing about how far: one step)
      while (perShadow_ && *perShadow_ > 0.0 && s > 0 &&
             m - *perShadow_ * (nowShadows - static_cast<double>(s)) > aim)
        s = shadowBelow(s);
      block({level_, shadows_});
      change(level_, s,
             over + (level_ == 0 ? ", lights at the floor" : noHelp) + ": fewer shadow maps");
      return true;
    }
    return false;  // the floor without shadow maps: nothing left to give
  }
  if (!(m < target * options_.lowerBand)) return false;
  const std::string under = fmt::format("frame time: median {} < {}", ms(m), ms(target * options_.lowerBand));
  // Shadow maps first (up to the lights of the level); no more lights while maps are missing.
  const std::size_t cap = shadowCap(level_);
  // With the cost per map / per light measured, a step is taken when its prediction fits; not
  // yet measured, one step is tried (and measured: a failure is blocked and backs off).
  if (shadows_ < cap) {
    const auto predict = [&](std::size_t s) {
      return m + perShadow_.value_or(0.0) * (static_cast<double>(s) - nowShadows);
    };
    std::size_t s = std::min(shadowAbove(shadows_), cap);
    if (blocked({level_, s}) || (perShadow_ && predict(s) > aim)) return false;
    while (perShadow_) {  // measured: as far as the prediction allows
      const std::size_t more = std::min(shadowAbove(s), cap);
      if (more == s || blocked({level_, more}) || predict(more) > aim) break;
      s = more;
    }
    change(level_, s, under + (perShadow_ ? fmt::format(": shadow maps back first (predicted {})",
                                                        ms(predict(s)))
                                          : std::string(": shadow maps back first (a step, to measure)")));
    return true;
  }
  if (level_ < std::min(ceiling_, rateLevel_)) {
    const int next = level_ + 1;
    const double predicted =
        m + perLight_.value_or(0.0) * (static_cast<double>(lightsOf(next)) - nowLights);
    if (blocked({next, shadows_}) || (perLight_ && predicted > aim)) return false;
    change(next, shadows_, under + (perLight_ ? fmt::format(": more lights (predicted {})", ms(predicted))
                                              : std::string(": more lights (a step, to measure)")));
    return true;
  }
  return false;
}

bool LevelBudget::updateRate(double levelBytesPerSecond, double otherBytesPerSecond) {
  const double budget = options_.bytesPerSecond;
  if (!active() || !(budget > 0.0) || !std::isfinite(levelBytesPerSecond) ||
      !std::isfinite(otherBytesPerSecond) || levelBytesPerSecond <= 0.0)
    return false;
  // Level k's expected bytes/s: the measured level's, scaled by the light count: by the bytes
  // per light between it and the nearest other level measured (a message's fixed part cancels),
  // or, with no other level measured yet, by the ratio of the stream's estimates (its bytes per
  // light and per message), or n_k / n without them (which over-estimates a larger level).
  measuredRate_[level_] = levelBytesPerSecond;
  const double n = static_cast<double>(lights());
  std::optional<double> perLight;
  for (int d = 1; d < static_cast<int>(lights_.size()) && !perLight; ++d) {
    for (const int k : {level_ - d, level_ + d}) {
      const auto it = measuredRate_.find(k);
      if (perLight || it == measuredRate_.end()) continue;
      const double dn = n - static_cast<double>(lightsOf(k));
      if (dn != 0.0) perLight = std::max(0.0, (levelBytesPerSecond - it->second) / dn);
    }
  }
  const auto expected = [&](int k) {
    const double nk = static_cast<double>(lightsOf(k));
    const double level =
        perLight                ? levelBytesPerSecond + *perLight * (nk - n)
        : !estimatedRate_.empty() ? levelBytesPerSecond * estimatedRate_[static_cast<std::size_t>(k)] /
                                        estimatedRate_[static_cast<std::size_t>(level_)]
                                  : levelBytesPerSecond * nk / std::max(n, 1.0);
    return level + std::max(0.0, otherBytesPerSecond);
  };
  const double measured = levelBytesPerSecond + std::max(0.0, otherBytesPerSecond);
  const int before = rateLevel_;
  std::string why;
  if (measured > budget && level_ > 0) {
    int k = level_ - 1;
    while (k > 0 && expected(k) > budget) --k;
    rateLevel_ = k;
    why = fmt::format("rate: level {} measured {} > {}: level {} (expected {})", level_,
                      bps(measured), bps(budget), k, bps(expected(k)));
  } else if (measured <= budget && rateLevel_ < ceiling_ &&
             expected(rateLevel_ + 1) <= options_.rateUpMargin * budget) {
    ++rateLevel_;
    why = fmt::format("rate: level {} expected {} <= {:g} x {}", rateLevel_, bps(expected(rateLevel_)),
                      options_.rateUpMargin, bps(budget));
  }
  if (rateLevel_ == before) return false;
  const bool frameBudget = options_.targetMs > 0.0;
  // Without a frame-time target the level is the rate's; with one, the rate only caps it.
  const int next = frameBudget ? std::min(level_, rateLevel_) : rateLevel_;
  const std::size_t s = frameBudget ? std::min(shadows_, shadowCap(next)) : shadowCap(next);
  if (next == level_ && s == shadows_) {
    changes_.push_back({frame_, level_, lightsOf(level_), shadows_,
                        why + fmt::format(" (the frame time keeps level {})", level_)});
    return false;
  }
  change(next, s, why);
  return true;
}

}  // namespace ls::client
