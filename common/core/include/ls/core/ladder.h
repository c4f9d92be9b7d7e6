#pragma once
// The light-count ladder of the whole project, defined once: 8 * 3^k = 8, 24, 72, 216, 648, 1944,
// ... It is a stream's layer boundaries (wire: the first n_k lights of a frame are layers
// 0..k), its cell-weighted levels (level k holds n_k lights), the relaxed Halton pattern's
// blocks (pattern.h) and the render node's budget steps. Both the paper's counts (72, 216) are
// on it.
#include <cstddef>
#include <vector>

namespace ls {

inline constexpr std::size_t kLadderFirst = 8;  ///< n_0
inline constexpr std::size_t kLadderRatio = 3;  ///< n_{k+1} / n_k

/// n_k = 8 * 3^k.
constexpr std::size_t ladderCount(int k) {
  std::size_t n = kLadderFirst;
  for (int i = 0; i < k; ++i) n *= kLadderRatio;
  return n;
}

/// The ladder's counts below n, then n itself: the ends of the layers (or levels) of a frame of
/// n lights. {n} for n <= 8 (one layer); empty for n = 0.
/// The same into `ends` (cleared first; no allocation once its capacity suffices: the frame
/// loop's per-frame path reuses one vector).
inline void ladderEnds(std::size_t n, std::vector<std::size_t>& ends) {
  ends.clear();
  if (n == 0) return;
  for (std::size_t end = kLadderFirst; end < n; end *= kLadderRatio) ends.push_back(end);
  ends.push_back(n);
}
inline std::vector<std::size_t> ladderEnds(std::size_t n) {
  std::vector<std::size_t> ends;
  ladderEnds(n, ends);
  return ends;
}

}  // namespace ls
