#pragma once
// FrameAssembler: collects the layers of the newest frame and hands out its longest complete
// prefix (layers 0..k all present) as n_k lights rescaled by N / n_k.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "ls/core/light_set.h"
#include "ls/wire/frame.h"

namespace ls::wire {

/// The lights a subscriber can use: the first n_k lights of frame `meta.sequence`, rescaled.
struct AssembledFrame {
  FrameMeta meta;
  std::size_t lightCount = 0;  ///< N of the whole frame
  int layers = 0;              ///< k + 1
  float estimatedError = 0;    ///< the frame's layer_error of layer k
  glm::dvec3 totalRgb{0.0};    ///< Sum rgb of the whole frame
  LightSet lights;             ///< == decoded whole list .prefix(n_k)
};

class FrameAssembler {
 public:
  enum class AddResult {
    Accepted,      ///< stored (a newer sequence replaces the frame held so far)
    Duplicate,     ///< this layer of this sequence is already held: dropped
    Stale,         ///< an older sequence than the one held: dropped
    Inconsistent,  ///< same sequence but N, layer count or stream differ from the held layers
  };

  AddResult add(DecodedLayer layer);
  /// The sequence being assembled (nullopt before the first layer).
  /// Forgets the held frame (a restarted server counts sequences from 0 again).
  void reset();
  std::optional<std::uint64_t> sequence() const;
  /// Number of leading layers present (k + 1 for layers 0..k), 0 if layer 0 is missing.
  int completeLayers() const;
  /// True when every layer of the held frame is present.
  bool complete() const;
  /// The longest complete prefix, at most maxLayers layers (0 or negative: all available);
  /// nullopt when layer 0 is missing.
  std::optional<AssembledFrame> frame(int maxLayers = 0) const;

 private:
  std::optional<std::uint64_t> sequence_;
  std::vector<std::optional<DecodedLayer>> layers_;
};

}  // namespace ls::wire
