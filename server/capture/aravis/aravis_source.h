#pragma once
// Test hooks of the Aravis source that need no Aravis header: feeding one's own pixels to
// Aravis's in-library fake camera ("aravis:Fake_1").
#include <cstdint>
#include <functional>
#include <span>

#include "ls/capture/frame_source.h"

namespace ls::capture {

/// Writes one frame's pixels (width * height * bytesPerPixel(format) bytes, row-major) into the
/// fake camera's buffer. frameIndex counts the frames the fake camera made since the hook was
/// installed. Runs on Aravis's stream thread.
using FakeFrameFill = std::function<void(std::span<std::uint8_t> pixels, int width, int height,
                                         PixelFormat format, std::uint64_t frameIndex)>;

/// Installs fill as the fill pattern of the in-library fake camera behind source (made by
/// makeAravisSource("Fake_1", ...)); kept across reconnects. An error when source is not an
/// Aravis source on the in-library fake camera.
Status setAravisFakeFill(FrameSource& source, FakeFrameFill fill);

}  // namespace ls::capture
