#include "ls/io/sequence.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

#include <glob.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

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
};

VideoReader::VideoReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VideoReader::VideoReader(VideoReader&&) noexcept = default;
VideoReader& VideoReader::operator=(VideoReader&&) noexcept = default;
VideoReader::~VideoReader() = default;

Result<VideoReader> VideoReader::open(const std::string& source) {
  auto impl = std::make_unique<Impl>();
  impl->source = source;
  try {
    if (!source.starts_with("/dev/video")) {
      std::error_code ec;
      if (!fs::exists(source, ec)) return Error{source + ": no such file"};
    }
    if (!impl->capture.open(source) || !impl->capture.isOpened()) {
      return Error{source + ": cannot open video (unsupported codec or not a video)"};
    }
    impl->fps = impl->capture.get(cv::CAP_PROP_FPS);
    if (!std::isfinite(impl->fps) || impl->fps < 0.0) impl->fps = 0.0;
  } catch (const cv::Exception& e) {
    return Error{source + ": cannot open video: " + e.what()};
  }
  return VideoReader(std::move(impl));
}

Result<std::optional<Image>> VideoReader::next() {
  cv::Mat frame;
  try {
    if (!impl_->capture.read(frame) || frame.empty()) return std::optional<Image>{};
  } catch (const cv::Exception& e) {
    return Error{impl_->source + ": video read failed: " + e.what()};
  }
  const int channels = frame.channels();
  if (channels != 1 && channels != 3 && channels != 4) {
    return Error{impl_->source + ": video frames have " + std::to_string(channels) + " channels"};
  }
  Image img;
  img.width = frame.cols;
  img.height = frame.rows;
  img.rgb.resize(3 * static_cast<std::size_t>(img.width) * img.height);
  const bool is8 = frame.depth() == CV_8U;
  const bool is16 = frame.depth() == CV_16U;
  if (!is8 && !is16) return Error{impl_->source + ": video frames are neither 8- nor 16-bit"};
  const auto& lut = srgbToLinear();
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      float* out = img.pixel(x, y);
      for (int c = 0; c < 3; ++c) {
        // OpenCV stores BGR(A); grey frames repeat their one channel.
        const int src = channels == 1 ? 0 : 2 - c;
        if (is8) {
          out[c] = lut[frame.ptr<std::uint8_t>(y)[x * channels + src]];
        } else {
          out[c] = static_cast<float>(frame.ptr<std::uint16_t>(y)[x * channels + src] / 65535.0);
        }
      }
    }
  }
  return std::optional<Image>(std::move(img));
}

double VideoReader::fps() const { return impl_->fps; }
const std::string& VideoReader::source() const { return impl_->source; }

}  // namespace ls
