// video:PATH|DEVICE — cv::VideoCapture (video files, V4L2 devices by path /dev/videoN or by
// index N). Frames keep their codes: 8-bit -> Rgb8 (BGR -> RGB), 16-bit -> Rgb16/Mono16.
// Consumer video is sRGB-encoded, so the response to use with it is the sRGB decode (codes
// -> linear), not the identity: radiance = srgbToLinear(code / 255) up to one scale factor.
// Files end (std::nullopt) or start again with options.loop, and are paced at the container's
// frame rate (options.fps when it declares none) when options.pace is set; devices are paced by
// the device. A device that stops delivering gives errors, and is fatal after kMaxFailures in
// a row. Exposure is not reported (exposure_us 0: the pipeline does not rescale): a video
// file carries none, and OpenCV's CAP_PROP_EXPOSURE of a V4L2 device is in driver-specific
// units.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "sources.h"
#include "ls/io/text_util.h"

namespace ls::capture {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kMaxFailures = 10;

using text::firstLine;
using text::num;

bool isDeviceIndex(const std::string& s) {
  return !s.empty() && s.size() < 4 &&
         s.find_first_not_of("0123456789") == std::string::npos;
}

class VideoSource final : public FrameSource {
 public:
  VideoSource(std::string target, cv::VideoCapture capture, bool device,
              const SourceOptions& options)
      : target_(std::move(target)), capture_(std::move(capture)), device_(device),
        options_(options) {
    const double declared = capture_.get(cv::CAP_PROP_FPS);
    fps_ = declared > 0.0 && declared < 1000.0 ? declared : 0.0;
    width_ = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH));
    height_ = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT));
  }

  Result<std::optional<RawFrame>> next() override {
    if (fatal_) return Error{"video:" + target_ + ": stream is closed after repeated failures"};
    cv::Mat bgr;
    bool got = false;
    try {
      got = capture_.read(bgr);
      if (!got && !device_ && options_.loop && delivered_ > 0) {
        // End of file: start again from the first frame.
        capture_.set(cv::CAP_PROP_POS_FRAMES, 0.0);
        got = capture_.read(bgr);
      }
    } catch (const std::exception& e) {
      return fail("cannot read frame: " + firstLine(e.what()));
    }
    if (!got || bgr.empty()) {
      if (!device_) return std::optional<RawFrame>{};
      return fail("device gave no frame");
    }
    waitForFrameTime();
    auto frame = toFrame(bgr);
    if (!frame) return fail(frame.error());
    failuresInRow_ = 0;
    frame->sequence = sequence_++;
    frame->capture_time_ns = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
            .count());
    ++delivered_;
    ++stats_.completed;
    ++stats_.delivered;
    return std::optional<RawFrame>{std::move(frame).value()};
  }

  bool fatal() const override { return fatal_; }
  std::string describe() const override {
    return "video:" + target_ + " (" + (device_ ? "device" : "file") + ", " +
           std::to_string(width_) + "x" + std::to_string(height_) +
           (fps_ > 0.0 ? ", " + num(fps_) + " Hz" : "") + ", sRGB codes)";
  }
  SourceStats stats() const override { return stats_; }
  double fps() const override { return fps_; }

 private:
  Result<std::optional<RawFrame>> fail(const std::string& why) {
    ++stats_.failures;
    if (++failuresInRow_ >= kMaxFailures) fatal_ = true;
    return Error{"video:" + target_ + ": frame " + std::to_string(sequence_++) + ": " + why +
                 (fatal_ ? " (" + std::to_string(kMaxFailures) + " failures in a row: giving up)"
                         : "")};
  }

  static Result<RawFrame> toFrame(const cv::Mat& in) {
    cv::Mat px;
    switch (in.channels()) {
      case 1: px = in; break;
      case 3: cv::cvtColor(in, px, cv::COLOR_BGR2RGB); break;
      case 4: cv::cvtColor(in, px, cv::COLOR_BGRA2RGB); break;
      default: return Error{std::to_string(in.channels()) + "-channel frame"};
    }
    RawFrame frame;
    frame.width = px.cols;
    frame.height = px.rows;
    const bool mono = px.channels() == 1;
    if (px.depth() == CV_8U) {
      frame.format = mono ? PixelFormat::Mono8 : PixelFormat::Rgb8;
      frame.bitDepth = 8;
    } else if (px.depth() == CV_16U) {
      frame.format = mono ? PixelFormat::Mono16 : PixelFormat::Rgb16;
      frame.bitDepth = 16;
    } else {
      return Error{"unsupported sample type of the decoded frame"};
    }
    if (!px.isContinuous()) px = px.clone();
    frame.data.resize(px.total() * px.elemSize());
    std::memcpy(frame.data.data(), px.data, frame.data.size());
    return frame;
  }

  void waitForFrameTime() {
    if (device_ || !options_.pace) return;
    const double rate = fps_ > 0.0 ? fps_ : options_.fps;
    if (!(rate > 0.0)) return;
    const auto now = Clock::now();
    if (paced_ == 0) start_ = now;
    const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(static_cast<double>(paced_) / rate));
    ++paced_;
    if (due > now) std::this_thread::sleep_until(due);
  }

  std::string target_;
  cv::VideoCapture capture_;
  bool device_ = false;
  SourceOptions options_;
  double fps_ = 0.0;
  int width_ = 0;
  int height_ = 0;
  std::uint64_t sequence_ = 0;
  std::uint64_t delivered_ = 0;
  std::uint64_t paced_ = 0;
  int failuresInRow_ = 0;
  bool fatal_ = false;
  Clock::time_point start_{};
  SourceStats stats_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> makeVideoSource(const std::string& pathOrDevice,
                                                     const SourceOptions& options) {
  const bool index = isDeviceIndex(pathOrDevice);
  const bool device = index || pathOrDevice.rfind("/dev/", 0) == 0;
  std::error_code ec;
  if (!device && !std::filesystem::is_regular_file(pathOrDevice, ec)) {
    return Error{"video:" + pathOrDevice + ": no such file"};
  }
  cv::VideoCapture capture;
  try {
    if (index) {
      capture.open(std::stoi(pathOrDevice));
    } else {
      capture.open(pathOrDevice);
    }
  } catch (const std::exception& e) {
    return Error{"video:" + pathOrDevice + ": cannot open: " + firstLine(e.what())};
  }
  if (!capture.isOpened()) {
    return Error{"video:" + pathOrDevice + ": cannot open (" +
                 (device ? "no such device or busy" : "missing file or unsupported codec") + ")"};
  }
  return std::unique_ptr<FrameSource>(
      std::make_unique<VideoSource>(pathOrDevice, std::move(capture), device, options));
}

}  // namespace ls::capture
