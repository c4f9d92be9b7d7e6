#include "ls/wire/assembler.h"

#include <algorithm>

namespace ls::wire {

FrameAssembler::AddResult FrameAssembler::add(DecodedLayer layer) {
  // A light level is a complete list of its own, never part of a layered frame
  if (layer.isLevel) return AddResult::Inconsistent;
  const std::uint64_t seq = layer.meta.sequence;
  const auto k = static_cast<std::size_t>(layer.layer);
  if (!sequence_ || seq > *sequence_) {
    // A newer frame: drop whatever was held of the older one
    sequence_ = seq;
    layers_.assign(static_cast<std::size_t>(layer.layerCount), std::nullopt);
    layers_[k] = std::move(layer);
    return AddResult::Accepted;
  }
  if (seq < *sequence_) return AddResult::Stale;
  const auto held = std::find_if(layers_.begin(), layers_.end(),
                                 [](const auto& l) { return l.has_value(); });
  if (static_cast<std::size_t>(layer.layerCount) != layers_.size() ||
      (held != layers_.end() && ((*held)->lightCount != layer.lightCount ||
                                 (*held)->meta.streamId != layer.meta.streamId)))
    return AddResult::Inconsistent;
  if (layers_[k]) return AddResult::Duplicate;
  layers_[k] = std::move(layer);
  return AddResult::Accepted;
}

void FrameAssembler::reset() {
  sequence_.reset();
  layers_.clear();
}

std::optional<std::uint64_t> FrameAssembler::sequence() const { return sequence_; }

int FrameAssembler::completeLayers() const {
  int k = 0;
  while (static_cast<std::size_t>(k) < layers_.size() && layers_[static_cast<std::size_t>(k)]) ++k;
  return k;
}

bool FrameAssembler::complete() const {
  return !layers_.empty() && static_cast<std::size_t>(completeLayers()) == layers_.size();
}

std::optional<AssembledFrame> FrameAssembler::frame(int maxLayers) const {
  int k = completeLayers();
  if (maxLayers > 0) k = std::min(k, maxLayers);
  if (k == 0) return std::nullopt;
  const DecodedLayer& head = *layers_[0];
  AssembledFrame out;
  out.meta = head.meta;
  out.lightCount = head.lightCount;
  out.layers = k;
  out.totalRgb = head.totalRgb;
  out.estimatedError = head.layerError[static_cast<std::size_t>(k - 1)];
  for (int l = 0; l < k; ++l) {
    const LightSet& part = layers_[static_cast<std::size_t>(l)]->lights;
    out.lights.direction.insert(out.lights.direction.end(), part.direction.begin(),
                                part.direction.end());
    out.lights.rgb.insert(out.lights.rgb.end(), part.rgb.begin(), part.rgb.end());
  }
  // Rescale by N / n_k exactly as LightSet::prefix does
  const std::size_t nk = out.lights.size();
  if (nk > 0) {
    const float scale =
        static_cast<float>(static_cast<double>(out.lightCount) / static_cast<double>(nk));
    for (glm::vec3& c : out.lights.rgb) c *= scale;
  }
  return out;
}

}  // namespace ls::wire
