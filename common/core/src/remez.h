#pragma once
// The one place the filter designer meets its numerical library: a Parks-McClellan (Remez
// exchange) low-pass run. Internal to ls_core (not under include/): fir_design.cpp holds the
// design logic, remez_liquid.cpp the liquid-dsp call, so no other file of ls_core includes
// liquid and liquid stays a private link dependency of ls_core.
#include <span>

namespace ls::detail {

/// Equiripple low-pass of taps.size() taps: pass band [0, passEdge] with desired gain 1 and
/// weight 1, stop band [stopEdge, 0.5] with desired gain 0 and weight stopWeight (edges in
/// cycles per sample, 0 < passEdge < stopEdge < 0.5). Writes the taps; false if the design
/// failed (the taps are then unspecified).
bool remezLowpass(std::span<float> taps, float passEdge, float stopEdge, float stopWeight);

}  // namespace ls::detail
