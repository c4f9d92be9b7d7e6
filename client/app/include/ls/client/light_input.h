#pragma once
// Light lists for the client that do not come from a stream: --lights-json FILE, read once at
// start-up (never in the frame loop), and the check every light list passes before it reaches
// the renderer.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "ls/core/light_set.h"
#include "ls/core/result.h"

namespace ls::client {

/// One light list of a sequence, with its frame index (0 for a one-frame file).
struct OfflineFrame {
  std::uint64_t index = 0;
  LightSet lights;
  /// Each light's angular extent in radians (the lists' optional per-light "extent"), or
  /// empty when the file gives none.
  std::vector<float> extents;
};

/// Reads {"lights": [...]} (one frame) or {"frames": [...]} (a sequence) through ls_lightjson's
/// readers, which validate every value, with each light's optional "extent" (radians) into
/// OfflineFrame::extents. Errors: one line starting with the path. A sequence without frames
/// is an error.
Result<std::vector<OfflineFrame>> loadLightsJson(const std::filesystem::path& path);

/// True when every direction and rgb value is finite and every rgb >= 0: the renderer is
/// only ever given such lists (a refused list keeps the previous one on screen).
bool renderable(const LightSet& lights);

/// The first n lights of a list, rescaled by N / n (the progressive prefix), n clamped to N.
/// n == N returns the list unchanged (bit for bit).
LightSet prefixOf(const LightSet& lights, std::size_t n);

}  // namespace ls::client
