#include "image_frame.h"

#include <cstring>
#include <exception>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ls/io/image_io.h"
#include "ls/io/text_util.h"

namespace ls::capture {

namespace fs = std::filesystem;
using text::firstLine;

/// Float files through ls_io (its errors name the cause), to a RgbFloat frame.
Result<RawFrame> readFloatImageFrame(const fs::path& path) {
  auto image = readImage(path);
  if (!image) return Error{image.error()};
  RawFrame frame;
  frame.width = image->width;
  frame.height = image->height;
  frame.format = PixelFormat::RgbFloat;
  frame.bitDepth = 32;
  frame.data.resize(image->rgb.size() * sizeof(float));
  std::memcpy(frame.data.data(), image->rgb.data(), frame.data.size());
  return frame;
}

/// Integer (and float TIFF) files through imread, codes kept, BGR -> RGB, alpha dropped.
Result<RawFrame> readImageFrame(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return Error{path.string() + ": no such file"};
  cv::Mat raw;
  try {
    raw = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const std::exception& e) {
    return Error{path.string() + ": cannot decode image: " + firstLine(e.what())};
  }
  if (raw.data == nullptr || raw.dims != 2 || raw.cols <= 0 || raw.rows <= 0) {
    return Error{path.string() + ": cannot decode image (unknown format or corrupt data)"};
  }
  const int channels = raw.channels();
  if (channels == 2 || channels > 4) {
    return Error{path.string() + ": " + std::to_string(channels) +
                 "-channel image; need grey, RGB or RGBA"};
  }
  cv::Mat px;
  if (channels == 1) {
    px = raw;
  } else {
    cv::cvtColor(raw, px, channels == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB);
  }
  RawFrame frame;
  frame.width = px.cols;
  frame.height = px.rows;
  const bool mono = px.channels() == 1;
  switch (px.depth()) {
    case CV_8U:
      frame.format = mono ? PixelFormat::Mono8 : PixelFormat::Rgb8;
      frame.bitDepth = 8;
      break;
    case CV_16U:
      frame.format = mono ? PixelFormat::Mono16 : PixelFormat::Rgb16;
      frame.bitDepth = 16;
      break;
    case CV_32F: {
      // Float TIFF: grey is spread to RGB so the frame is RgbFloat like the other HDR files.
      cv::Mat rgb;
      if (mono) {
        cv::cvtColor(px, rgb, cv::COLOR_GRAY2RGB);
      } else {
        rgb = px;
      }
      px = rgb;
      frame.format = PixelFormat::RgbFloat;
      frame.bitDepth = 32;
      break;
    }
    default:
      return Error{path.string() + ": unsupported sample type (need 8/16-bit unsigned or float)"};
  }
  if (!px.isContinuous()) px = px.clone();
  frame.data.resize(px.total() * px.elemSize());
  std::memcpy(frame.data.data(), px.data, frame.data.size());
  return frame;
}

}  // namespace ls::capture
