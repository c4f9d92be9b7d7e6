// remez.h with liquid-dsp's firdespm: the only translation unit of ls_core that includes liquid.
#include "remez.h"

#include <array>

#include <liquid/liquid.h>

namespace ls::detail {

bool remezLowpass(std::span<float> taps, float passEdge, float stopEdge, float stopWeight) {
  if (taps.empty()) return false;
  std::array<float, 4> bands = {0.0f, passEdge, stopEdge, 0.5f};
  std::array<float, 2> desired = {1.0f, 0.0f};
  std::array<float, 2> weights = {1.0f, stopWeight};
  std::array<liquid_firdespm_wtype, 2> wtype = {LIQUID_FIRDESPM_FLATWEIGHT,
                                                LIQUID_FIRDESPM_FLATWEIGHT};
  const int rc = firdespm_run(static_cast<unsigned int>(taps.size()), 2, bands.data(),
                              desired.data(), weights.data(), wtype.data(),
                              LIQUID_FIRDESPM_BANDPASS, taps.data());
  return rc == LIQUID_OK;
}

}  // namespace ls::detail
