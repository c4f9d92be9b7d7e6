// video:PATH|DEVICE — ls::VideoReader (ls_io's one wrapper of cv::VideoCapture: video files,
// V4L2 devices by path /dev/videoN or by index N). Frames keep their codes: 8-bit -> Rgb8 (BGR -> RGB), 16-bit -> Rgb16/Mono16.
// Consumer video is sRGB-encoded, so the response to use with it is the sRGB decode (codes
// -> linear), not the identity: radiance = srgbToLinear(code / 255) up to one scale factor.
// Files end (std::nullopt) or start again with options.loop, and are paced at the container's
// frame rate (options.fps when it declares none) when options.pace is set; devices are paced by
// the device. A device that stops delivering gives errors, and is fatal after kMaxFailures in
// a row. Exposure is not reported (exposure_us 0: the pipeline does not rescale): a video
// file carries none, and OpenCV's CAP_PROP_EXPOSURE of a V4L2 device is in driver-specific
// units.
#include <chrono>
#include <cstring>
#include <filesystem>
#include <thread>

#include "ls/io/sequence.h"
#include "ls/io/text_util.h"
#include "sources.h"

namespace ls::capture {

namespace {

using Clock = std::chrono::steady_clock;
using text::num;

constexpr int kMaxFailures = 10;

class VideoSource final : public FrameSource {
 public:
  VideoSource(std::string target, VideoReader reader, const SourceOptions& options)
      : target_(std::move(target)), reader_(std::move(reader)), device_(reader_.isDevice()),
        options_(options), fps_(reader_.fps()) {}

  Result<std::optional<RawFrame>> next() override {
    if (fatal_) return Error{"video:" + target_ + ": stream is closed after repeated failures"};
    Result<std::optional<VideoCodes>> read = reader_.nextCodes();
    if (read && !read.value() && !device_ && options_.loop && delivered_ > 0 && reader_.rewind()) {
      read = reader_.nextCodes();  // end of file: start again from the first frame
    }
    if (!read) return fail(read.error());
    if (!read.value()) {
      if (!device_) return std::optional<RawFrame>{};
      return fail("device gave no frame");
    }
    waitForFrameTime();
    RawFrame frame = toFrame(std::move(*read.value()));
    failuresInRow_ = 0;
    frame.sequence = sequence_++;
    frame.capture_time_ns = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
            .count());
    ++delivered_;
    ++stats_.completed;
    ++stats_.delivered;
    return std::optional<RawFrame>{std::move(frame)};
  }

  bool fatal() const override { return fatal_; }
  std::string describe() const override {
    return "video:" + target_ + " (" + (device_ ? "device" : "file") + ", " +
           std::to_string(reader_.width()) + "x" + std::to_string(reader_.height()) +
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

  // Codes as the reader decoded them (grey or RGB, 8 or 16 bits); exposure unknown.
  static RawFrame toFrame(VideoCodes codes) {
    RawFrame frame;
    frame.width = codes.width;
    frame.height = codes.height;
    const bool mono = codes.channels == 1;
    if (codes.bytesPerSample == 1) {
      frame.format = mono ? PixelFormat::Mono8 : PixelFormat::Rgb8;
      frame.bitDepth = 8;
    } else {
      frame.format = mono ? PixelFormat::Mono16 : PixelFormat::Rgb16;
      frame.bitDepth = 16;
    }
    frame.data = std::move(codes.data);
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
  VideoReader reader_;
  bool device_ = false;
  SourceOptions options_;
  double fps_ = 0.0;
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
  Result<VideoReader> reader = VideoReader::open(pathOrDevice);
  if (!reader) return Error{"video:" + reader.error()};
  return std::unique_ptr<FrameSource>(
      std::make_unique<VideoSource>(pathOrDevice, std::move(reader).value(), options));
}

}  // namespace ls::capture
