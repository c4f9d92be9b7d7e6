// libcamera:ID — cameras through libcamera 0.0.3 (Raspberry Pi, UVC, simple pipelines).
// "libcamera:" takes the first camera. options.pixelFormat "raw" asks for the Raw stream role
// (Bayer codes: SRGGB8..16 unpacked); anything else asks for a VideoRecording stream in
// options.pixelFormat (a libcamera name, default BGR888 = R, G, B bytes in memory). Packed
// (CSI2P) and YUV formats are refused with the list of what works.
// Steps: CameraManager start (one per process, shared between sources), enumerate, acquire,
// configure, allocate buffers, queue one request per buffer, start with exposure and gain
// controls. Completed requests are copied into a small queue on libcamera's thread and
// re-queued; next() waits for the queue with a timeout, so it never hangs. libcamera uses no
// exceptions; none leave this file. Each frame's exposure and gain come from its request's
// metadata (ExposureTime in us, AnalogueGain linear -> dB), else from the controls set, else
// 0 (unknown).
#include <sys/mman.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <libcamera/libcamera.h>

#include "../src/sources.h"

namespace ls::capture {

namespace {

namespace lc = libcamera;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kQueueDepth = 4;
constexpr int kMaxTimeoutsInRow = 5;

/// libcamera allows one CameraManager per process: sources share it while any is alive.
std::shared_ptr<lc::CameraManager> sharedManager(std::string* error) {
  static std::mutex mutex;
  static std::weak_ptr<lc::CameraManager> weak;
  std::lock_guard lock(mutex);
  if (auto m = weak.lock()) return m;
  // libcamera logs INFO and WARN lines to stderr from threads of its own; keep errors only,
  // unless the user asked for more (LIBCAMERA_LOG_LEVELS is read when its logger starts).
  ::setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
  auto manager = std::make_shared<lc::CameraManager>();
  const int rc = manager->start();
  if (rc != 0) {
    *error = "libcamera: camera manager failed to start (" + std::string(std::strerror(-rc)) + ")";
    return nullptr;
  }
  weak = manager;
  return manager;
}

struct FormatInfo {
  PixelFormat format;
  int bitDepth;
  bool swapRb;  ///< RGB888 is B, G, R in memory
};
std::optional<FormatInfo> mapFormat(const lc::PixelFormat& f) {
  namespace fm = lc::formats;
  if (f == fm::BGR888) return FormatInfo{PixelFormat::Rgb8, 8, false};
  if (f == fm::RGB888) return FormatInfo{PixelFormat::Rgb8, 8, true};
  if (f == fm::R8) return FormatInfo{PixelFormat::Mono8, 8, false};
  if (f == fm::SRGGB8) return FormatInfo{PixelFormat::BayerRG8, 8, false};
  if (f == fm::SGRBG8) return FormatInfo{PixelFormat::BayerGR8, 8, false};
  if (f == fm::SGBRG8) return FormatInfo{PixelFormat::BayerGB8, 8, false};
  if (f == fm::SBGGR8) return FormatInfo{PixelFormat::BayerBG8, 8, false};
  if (f == fm::SRGGB10) return FormatInfo{PixelFormat::BayerRG16, 10, false};
  if (f == fm::SGRBG10) return FormatInfo{PixelFormat::BayerGR16, 10, false};
  if (f == fm::SGBRG10) return FormatInfo{PixelFormat::BayerGB16, 10, false};
  if (f == fm::SBGGR10) return FormatInfo{PixelFormat::BayerBG16, 10, false};
  if (f == fm::SRGGB12) return FormatInfo{PixelFormat::BayerRG16, 12, false};
  if (f == fm::SGRBG12) return FormatInfo{PixelFormat::BayerGR16, 12, false};
  if (f == fm::SGBRG12) return FormatInfo{PixelFormat::BayerGB16, 12, false};
  if (f == fm::SBGGR12) return FormatInfo{PixelFormat::BayerBG16, 12, false};
  if (f == fm::SRGGB16) return FormatInfo{PixelFormat::BayerRG16, 16, false};
  if (f == fm::SGRBG16) return FormatInfo{PixelFormat::BayerGR16, 16, false};
  if (f == fm::SGBRG16) return FormatInfo{PixelFormat::BayerGB16, 16, false};
  if (f == fm::SBGGR16) return FormatInfo{PixelFormat::BayerBG16, 16, false};
  return std::nullopt;
}

constexpr const char* kSupported =
    "BGR888, RGB888, R8, Bayer 8 and unpacked 10/12/16 (SRGGB10, ...)";

class LibcameraSource final : public FrameSource {
 public:
  LibcameraSource(std::shared_ptr<lc::CameraManager> manager, std::shared_ptr<lc::Camera> camera,
                  const SourceOptions& options)
      : manager_(std::move(manager)), camera_(std::move(camera)), options_(options) {}
  LibcameraSource(const LibcameraSource&) = delete;
  LibcameraSource& operator=(const LibcameraSource&) = delete;

