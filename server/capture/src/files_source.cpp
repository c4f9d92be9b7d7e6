// files:GLOB — a sequence of image files as camera frames, in name order (ls::expandInputs).
// Float files (EXR, HDR, PFM, float TIFF) become RgbFloat frames (linear already, the response
// is the identity); integer files keep their codes: 8-bit -> Mono8/Rgb8, 16-bit -> Mono16/Rgb16
// with bitDepth 16 (OpenCV does not expose PNG's sBIT, so a 12-bit camera's codes stored in a
// 16-bit PNG read as 16-bit codes: the response file says how codes map to radiance).
// Pacing: with options.pace frame k is handed out at t0 + k / fps (steady clock, t0 = the first
// next()); a slow read is not made up by bursts beyond the schedule's catch-up. Without pace
// frames come as fast as they load (offline runs).
// Frames are not checked against each other's size: a wrong-size frame is delivered as it is
// and the pipeline (which knows the lens) rejects it and counts it.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ls/io/image_io.h"
#include "ls/io/sequence.h"
#include "sources.h"

namespace ls::capture {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool isFloatFile(const fs::path& path) {
  const std::string ext = lower(path.extension().string());
  return ext == ".exr" || ext == ".hdr" || ext == ".pfm" || ext == ".pic";
}

std::uint64_t nowNs() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
          .count());
}

std::string firstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// Float files through ls_io (its errors name the cause), to a RgbFloat frame.
Result<RawFrame> readFloatFrame(const fs::path& path) {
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
Result<RawFrame> readCodeFrame(const fs::path& path) {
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

class FilesSource final : public FrameSource {
 public:
  FilesSource(std::string glob, std::vector<fs::path> files, const SourceOptions& options)
      : glob_(std::move(glob)), files_(std::move(files)), options_(options) {}

  Result<std::optional<RawFrame>> next() override {
    if (index_ >= files_.size()) {
      if (!options_.loop) return std::optional<RawFrame>{};
      index_ = 0;
    }
    waitForFrameTime();
    const fs::path& path = files_[index_++];
    const std::uint64_t sequence = sequence_++;
    auto frame = isFloatFile(path) ? readFloatFrame(path) : readCodeFrame(path);
    if (!frame) {
      ++stats_.failures;
      return Error{"files: frame " + std::to_string(sequence) + ": " + frame.error()};
    }
    frame->sequence = sequence;
    frame->capture_time_ns = nowNs();
    ++stats_.completed;
    ++stats_.delivered;
    return std::optional<RawFrame>{std::move(frame).value()};
  }

  std::string describe() const override {
    return "files:" + glob_ + " (" + std::to_string(files_.size()) + " files" +
           (options_.loop ? ", looped" : "") +
           (options_.pace ? ", paced at " + num(options_.fps) + " Hz" : ", unpaced") +
           ")";
  }
  SourceStats stats() const override { return stats_; }
  double fps() const override { return options_.fps; }

 private:
  // Frame k is due at t0 + k / fps; the first call sets t0. A late frame is not waited for.
  void waitForFrameTime() {
    if (!options_.pace || !(options_.fps > 0.0)) return;
    const auto now = Clock::now();
    if (sequence_ == 0) start_ = now;
    const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(
                                      static_cast<double>(sequence_) / options_.fps));
    if (due > now) std::this_thread::sleep_until(due);
  }

  std::string glob_;
  std::vector<fs::path> files_;
  SourceOptions options_;
  std::size_t index_ = 0;
  std::uint64_t sequence_ = 0;
  Clock::time_point start_{};
  SourceStats stats_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> makeFilesSource(const std::string& glob,
                                                     const SourceOptions& options) {
  if (options.pace && !(options.fps > 0.0 && options.fps < 1e6)) {
    return Error{"files:" + glob + ": frame rate " + num(options.fps) +
                 " Hz is not positive"};
  }
  auto files = expandInputs({glob});
  if (!files) return Error{"files:" + glob + ": " + files.error()};
  return std::unique_ptr<FrameSource>(
      std::make_unique<FilesSource>(glob, std::move(files).value(), options));
}

}  // namespace ls::capture
