#include "ls/io/sequence.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <exception>

#include <glob.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "ls/io/text_util.h"

namespace ls {
namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool hasGlobChars(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

// sRGB transfer function, decoded: the table of all 256 code values.
const std::array<float, 256>& srgbToLinear() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) {
      const double c = i / 255.0;
      t[i] = static_cast<float>(c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4));
    }
    return t;
  }();
  return table;
}

}  // namespace

bool isImageFile(const fs::path& path) {
  static const std::array<std::string, 8> kExt{".exr", ".hdr", ".pfm", ".png",
                                               ".tif", ".tiff", ".pic", ".ppm"};
  const std::string ext = lower(path.extension().string());
  return std::find(kExt.begin(), kExt.end(), ext) != kExt.end();
}

bool isVideoSource(const std::string& input) {
  if (input.rfind("/dev/video", 0) == 0) return true;
  static const std::array<std::string, 8> kExt{".mp4", ".avi", ".mkv", ".mov",
                                               ".webm", ".m4v", ".mjpeg", ".mpg"};
  const std::string ext = lower(fs::path(input).extension().string());
  return std::find(kExt.begin(), kExt.end(), ext) != kExt.end();
}

Result<std::vector<fs::path>> expandInputs(const std::vector<std::string>& inputs) {
  std::vector<fs::path> out;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(in, ec)) {
        if (e.is_regular_file(ec) && isImageFile(e.path())) files.push_back(e.path());
      }
      if (ec) return Error{in + ": cannot list folder: " + ec.message()};
      if (files.empty()) return Error{in + ": folder holds no image files"};
      std::sort(files.begin(), files.end());
      out.insert(out.end(), files.begin(), files.end());
    } else if (hasGlobChars(in) && !fs::exists(in, ec)) {
      glob_t g{};
      const int rc = ::glob(in.c_str(), 0, nullptr, &g);
      std::vector<fs::path> files;
      if (rc == 0) {
        for (std::size_t k = 0; k < g.gl_pathc; ++k) files.emplace_back(g.gl_pathv[k]);
      }
      globfree(&g);
      if (files.empty()) return Error{in + ": pattern matches no file"};
      std::sort(files.begin(), files.end());
      out.insert(out.end(), files.begin(), files.end());
    } else {
      if (!fs::exists(in, ec)) return Error{in + ": no such file"};
      out.emplace_back(in);
    }
  }
  return out;
}

struct VideoReader::Impl {
  std::string source;
  cv::VideoCapture capture;
  double fps = 0.0;
  int width = 0;
  int height = 0;
  bool device = false;
};

namespace {

bool isDeviceIndex(const std::string& s) {
  return !s.empty() && s.size() < 4 && s.find_first_not_of("0123456789") == std::string::npos;
}

std::string firstLineOf(const char* what) { return text::firstLine(what); }

}  // namespace

VideoReader::VideoReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VideoReader::VideoReader(VideoReader&&) noexcept = default;
VideoReader& VideoReader::operator=(VideoReader&&) noexcept = default;
VideoReader::~VideoReader() = default;

Result<VideoReader> VideoReader::open(const std::string& source) {
  auto impl = std::make_unique<Impl>();
  impl->source = source;
  const bool index = isDeviceIndex(source);
  impl->device = index || source.starts_with("/dev/");
  try {
    if (!impl->device) {
      std::error_code ec;
      if (!fs::is_regular_file(source, ec)) return Error{source + ": no such file"};
    }
    const bool opened = index ? impl->capture.open(std::stoi(source)) : impl->capture.open(source);
    if (!opened || !impl->capture.isOpened()) {
      return Error{source + (impl->device ? ": cannot open (no such device or busy)"
                                          : ": cannot open video (unsupported codec or not a video)")};
    }
    impl->fps = impl->capture.get(cv::CAP_PROP_FPS);
    if (!std::isfinite(impl->fps) || impl->fps < 0.0 || impl->fps >= 1000.0) impl->fps = 0.0;
    impl->width = static_cast<int>(impl->capture.get(cv::CAP_PROP_FRAME_WIDTH));
    impl->height = static_cast<int>(impl->capture.get(cv::CAP_PROP_FRAME_HEIGHT));
  } catch (const std::exception& e) {
    return Error{source + ": cannot open video: " + firstLineOf(e.what())};
  }
  return VideoReader(std::move(impl));
}

Result<std::optional<VideoCodes>> VideoReader::nextCodes() {
  cv::Mat frame;
  try {
    if (!impl_->capture.read(frame) || frame.empty()) return std::optional<VideoCodes>{};
  } catch (const std::exception& e) {
    return Error{impl_->source + ": video read failed: " + firstLineOf(e.what())};
  }
  const int channels = frame.channels();
  cv::Mat px;
  try {
    switch (channels) {
      case 1: px = frame; break;
      case 3: cv::cvtColor(frame, px, cv::COLOR_BGR2RGB); break;
      case 4: cv::cvtColor(frame, px, cv::COLOR_BGRA2RGB); break;
      default:
        return Error{impl_->source + ": video frames have " + std::to_string(channels) + " channels"};
    }
  } catch (const std::exception& e) {
    return Error{impl_->source + ": cannot convert a frame: " + firstLineOf(e.what())};
  }
  if (px.depth() != CV_8U && px.depth() != CV_16U) {
    return Error{impl_->source + ": video frames are neither 8- nor 16-bit"};
  }
  if (!px.isContinuous()) px = px.clone();
  VideoCodes codes;
  codes.width = px.cols;
  codes.height = px.rows;
  codes.channels = px.channels();
  codes.bytesPerSample = px.depth() == CV_8U ? 1 : 2;
  codes.data.resize(px.total() * px.elemSize());
  std::memcpy(codes.data.data(), px.data, codes.data.size());
  return std::optional<VideoCodes>(std::move(codes));
}

Result<std::optional<Image>> VideoReader::next() {
  Result<std::optional<VideoCodes>> read = nextCodes();
  if (!read) return Error{read.error()};
  if (!read.value()) return std::optional<Image>{};
  const VideoCodes& c = *read.value();
  Image img;
  img.width = c.width;
  img.height = c.height;
  img.rgb.resize(3 * static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height));
  const auto& lut = srgbToLinear();
  const std::size_t pixels = static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height);
  for (std::size_t p = 0; p < pixels; ++p) {
    for (std::size_t ch = 0; ch < 3; ++ch) {
      // Grey frames repeat their one channel.
      const std::size_t i = c.channels == 1 ? p : 3 * p + ch;
      if (c.bytesPerSample == 1) {
        img.rgb[3 * p + ch] = lut[c.data[i]];
      } else {
        std::uint16_t v;
        std::memcpy(&v, c.data.data() + 2 * i, 2);
        img.rgb[3 * p + ch] = static_cast<float>(v / 65535.0);
      }
    }
  }
  return std::optional<Image>(std::move(img));
}

bool VideoReader::rewind() {
  try {
    return !impl_->device && impl_->capture.set(cv::CAP_PROP_POS_FRAMES, 0.0);
  } catch (const std::exception&) {
    return false;
  }
}

double VideoReader::fps() const { return impl_->fps; }
int VideoReader::width() const { return impl_->width; }
int VideoReader::height() const { return impl_->height; }
bool VideoReader::isDevice() const { return impl_->device; }
const std::string& VideoReader::source() const { return impl_->source; }

}  // namespace ls
