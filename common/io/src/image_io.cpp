#include "ls/io/image_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ls/core/mapping.h"
#include "ls/io/text_util.h"

namespace ls {
namespace {

Error pathError(const std::filesystem::path& path, const std::string& what) {
  return Error{path.string() + ": " + what};
}

using text::firstLine;  // an exception message's first line (OpenCV's run over several)

/// Channels a PNG file stores, from its IHDR colour type (0 grey, 2 RGB, 3 palette, 4 grey +
/// alpha, 6 RGBA); 0 if the file is not a PNG. OpenCV expands grey + alpha to BGRA on reading,
/// which would hide a 2-channel file.
int pngChannels(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::array<unsigned char, 26> head{};
  if (!f.read(reinterpret_cast<char*>(head.data()), head.size())) return 0;
  constexpr std::array<unsigned char, 8> kSignature = {0x89, 'P',  'N', 'G',
                                                      '\r', '\n', 0x1A, '\n'};
  if (!std::equal(kSignature.begin(), kSignature.end(), head.begin())) return 0;
  if (std::memcmp(head.data() + 12, "IHDR", 4) != 0) return 0;
  switch (head[25]) {
    case 0: return 1;
    case 4: return 2;
    case 6: return 4;
    default: return 3;
  }
}

/// True if the file starts with the OpenEXR magic number 76 2f 31 01.
bool hasExrMagic(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::array<unsigned char, 4> head{};
  if (!f.read(reinterpret_cast<char*>(head.data()), head.size())) return false;
  return head == std::array<unsigned char, 4>{0x76, 0x2f, 0x31, 0x01};
}

}  // namespace

namespace {

// readImage, telling the bits per sample of the file's integer data (0: float data).
Result<Image> readImageBits(const std::filesystem::path& path, int& integerBits) {
  integerBits = 0;
  // Check the file first: imread says nothing about why it returned an empty matrix.
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) return pathError(path, "no such file");
  if (!std::filesystem::is_regular_file(status)) return pathError(path, "not a regular file");

  cv::Mat raw;
  try {
    raw = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    // imread asserts on the header's size before decoding: say so in words.
    if (e.err.find("size.width > 0") != std::string::npos ||
        e.err.find("size.height > 0") != std::string::npos) {
      return pathError(path, "zero-size image");
    }
    return pathError(path, "cannot decode image: " + firstLine(e.what()));
  } catch (const std::exception& e) {
    return pathError(path, "cannot decode image: " + firstLine(e.what()));
  }
  if (raw.data == nullptr) {
    // Some OpenCV builds ship the EXR codec switched off; say so rather than "corrupt".
    if (hasExrMagic(path)) {
      return pathError(path,
                       "cannot decode OpenEXR data (corrupt, or OpenCV's EXR codec is disabled: "
                       "try OPENCV_IO_ENABLE_OPENEXR=1)");
    }
    return pathError(path, "cannot decode image (unknown format or corrupt data)");
  }
  if (raw.cols <= 0 || raw.rows <= 0 || raw.dims != 2) return pathError(path, "zero-size image");
  const int channels = raw.channels();
  const int stored = pngChannels(path);
  if (channels < 3 || channels > 4 || stored == 1 || stored == 2) {
    const int n = stored == 1 || stored == 2 ? stored : channels;
    return pathError(path, std::to_string(n) + "-channel image; need RGB or RGBA");
  }

  // Sample type -> float: integers to [0, 1] by their full range, floats kept.
  double scale = 1.0;
  switch (raw.depth()) {
    case CV_8U: scale = 1.0 / 255.0; integerBits = 8; break;
    case CV_16U: scale = 1.0 / 65535.0; integerBits = 16; break;
    case CV_16F:
    case CV_32F:
    case CV_64F: break;
    default: return pathError(path, "unsupported sample type (signed integer)");
  }

