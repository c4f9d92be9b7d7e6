// libFuzzer target: every decoder of untrusted bytes (LightFrame layers, StreamInfo, Heartbeat,
// EnvironmentImage),
// then the assembler. A crash, a sanitizer report or a broken invariant is a finding.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "decode_invariants.h"
#include "ls/wire/assembler.h"
#include "ls/wire/environment.h"
#include "ls/wire/frame.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ls::wire::FrameAssembler assembler;
  const std::span<const std::uint8_t> bytes(data, size);
  auto layer = ls::wire::decodeLayer(bytes);
  if (layer.ok()) {
    const std::string problem = ls::wire::decodedLayerProblem(layer.value());
    if (!problem.empty()) {
      std::fprintf(stderr, "accepted a bad layer: %s\n", problem.c_str());
      std::abort();
    }
    if (assembler.add(std::move(layer).value()) == ls::wire::FrameAssembler::AddResult::Stale)
      assembler.reset();
    if (auto f = assembler.frame())
      for (const glm::vec3& c : f->lights.rgb)
        if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z)) std::abort();
  } else if (layer.error().empty()) {
    std::abort();  // every rejection says why
  }
  (void)ls::wire::decodeStreamInfo(bytes);
  (void)ls::wire::decodeHeartbeat(bytes);
  // An accepted environment image is exactly its size and holds only valid radiance.
  if (auto env = ls::wire::decodeEnvironment(bytes); env.ok()) {
    const ls::wire::EnvironmentImageData& e = env.value();
    if (e.rgb.size() != 3 * static_cast<std::size_t>(e.width) * static_cast<std::size_t>(e.height))
      std::abort();
    for (const float v : e.rgb)
      if (!(v >= 0.0f) || !std::isfinite(v)) std::abort();
  } else if (env.error().empty()) {
    std::abort();
  }
  return 0;
}
