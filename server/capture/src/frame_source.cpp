#include "ls/capture/frame_source.h"

#include <string>

namespace ls::capture {

const char* pixelFormatName(PixelFormat f) {
  switch (f) {
    case PixelFormat::Mono8: return "Mono8";
    case PixelFormat::Mono16: return "Mono16";
    case PixelFormat::Rgb8: return "RGB8";
    case PixelFormat::Rgb16: return "RGB16";
    case PixelFormat::BayerRG8: return "BayerRG8";
    case PixelFormat::BayerGR8: return "BayerGR8";
    case PixelFormat::BayerGB8: return "BayerGB8";
    case PixelFormat::BayerBG8: return "BayerBG8";
    case PixelFormat::BayerRG16: return "BayerRG16";
    case PixelFormat::BayerGR16: return "BayerGR16";
    case PixelFormat::BayerGB16: return "BayerGB16";
    case PixelFormat::BayerBG16: return "BayerBG16";
    case PixelFormat::RgbFloat: return "RGBFloat";
  }
  return "unknown";
}

int channelCount(PixelFormat f) {
  switch (f) {
    case PixelFormat::Rgb8:
    case PixelFormat::Rgb16:
    case PixelFormat::RgbFloat:
      return 3;
    default:
      return 1;
  }
}

int bytesPerPixel(PixelFormat f) {
  switch (f) {
    case PixelFormat::Mono8:
    case PixelFormat::BayerRG8:
    case PixelFormat::BayerGR8:
    case PixelFormat::BayerGB8:
    case PixelFormat::BayerBG8:
      return 1;
    case PixelFormat::Mono16:
    case PixelFormat::BayerRG16:
    case PixelFormat::BayerGR16:
    case PixelFormat::BayerGB16:
    case PixelFormat::BayerBG16:
      return 2;
    case PixelFormat::Rgb8: return 3;
    case PixelFormat::Rgb16: return 6;
    case PixelFormat::RgbFloat: return 12;
  }
  return 0;
}

Result<Delivery> FrameSource::nextInto(RawFrame& out) {
  Result<std::optional<RawFrame>> r = next();
  if (!r) return Error{r.error()};
  if (!r.value()) return Delivery::Ended;
  out = std::move(*r.value());
  return Delivery::Frame;
}

Status RawFrame::validate() const {
  if (width <= 0 || height <= 0) {
    return Error{"frame " + std::to_string(sequence) + ": empty (" + std::to_string(width) + "x" +
                 std::to_string(height) + ")"};
  }
  const std::size_t expected = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
                               static_cast<std::size_t>(bytesPerPixel(format));
  if (data.size() != expected) {
    return Error{"frame " + std::to_string(sequence) + ": " + std::to_string(data.size()) +
                 " bytes, a " + std::to_string(width) + "x" + std::to_string(height) + " " +
                 pixelFormatName(format) + " frame needs " + std::to_string(expected)};
  }
  const int bitsPerChannel = 8 * bytesPerPixel(format) / channelCount(format);
  if (format != PixelFormat::RgbFloat && (bitDepth < 1 || bitDepth > bitsPerChannel)) {
    return Error{"frame " + std::to_string(sequence) + ": bit depth " + std::to_string(bitDepth) +
                 " does not fit " + pixelFormatName(format)};
  }
  return {};
}

}  // namespace ls::capture
