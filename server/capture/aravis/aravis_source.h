#pragma once
// Hooks of the Aravis source that need no Aravis header: feeding one's own pixels to Aravis's
// in-library fake camera ("aravis:Fake_1"), and changing the exposure mid-stream.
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

/// The same with the exposure (microseconds) the fake camera takes this frame with: a fill that
/// renders a scene can scale it by the exposure, as a real sensor does.
using FakeExposedFill = std::function<void(std::span<std::uint8_t> pixels, int width, int height,
                                           PixelFormat format, std::uint64_t frameIndex,
                                           double exposureUs)>;

/// Installs fill as the fill pattern of the in-library fake camera behind source (made by
/// makeAravisSource("Fake_1", ...)); kept across reconnects. An error when source is not an
/// Aravis source on the in-library fake camera.
Status setAravisFakeFill(FrameSource& source, FakeFrameFill fill);
Status setAravisFakeExposedFill(FrameSource& source, FakeExposedFill fill);

/// Sets an Aravis source's exposure time now (auto exposure off), mid-stream; later frames
/// report it in RawFrame::exposure_us (see aravis_source.cpp for how exactly per frame).
Status setAravisExposure(FrameSource& source, double exposureUs);

}  // namespace ls::capture
