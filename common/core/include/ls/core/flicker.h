#pragma once
// Temporal error metrics for light streams (issue 3): how much a per-frame estimate jitters
// from frame to frame, and its error against a reference that it may lag by whole frames.
// All values are compared on luminance Y (Rec. 709), like relativeRmse().
#include <cstddef>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

namespace ls {

/// The values of one frame at the plane points (or normals), e.g. shadowEstimate() output.
using FrameValues = std::vector<glm::dvec3>;

/// Flicker F = sqrt(mean over points x and frames t = 1..T-2 of
/// Y(e_t(x) - (e_{t-1}(x) + e_{t+1}(x))/2)^2) / mean over all points and frames of Y(r_t(x)):
/// the RMS of each frame's deviation from the mean of its neighbours (0 for a constant or a
/// linearly changing sequence), relative to the mean reference luminance. Returns the absolute
/// RMS when the mean reference is 0, and 0 when there are fewer than 3 frames. Frames are
/// compared over the points they share (the shortest frame's count).
double flicker(std::span<const FrameValues> estimate, std::span<const FrameValues> reference);

/// Relative RMSE (as relativeRmse) of e_t against r_{t-d}, pooled over all points of every
/// frame t in [d, T) where both exist (T = the shorter sequence for the reference shifted by
/// d): the error of an estimate that lags its reference by d frames, once the lag is removed.
/// 0 when no frame pairs exist.
double delayAlignedError(std::span<const FrameValues> estimate,
                         std::span<const FrameValues> reference, std::size_t delay);

/// The delay d in [0, maxDelay] that minimises delayAlignedError (the smallest on ties).
std::size_t bestDelay(std::span<const FrameValues> estimate,
                      std::span<const FrameValues> reference, std::size_t maxDelay);

}  // namespace ls
