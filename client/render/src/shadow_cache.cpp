// ShadowCache: slot assignment and the per-frame redraw plan (see shadow_cache.h).
#include "ls/render/shadow_cache.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace ls::render {

namespace {

double angleBetween(const glm::vec3& a, const glm::vec3& b) {
  // atan2 of |a x b| and a.b: accurate for tiny angles, where acos(dot) is not.
  const glm::dvec3 x(a), y(b);
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

}  // namespace

double ShadowCache::moved(int s) const {
  const Slot& slot = slots_[static_cast<std::size_t>(s)];
  return angleBetween(slot.wanted, slot.drawn);
}

void ShadowCache::assign(std::span<const glm::vec3> wanted, bool byIdentity,
                         std::vector<int>& slotOf) {
  const std::size_t w = wanted.size();
  slotOf.assign(w, -1);
  for (Slot& s : slots_) s.inUse = false;
  if (slots_.size() < w) slots_.resize(w);
  // Each wanted direction's best cosine to a drawn map; the most confident first, each taking
  // the best slot still free, except that by identity direction k keeps slot k whenever that
  // map is as good as its best (a stream's light k is the same light from frame to frame; a
  // list that is not the same lights, e.g. another level of equal size, is matched by
  // direction instead). A never-drawn slot scores below every drawn one.
  pairs_.clear();
  for (std::size_t k = 0; k < w; ++k) {
    float best = -3.0f;
    for (const Slot& s : slots_) {
      if (s.valid) best = std::max(best, glm::dot(wanted[k], s.drawn));
    }
    pairs_.emplace_back(best, static_cast<std::uint32_t>(k));
  }
  std::sort(pairs_.begin(), pairs_.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  taken_.assign(slots_.size(), 0);
  for (const auto& [best, k] : pairs_) {
    const Slot& own = slots_[k];
    if (byIdentity && !taken_[k] &&
        (!own.valid ? best < -2.0f : glm::dot(wanted[k], own.drawn) >= best - 1e-6f)) {
      taken_[k] = 1;
      slotOf[k] = static_cast<int>(k);
      continue;
    }
    int bestSlot = -1;
    float bestDot = -4.0f;
    for (std::size_t s = 0; s < slots_.size(); ++s) {
      if (taken_[s]) continue;
      const float d = slots_[s].valid ? glm::dot(wanted[k], slots_[s].drawn) : -2.0f;
      if (d > bestDot) {
        bestDot = d;
        bestSlot = static_cast<int>(s);
      }
    }
    taken_[static_cast<std::size_t>(bestSlot)] = 1;  // there are at least w slots
    slotOf[k] = bestSlot;
  }
  for (std::size_t k = 0; k < w; ++k) {
    Slot& s = slots_[static_cast<std::size_t>(slotOf[k])];
    s.wanted = wanted[k];
    s.inUse = true;
  }
  used_ = w;
}

void ShadowCache::plan(std::uint64_t frame, double thresholdRad, std::size_t budget,
                       std::vector<int>& redraw) {
  redraw.clear();
  candidates_.clear();
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    Slot& s = slots_[i];
    if (!s.inUse) continue;
    const double m = s.valid ? angleBetween(s.wanted, s.drawn) : 1e9;  // never drawn: first
    if (m > thresholdRad) {
      if (!s.stale) {
        s.stale = true;
        s.staleSince = frame;
      }
      candidates_.emplace_back(m, static_cast<int>(i));
    } else {
      s.stale = false;
    }
  }
  std::sort(candidates_.begin(), candidates_.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  // Slots without a map are drawn whatever the budget (a light never shades with a map that
  // was not drawn for it); the budget limits the redraws of maps that moved.
  std::size_t invalid = 0;
  while (invalid < candidates_.size() &&
         !slots_[static_cast<std::size_t>(candidates_[invalid].second)].valid) {
    ++invalid;
  }
  const std::size_t take =
      budget == 0 ? candidates_.size()
                  : std::min(candidates_.size(), invalid + std::min(budget, candidates_.size() - invalid));
  for (std::size_t k = 0; k < take; ++k) {
    Slot& s = slots_[static_cast<std::size_t>(candidates_[k].second)];
    s.drawn = s.wanted;
    s.valid = true;
    s.stale = false;
    redraw.push_back(candidates_[k].second);
  }
  staleSlots_ = candidates_.size() - take;
  staleFrames_ = 0;
  for (std::size_t k = take; k < candidates_.size(); ++k) {
    const Slot& s = slots_[static_cast<std::size_t>(candidates_[k].second)];
    staleFrames_ = std::max<std::uint64_t>(staleFrames_, frame - s.staleSince);
  }
}

void ShadowCache::invalidate() {
  for (Slot& s : slots_) s.valid = false;
}

}  // namespace ls::render