  ~LibcameraSource() override {
    if (started_) camera_->stop();
    camera_->requestCompleted.disconnect(this);
    camera_->disconnected.disconnect(this);
    requests_.clear();
    for (auto& [buffer, map] : maps_) ::munmap(map.first, map.second);
    allocator_.reset();
    if (acquired_) camera_->release();
  }

  Status open() {
    const std::string name = "libcamera:" + camera_->id();
    if (camera_->acquire() != 0) return Error{name + ": camera is busy (another process holds it)"};
    acquired_ = true;
    const bool raw = options_.pixelFormat == "raw";
    config_ = camera_->generateConfiguration(
        {raw ? lc::StreamRole::Raw : lc::StreamRole::VideoRecording});
    if (!config_ || config_->size() != 1) return Error{name + ": cannot make a stream configuration"};
    lc::StreamConfiguration& sc = config_->at(0);
    if (!raw) {
      sc.pixelFormat = options_.pixelFormat.empty() ? lc::formats::BGR888
                                                    : lc::PixelFormat::fromString(options_.pixelFormat);
      if (!sc.pixelFormat.isValid()) {
        return Error{name + ": unknown pixel format " + options_.pixelFormat + " (use " +
                     kSupported + ", or raw)"};
      }
    }
    if (config_->validate() == lc::CameraConfiguration::Invalid) {
      return Error{name + ": the camera refuses the configuration " + sc.toString()};
    }
    const auto info = mapFormat(sc.pixelFormat);
    if (!info) {
      return Error{name + ": the camera gives " + sc.pixelFormat.toString() +
                   ", which is not supported (use " + kSupported + ")"};
    }
    info_ = *info;
    if (camera_->configure(config_.get()) != 0) {
      return Error{name + ": cannot configure " + sc.toString()};
    }
    stream_ = sc.stream();
    width_ = static_cast<int>(sc.size.width);
    height_ = static_cast<int>(sc.size.height);
    stride_ = sc.stride;
    allocator_ = std::make_unique<lc::FrameBufferAllocator>(camera_);
    if (allocator_->allocate(stream_) < 0) return Error{name + ": cannot allocate buffers"};
    for (const auto& buffer : allocator_->buffers(stream_)) {
      const auto& plane = buffer->planes()[0];
      const std::size_t length = plane.offset + plane.length;
      void* map = ::mmap(nullptr, length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
      if (map == MAP_FAILED) return Error{name + ": cannot map a frame buffer"};
      maps_[buffer.get()] = {map, length};
      std::unique_ptr<lc::Request> request = camera_->createRequest();
      if (!request || request->addBuffer(stream_, buffer.get()) != 0) {
        return Error{name + ": cannot make a capture request"};
      }
      requests_.push_back(std::move(request));
    }
    camera_->requestCompleted.connect(this, &LibcameraSource::onRequestCompleted);
    camera_->disconnected.connect(this, &LibcameraSource::onDisconnected);

    lc::ControlList controls(lc::controls::controls);
    if (options_.exposure_us > 0.0 || options_.gain_db >= 0.0) controls.set(lc::controls::AeEnable, false);
    if (options_.exposure_us > 0.0) {
      controls.set(lc::controls::ExposureTime, static_cast<std::int32_t>(options_.exposure_us));
    }
    if (options_.gain_db >= 0.0) {
      // AnalogueGain is linear: g = 10^(dB / 20).
      controls.set(lc::controls::AnalogueGain,
                   static_cast<float>(std::pow(10.0, options_.gain_db / 20.0)));
    }
    if (camera_->start(&controls) != 0) return Error{name + ": cannot start the camera"};
    started_ = true;
    for (auto& request : requests_) {
      if (camera_->queueRequest(request.get()) != 0) return Error{name + ": cannot queue a request"};
    }
    return {};
  }

  Result<std::optional<RawFrame>> next() override {
    const std::string name = "libcamera:" + camera_->id();
    std::unique_lock lock(mutex_);
    if (fatal_) return Error{name + ": source closed: " + fatalReason_};
    const auto timeout = std::chrono::milliseconds(1000) +
                         std::chrono::microseconds(static_cast<long>(options_.exposure_us));
    if (!ready_.wait_for(lock, timeout, [&] { return !queue_.empty() || fatal_; })) {
      ++stats_.failures;
      if (++timeoutsInRow_ >= kMaxTimeoutsInRow) {
        fatal_ = true;
        fatalReason_ = std::to_string(kMaxTimeoutsInRow) + " timeouts in a row";
      }
      return Error{name + ": no frame within " +
                   std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count()) +
                   " ms"};
    }
    if (queue_.empty()) return Error{name + ": " + fatalReason_};
    timeoutsInRow_ = 0;
    RawFrame frame = std::move(queue_.front());
    queue_.pop_front();
    ++stats_.delivered;
    return std::optional<RawFrame>{std::move(frame)};
  }

  bool fatal() const override {
    std::lock_guard lock(mutex_);
    return fatal_;
  }
  std::string describe() const override {
    return "libcamera:" + camera_->id() + " (" + std::to_string(width_) + "x" +
           std::to_string(height_) + " " + pixelFormatName(info_.format) + ")";
  }
  SourceStats stats() const override {
    std::lock_guard lock(mutex_);
    return stats_;
  }
  double fps() const override { return 0.0; }

