#pragma once
// ShadowCache: which shadow-map layers a frame must redraw (the renderer's "shadow update" pass;
// plain CPU bookkeeping, no GL, so it is tested on its own).
//
// A slot is one layer of the shadow-map array. It remembers the direction its map was drawn
// for (`drawn`) and the direction the current light list wants (`wanted`). On a new list,
// assign() maps each wanted shadow direction to a slot, greedily by direction: each direction's
// best cosine to a drawn map, the most confident first, each taking the best slot still free,
// so a map is reused by whichever new direction it is nearest to and new directions take free
// slots; byIdentity (each light has its own map, and the stream's light k is the same light from
// frame to frame, DESIGN.md) prefers slot k for direction k whenever that map is as near as the
// best one (a list of other lights, e.g. another level, still matches by direction).
// Per frame, plan() lists the slots to redraw: those never drawn (or invalidated: the scene
// moved, the texture was reallocated) and those whose wanted direction is more than
// `thresholdRad` from the drawn one (the renderer passes the angle that shifts a map by half a
// texel), most moved first, at most `budget` of the moved ones (0: no limit); a slot without a
// map (never drawn, invalidated) is always drawn, outside the budget, so no light shades with a
// map that was not drawn for it. A slot left stale keeps shading with its drawn map and matrix (a consistent, slightly
// old shadow); staleFrames() says how long the oldest stale slot has waited.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

namespace ls::render {

class ShadowCache {
 public:
  /// The wanted unit directions of the new list; `slotOf` receives the slot of each (size =
  /// wanted.size()). Slots not wanted stay as they are (their maps can be reused later).
  void assign(std::span<const glm::vec3> wanted, bool byIdentity, std::vector<int>& slotOf);
  /// The slots to redraw at `frame` (most moved first, at most budget; 0: no limit), which are
  /// then taken as drawn for their wanted direction.
  void plan(std::uint64_t frame, double thresholdRad, std::size_t budget, std::vector<int>& redraw);
  /// Every slot must be redrawn (the scene moved, the map size changed, the texture was lost).
  void invalidate();
  /// Slots in use by the last assign().
  std::size_t used() const { return used_; }
  std::size_t slots() const { return slots_.size(); }
  /// The direction slot `s` was last drawn for.
  const glm::vec3& drawn(int s) const { return slots_[static_cast<std::size_t>(s)].drawn; }
  /// Frames the oldest slot still stale after the last plan() has waited (0: none stale).
  std::uint64_t staleFrames() const { return staleFrames_; }
  /// Slots still stale after the last plan() (over the threshold, beyond the budget).
  std::size_t staleSlots() const { return staleSlots_; }
  /// Angle (radians) between slot s's wanted and drawn directions.
  double moved(int s) const;

 private:
  struct Slot {
    glm::vec3 drawn{0.0f, 0.0f, 1.0f};
    glm::vec3 wanted{0.0f, 0.0f, 1.0f};
    bool valid = false;   // a map was drawn for `drawn` and is still in the texture
    bool inUse = false;   // wanted by the current list
    bool stale = false;   // over the threshold at the last plan()
    std::uint64_t staleSince = 0;
  };
  std::vector<Slot> slots_;
  std::size_t used_ = 0;
  std::uint64_t staleFrames_ = 0;
  std::size_t staleSlots_ = 0;
  std::vector<std::pair<float, std::uint32_t>> pairs_;  // scratch (greedy matching)
  std::vector<char> taken_;                             // scratch (greedy matching)
  std::vector<std::pair<double, int>> candidates_;      // scratch (plan)
};

}  // namespace ls::render
