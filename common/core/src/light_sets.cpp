#include "ls/core/light_sets.h"

#include <algorithm>

namespace ls {

LightSetsLH makeLightSets(const LightSet& full, std::size_t countL, std::size_t countH) {
  // H is a prefix of L: n_H <= n_L <= N; each prefix rescaled by N/n.
  const std::size_t nL = std::min(countL, full.size());
  const std::size_t nH = std::min(countH, nL);
  return {full.prefix(nL), full.prefix(nH)};
}

}  // namespace ls