 private:
  // libcamera's thread: copy the frame out, give the buffer back.
  void onRequestCompleted(lc::Request* request) {
    if (request->status() == lc::Request::RequestCancelled) return;
    auto it = request->buffers().find(stream_);
    if (it != request->buffers().end()) deliver(*it->second, request->metadata());
    request->reuse(lc::Request::ReuseBuffers);
    camera_->queueRequest(request);
  }

  void deliver(const lc::FrameBuffer& buffer, const lc::ControlList& metadata) {
    const lc::FrameMetadata& meta = buffer.metadata();
    std::lock_guard lock(mutex_);
    if (meta.status != lc::FrameMetadata::FrameSuccess) {
      ++stats_.incomplete;
      return;
    }
    auto map = maps_.find(&buffer);
    if (map == maps_.end()) return;
    const auto* base = static_cast<const std::uint8_t*>(map->second.first) + buffer.planes()[0].offset;
    const std::size_t row = static_cast<std::size_t>(width_) *
                            static_cast<std::size_t>(bytesPerPixel(info_.format));
    if (stride_ < row || buffer.planes()[0].length < stride_ * static_cast<std::size_t>(height_ - 1) + row) {
      ++stats_.failures;
      return;
    }
    RawFrame frame;
    frame.width = width_;
    frame.height = height_;
    frame.format = info_.format;
    frame.bitDepth = info_.bitDepth;
    frame.sequence = meta.sequence;
    frame.capture_time_ns = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
    frame.exposure_us = options_.exposure_us > 0.0 ? options_.exposure_us : 0.0;
    frame.gain_db = options_.gain_db >= 0.0 ? options_.gain_db : 0.0;
    if (const auto e = metadata.get(lc::controls::ExposureTime); e && *e > 0) {
      frame.exposure_us = static_cast<double>(*e);
    }
    if (const auto g = metadata.get(lc::controls::AnalogueGain); g && *g > 0.0f && std::isfinite(*g)) {
      frame.gain_db = 20.0 * std::log10(static_cast<double>(*g));
    }
    frame.data.resize(row * static_cast<std::size_t>(height_));
    for (int y = 0; y < height_; ++y) {
      std::memcpy(frame.data.data() + row * static_cast<std::size_t>(y),
                  base + stride_ * static_cast<std::size_t>(y), row);
    }
    if (info_.swapRb) {
      for (std::size_t k = 0; k + 2 < frame.data.size(); k += 3) std::swap(frame.data[k], frame.data[k + 2]);
    }
    ++stats_.completed;
    // A slow consumer gets the newest frames: the oldest queued one is dropped and counted.
    if (queue_.size() >= kQueueDepth) {
      queue_.pop_front();
      ++stats_.underruns;
    }
    queue_.push_back(std::move(frame));
    ready_.notify_one();
  }

  void onDisconnected() {
    std::lock_guard lock(mutex_);
    fatal_ = true;
    fatalReason_ = "camera disconnected";
    ready_.notify_all();
  }

  std::shared_ptr<lc::CameraManager> manager_;  // declared first: destroyed last
  std::shared_ptr<lc::Camera> camera_;
  SourceOptions options_;
  std::unique_ptr<lc::CameraConfiguration> config_;
  std::unique_ptr<lc::FrameBufferAllocator> allocator_;
  std::vector<std::unique_ptr<lc::Request>> requests_;
  std::map<const lc::FrameBuffer*, std::pair<void*, std::size_t>> maps_;
  lc::Stream* stream_ = nullptr;
  FormatInfo info_{PixelFormat::Rgb8, 8, false};
  int width_ = 0;
  int height_ = 0;
  std::size_t stride_ = 0;
  bool acquired_ = false;
  bool started_ = false;

  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<RawFrame> queue_;
  SourceStats stats_;
  int timeoutsInRow_ = 0;
  bool fatal_ = false;
  std::string fatalReason_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> makeLibcameraSource(const std::string& id,
                                                         const SourceOptions& options) {
  std::string error;
  std::shared_ptr<lc::CameraManager> manager = sharedManager(&error);
  if (!manager) return Error{error};
  const std::vector<std::shared_ptr<lc::Camera>> cameras = manager->cameras();
  if (cameras.empty()) {
    return Error{"libcamera: no camera found (0 cameras enumerated)"};
  }
  std::shared_ptr<lc::Camera> camera = id.empty() ? cameras.front() : manager->get(id);
  if (!camera) {
    std::string ids;
    for (const auto& c : cameras) ids += (ids.empty() ? "" : ", ") + c->id();
    return Error{"libcamera:" + id + ": no such camera (" + std::to_string(cameras.size()) +
                 " cameras enumerated: " + ids + ")"};
  }
  auto source = std::make_unique<LibcameraSource>(manager, std::move(camera), options);
  if (auto st = source->open(); !st) return Error{st.error()};
  return std::unique_ptr<FrameSource>(std::move(source));
}

}  // namespace ls::capture