  cv::Mat rgb;
  try {
    cv::Mat f;
    raw.convertTo(f, CV_MAKETYPE(CV_32F, channels), scale);
    // OpenCV orders channels BGR(A): swap to RGB and drop alpha.
    cv::cvtColor(f, rgb, channels == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB);
  } catch (const cv::Exception& e) {
    return pathError(path, "cannot convert image: " + firstLine(e.what()));
  }

  Image out;
  out.width = rgb.cols;
  out.height = rgb.rows;
  out.rgb.resize(3 * static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height));
  const std::size_t rowBytes = 3 * sizeof(float) * static_cast<std::size_t>(out.width);
  for (int y = 0; y < out.height; ++y) std::memcpy(out.pixel(0, y), rgb.ptr<float>(y), rowBytes);
  return out;
}

}  // namespace

Result<Image> readImage(const std::filesystem::path& path) {
  int bits = 0;
  return readImageBits(path, bits);
}

Status writeImage(const std::filesystem::path& path, const Image& image) {
  if (image.empty()) return pathError(path, "cannot write an empty image");
  if (image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * image.height) {
    return pathError(path, "image has " + std::to_string(image.rgb.size()) + " values for " +
                               std::to_string(image.width) + "x" + std::to_string(image.height));
  }
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::vector<int> params;
  if (ext == ".exr") {
    params = {cv::IMWRITE_EXR_TYPE, cv::IMWRITE_EXR_TYPE_FLOAT};
  } else if (ext != ".hdr" && ext != ".pfm") {
    return pathError(path, "float images are written as .exr, .hdr or .pfm, not '" + ext + "'");
  }

  // The Mat borrows the pixels (const_cast only because cv::Mat has no const view; it is
  // only read).
  const cv::Mat rgb(image.height, image.width, CV_32FC3, const_cast<float*>(image.rgb.data()));
  try {
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imwrite(path.string(), bgr, params)) return pathError(path, "cannot write image");
  } catch (const cv::Exception& e) {
    return pathError(path, "cannot write image: " + firstLine(e.what()));
  }
  return {};
}

SanitizeReport sanitizeEnvironmentImage(Image& image, int polarWidth, int polarHeight) {
  std::vector<double> rowSolidAngle(static_cast<std::size_t>(std::max(0, image.height)));
  const bool polar = image.width == polarWidth && image.height == polarHeight;
  for (int y = 0; y < image.height; ++y) {
    rowSolidAngle[y] = polar ? polarCellSolidAngle(y, image.width, image.height)
                             : std::cos(kPi * y / image.height) -
                                   std::cos(kPi * (y + 1) / image.height);
  }
  return sanitizeConservingEnergy(image, rowSolidAngle);
}

Result<LoadedMap> loadEnvironmentMap(const std::filesystem::path& path, int polarWidth,
                                     int polarHeight) {
  if (polarWidth < 1 || polarHeight < 1) {
    return pathError(path, "polar map size " + std::to_string(polarWidth) + "x" +
                               std::to_string(polarHeight) + " is not positive");
  }
  int bits = 0;
  Result<Image> image = readImageBits(path, bits);
  if (!image) return image.status();
  // 8 bits per sample cannot hold radiance (a picture, tone-mapped and clipped to 255 levels):
  // refused rather than read as a dim, flat sky.
  if (bits == 8) {
    return makeError(ErrorCode::kUnsupported,
                     path.string() + ": 8-bit image, not radiance: give an HDR map (.exr, .hdr, "
                                     ".pfm, or 16-bit linear data)");
  }

  LoadedMap out;
  out.sourceWidth = image->width;
  out.sourceHeight = image->height;
  // Sanitise before anything integrates the values.
  out.sanitized = sanitizeEnvironmentImage(image.value(), polarWidth, polarHeight);
  out.wasPolar = image->width == polarWidth && image->height == polarHeight;
  out.map = out.wasPolar ? polarFromImage(image.value())
                         : polarFromEquirect(image.value(), polarWidth, polarHeight);
  return out;
}

}  // namespace ls
