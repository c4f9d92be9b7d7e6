// aravis:ID — GigE Vision and USB3 Vision cameras through Aravis 0.8. "aravis:" opens the first
// camera found; "aravis:Fake_1" (any id starting with "Fake") enables Aravis's in-library fake
// camera; a GigE camera can be named by its IP address ("aravis:192.168.1.20").
//
// Steps: open the camera, select the pixel format (options.pixelFormat), set exposure, gain and
// frame rate (options), create the stream (GigE: socket buffer AUTO and packet resend ALWAYS, otherwise
// most frames of a fast camera arrive incomplete), queue kBuffers buffers, start acquisition
// on the first next(). Every next() pops one buffer with a timeout, so a camera that vanished
// gives an error, never a hang. Buffers whose status is not SUCCESS (missing packets, timeout,
// size mismatch, aborted) are counted in SourceStats::incomplete and never delivered. On
// "control-lost" (the device signal, sent from Aravis's heartbeat thread) or kTimeoutsToDrop
// pop timeouts in a row the camera is closed and each later next() makes one reconnect attempt
// (kReconnectPause apart, each bounded by Aravis's discovery timeout, ~2.5 s on GigE); once the
// camera has been lost for options.reconnectTimeout_s the source is fatal. One consumer thread:
// next() and stats() are not meant to be called concurrently.
// Exposure per frame (RawFrame::exposure_us, gain_db), most exact first: the buffer's chunk
// data (ChunkExposureTime / ChunkGain, enabled when the camera offers chunks); on the in-library
// fake camera, the exposure its fill hook was called with for that buffer; with the camera's
// auto exposure (or auto gain) on, the ExposureTime (Gain) feature read at each frame (a
// control-channel read, so it may lag the frame by the frames in flight); otherwise the value
// set and read back at configuration (or by setAravisExposure), which nothing else changes
// (the control channel is ours).
// Copies: nextInto() copies each buffer once into the caller's frame, reusing its storage.
#include "aravis_source.h"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <thread>
#include <vector>

#include "../src/sources.h"
#include "ls/io/text_util.h"

namespace ls::capture {

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kBuffers = 8;
constexpr int kTimeoutsToDrop = 2;
constexpr auto kReconnectPause = std::chrono::milliseconds(250);

std::string takeError(GError*& error) {
  std::string message = error != nullptr && error->message != nullptr ? error->message : "unknown";
  g_clear_error(&error);
  return message;
}

using text::num;

bool isA(gpointer object, GType type) {
  return object != nullptr &&
         g_type_check_instance_is_a(static_cast<GTypeInstance*>(object), type) != 0;
}

/// Aravis pixel format -> our container format and significant bits; nullopt: not supported
/// (packed 10/12-bit, YUV, planar, ...).
struct FormatInfo {
  PixelFormat format;
  int bitDepth;
};
std::optional<FormatInfo> mapFormat(ArvPixelFormat f) {
  switch (f) {
    case ARV_PIXEL_FORMAT_MONO_8: return FormatInfo{PixelFormat::Mono8, 8};
    case ARV_PIXEL_FORMAT_MONO_10: return FormatInfo{PixelFormat::Mono16, 10};
    case ARV_PIXEL_FORMAT_MONO_12: return FormatInfo{PixelFormat::Mono16, 12};
    case ARV_PIXEL_FORMAT_MONO_14: return FormatInfo{PixelFormat::Mono16, 14};
    case ARV_PIXEL_FORMAT_MONO_16: return FormatInfo{PixelFormat::Mono16, 16};
    case ARV_PIXEL_FORMAT_RGB_8_PACKED: return FormatInfo{PixelFormat::Rgb8, 8};
    case ARV_PIXEL_FORMAT_BAYER_RG_8: return FormatInfo{PixelFormat::BayerRG8, 8};
    case ARV_PIXEL_FORMAT_BAYER_GR_8: return FormatInfo{PixelFormat::BayerGR8, 8};
    case ARV_PIXEL_FORMAT_BAYER_GB_8: return FormatInfo{PixelFormat::BayerGB8, 8};
    case ARV_PIXEL_FORMAT_BAYER_BG_8: return FormatInfo{PixelFormat::BayerBG8, 8};
    case ARV_PIXEL_FORMAT_BAYER_RG_10: return FormatInfo{PixelFormat::BayerRG16, 10};
    case ARV_PIXEL_FORMAT_BAYER_GR_10: return FormatInfo{PixelFormat::BayerGR16, 10};
    case ARV_PIXEL_FORMAT_BAYER_GB_10: return FormatInfo{PixelFormat::BayerGB16, 10};
    case ARV_PIXEL_FORMAT_BAYER_BG_10: return FormatInfo{PixelFormat::BayerBG16, 10};
    case ARV_PIXEL_FORMAT_BAYER_RG_12: return FormatInfo{PixelFormat::BayerRG16, 12};
    case ARV_PIXEL_FORMAT_BAYER_GR_12: return FormatInfo{PixelFormat::BayerGR16, 12};
    case ARV_PIXEL_FORMAT_BAYER_GB_12: return FormatInfo{PixelFormat::BayerGB16, 12};
    case ARV_PIXEL_FORMAT_BAYER_BG_12: return FormatInfo{PixelFormat::BayerBG16, 12};
    case ARV_PIXEL_FORMAT_BAYER_RG_16: return FormatInfo{PixelFormat::BayerRG16, 16};
    case ARV_PIXEL_FORMAT_BAYER_GR_16: return FormatInfo{PixelFormat::BayerGR16, 16};
    case ARV_PIXEL_FORMAT_BAYER_GB_16: return FormatInfo{PixelFormat::BayerGB16, 16};
    case ARV_PIXEL_FORMAT_BAYER_BG_16: return FormatInfo{PixelFormat::BayerBG16, 16};
    default: return std::nullopt;
  }
}

const char* statusName(ArvBufferStatus s) {
  switch (s) {
    case ARV_BUFFER_STATUS_SUCCESS: return "complete";
    case ARV_BUFFER_STATUS_CLEARED: return "cleared";
    case ARV_BUFFER_STATUS_TIMEOUT: return "timed out before all packets arrived";
    case ARV_BUFFER_STATUS_MISSING_PACKETS: return "missing packets";
    case ARV_BUFFER_STATUS_WRONG_PACKET_ID: return "wrong packet id";
    case ARV_BUFFER_STATUS_SIZE_MISMATCH: return "image larger than the buffer";
    case ARV_BUFFER_STATUS_FILLING: return "still filling";
    case ARV_BUFFER_STATUS_ABORTED: return "aborted";
    default: return "unknown status";
  }
}

/// The fill hook shared between the source and Aravis's stream thread.
struct FakeFillHook {
  std::mutex mutex;
  FakeExposedFill fill;
  std::uint64_t frames = 0;
  std::size_t capacity = 0;  ///< bytes allocated per buffer
  /// The exposure each buffer was last filled with (the fake camera's register then).
  std::map<const ArvBuffer*, double> exposureUs;
};

void fakeFillTrampoline(ArvBuffer* buffer, void* data, guint32 exposure_us, guint32 /*gain*/,
                        ArvPixelFormat pixelFormat) {
  auto* hook = static_cast<FakeFillHook*>(data);
  const auto info = mapFormat(pixelFormat);
  std::size_t size = 0;
  // Aravis hands out const data for reading; the fake camera's fill pattern is where it is
  // written, so dropping const is what the callback is for.
  auto* pixels = static_cast<std::uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
  const int width = arv_buffer_get_image_width(buffer);
  const int height = arv_buffer_get_image_height(buffer);
  if (!info || pixels == nullptr || width <= 0 || height <= 0) return;
  const std::size_t bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
                            static_cast<std::size_t>(bytesPerPixel(info->format));
  std::lock_guard lock(hook->mutex);
  if (!hook->fill || bytes > hook->capacity) return;
  hook->exposureUs[buffer] = static_cast<double>(exposure_us);
  hook->fill(std::span<std::uint8_t>(pixels, bytes), width, height, info->format, hook->frames++,
             static_cast<double>(exposure_us));
}

class AravisSource final : public FrameSource {
 public:
  AravisSource(std::string id, const SourceOptions& options)
      : id_(std::move(id)), options_(options), fakeHook_(std::make_shared<FakeFillHook>()) {}
  AravisSource(const AravisSource&) = delete;
  AravisSource& operator=(const AravisSource&) = delete;
  ~AravisSource() override {
    disconnect();
    for (Reaper& r : reapers_) r.thread.join();
  }

  /// Opens the camera and its stream (acquisition starts on the first next()).
  Status connect() {
    GError* error = nullptr;
    if (id_.rfind("Fake", 0) == 0) arv_enable_interface("Fake");
    if (resolvedId_.empty()) {
      if (id_.empty()) {
        arv_update_device_list();
        const unsigned n = arv_get_n_devices();
        if (n == 0) {
          return Error{"aravis: no camera found (0 devices on " +
                       std::to_string(arv_get_n_interfaces()) +
                       " interfaces: GigE Vision, USB3 Vision)"};
        }
        resolvedId_ = arv_get_device_id(0);
      } else {
        resolvedId_ = id_;
      }
    }
    camera_ = arv_camera_new(resolvedId_.c_str(), &error);
    if (camera_ == nullptr) {
      return Error{name() + ": cannot open camera: " + takeError(error)};
    }
    if (auto st = configure(); !st) {
      disconnect();
      return st;
    }
    if (arv_camera_is_gv_device(camera_) != 0) {
      // GigE: the largest packet the path carries (fewer packets per frame, fewer to lose), or
      // the size asked for.
      if (options_.packetSize > 0) {
        arv_camera_gv_set_packet_size(camera_, options_.packetSize, &error);
        if (error != nullptr) {
          const std::string why = takeError(error);
          disconnect();
          return Error{name() + ": cannot set packet size " + std::to_string(options_.packetSize) +
                       ": " + why};
        }
      } else {
        arv_camera_gv_auto_packet_size(camera_, &error);
        g_clear_error(&error);  // the camera keeps its own size: still a working stream
      }
      packetSize_ = static_cast<int>(arv_camera_gv_get_packet_size(camera_, nullptr));
    }
    stream_ = arv_camera_create_stream(camera_, nullptr, nullptr, &error);
    if (stream_ == nullptr) {
      const std::string why = takeError(error);
      disconnect();
      return Error{name() + ": cannot create the stream: " + why};
    }
    if (isA(stream_, arv_gv_stream_get_type())) {
      // GigE: let Aravis size the socket buffer to the frame and ask for lost packets again.
      g_object_set(stream_, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, "socket-buffer-size",
                   0, "packet-resend", ARV_GV_STREAM_PACKET_RESEND_ALWAYS, nullptr);
    }
    fakeHook_->capacity = payload_;
    for (int k = 0; k < kBuffers; ++k) arv_stream_push_buffer(stream_, arv_buffer_new(payload_, nullptr));
    ArvDevice* device = arv_camera_get_device(camera_);
    controlLost_.store(false);
    controlLostHandler_ = g_signal_connect_data(
        device, "control-lost", reinterpret_cast<GCallback>(&AravisSource::onControlLost), this,
        nullptr, static_cast<GConnectFlags>(0));
    if (isA(device, arv_fake_device_get_type())) {
      isFake_ = true;
      bool hasFill = false;
      {
        std::lock_guard lock(fakeHook_->mutex);
        hasFill = static_cast<bool>(fakeHook_->fill);
      }
      // Outside the hook's lock: the fake camera calls the hook under a lock of its own.
      if (hasFill) installFakeFill();
    }
    started_ = false;
    return {};
  }

  Result<std::optional<RawFrame>> next() override {
    RawFrame frame;
    Result<Delivery> got = nextInto(frame);
    if (!got) return Error{got.error()};
    if (got.value() == Delivery::Ended) return std::optional<RawFrame>{};
    return std::optional<RawFrame>{std::move(frame)};
  }

  Result<Delivery> nextInto(RawFrame& out) override {
    if (fatal_) return Error{name() + ": source closed: " + fatalReason_};
    if (camera_ == nullptr) {
      if (auto st = reconnect(); !st) {
        ++failures_;
        return Error{st.error()};
      }
    }
    if (!started_) {
      GError* error = nullptr;
      arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, nullptr);
      arv_camera_start_acquisition(camera_, &error);
      if (error != nullptr) {
        const std::string why = takeError(error);
        ++failures_;
        lostSince_ = Clock::now();
        disconnect();
        return Error{name() + ": cannot start acquisition: " + why + "; reconnecting"};
      }
      started_ = true;
    }
    if (controlLost_.load()) {
      ++failures_;
      return Error{drop("control lost (camera gone, or another host took it)").error()};
    }

    // A partial buffer found while looking for a newer frame last time is handled first.
    ArvBuffer* buffer = held_ != nullptr ? std::exchange(held_, nullptr)
                                         : arv_stream_timeout_pop_buffer(stream_, timeoutUs_);
    if (buffer == nullptr) {
      ++failures_;
      if (controlLost_.load()) {
        return Error{drop("control lost (camera gone, or another host took it)").error()};
      }
      if (++timeoutsInRow_ >= kTimeoutsToDrop) {
        return Error{drop("no frame for " + std::to_string(kTimeoutsToDrop * timeoutUs_ / 1000) +
                          " ms")
                         .error()};
      }
      return Error{name() + ": no frame within " + std::to_string(timeoutUs_ / 1000) + " ms"};
    }
    timeoutsInRow_ = 0;
    // The newest frame only: a complete buffer that arrived while the last frame was processed
    // replaces this one (which goes back to the camera), so no stale frame waits in the queue.
    while (arv_buffer_get_status(buffer) == ARV_BUFFER_STATUS_SUCCESS) {
      ArvBuffer* newer = arv_stream_try_pop_buffer(stream_);
      if (newer == nullptr) break;
      if (arv_buffer_get_status(newer) != ARV_BUFFER_STATUS_SUCCESS) {
        held_ = newer;  // a partial frame: rejected (and counted) by the next call, as always
        break;
      }
      arv_stream_push_buffer(stream_, buffer);
      buffer = newer;
      ++stale_;
    }
    Status taken = take(buffer, out);
    arv_stream_push_buffer(stream_, buffer);
    if (!taken) return Error{taken.error()};
    ++completed_;
    ++delivered_;
    return Delivery::Frame;
  }

  bool fatal() const override { return fatal_; }

  std::string describe() const override {
    std::string s = "aravis:" + id_;
    if (!model_.empty()) s += " (" + model_ + ", " + resolvedId_ + ", ";
    else s += " (";
    s += std::to_string(width_) + "x" + std::to_string(height_) + " " + formatName_ + ", " +
         num(frameRate_) + " Hz, exposure " + num(exposureUs_) + " us, gain " + num(gainDb_) +
         " dB" +
         (packetSize_ > 0 ? ", packets " + std::to_string(packetSize_) + " B" : "") + ")";
    return s;
  }

  SourceStats stats() const override {
    SourceStats s;
    s.delivered = delivered_;
    s.completed = completed_;
    s.failures = failures_;
    s.incomplete = incomplete_;
    s.missingPackets = baseMissing_;
    s.underruns = baseUnderruns_;
    s.reconnects = reconnects_;
    s.stale = stale_;
    if (stream_ != nullptr) {
      const Counters live = liveCounters();
      s.missingPackets += live.missing;
      s.underruns += live.underruns;
    }
    return s;
  }

  double fps() const override { return frameRate_; }

  /// Sets the exposure (auto exposure off), as configure() does with options.exposure_us.
  Status setExposure(double exposureUs) {
    if (camera_ == nullptr) return Error{name() + ": camera not connected"};
    if (!(exposureUs > 0.0) || !std::isfinite(exposureUs)) {
      return Error{name() + ": exposure " + num(exposureUs) + " us is not positive"};
    }
    GError* error = nullptr;
    if (arv_camera_is_exposure_auto_available(camera_, nullptr) != 0) {
      arv_camera_set_exposure_time_auto(camera_, ARV_AUTO_OFF, nullptr);
    }
    arv_camera_set_exposure_time(camera_, exposureUs, &error);
    if (error != nullptr) {
      return Error{name() + ": cannot set exposure " + num(exposureUs) + " us: " + takeError(error)};
    }
    options_.exposure_us = exposureUs;  // kept across reconnects
    autoExposure_ = false;
    exposureUs_ = arv_camera_get_exposure_time(camera_, nullptr);
    return {};
  }

  Status setFakeFill(FakeExposedFill fill) {
    if (!isFake_) return Error{name() + ": not Aravis's in-library fake camera"};
    {
      std::lock_guard lock(fakeHook_->mutex);
      fakeHook_->fill = std::move(fill);
      fakeHook_->frames = 0;
    }
    // Outside the hook's lock: the fake camera calls the hook under a lock of its own.
    installFakeFill();
    return {};
  }

 private:
  struct Counters {
    std::uint64_t missing = 0;
    std::uint64_t underruns = 0;
  };

  std::string name() const { return "aravis:" + id_; }

  static void onControlLost(ArvDevice* /*device*/, gpointer self) {
    static_cast<AravisSource*>(self)->controlLost_.store(true);
  }

  void installFakeFill() {
    ArvFakeDevice* device = reinterpret_cast<ArvFakeDevice*>(arv_camera_get_device(camera_));
    arv_fake_camera_set_fill_pattern(arv_fake_device_get_fake_camera(device), &fakeFillTrampoline,
                                     fakeHook_.get());
  }

  /// Pixel format, exposure and gain from the options, then what the camera reports.
  Status configure() {
    GError* error = nullptr;
    model_ = [&] {
      const char* m = arv_camera_get_model_name(camera_, nullptr);
      return std::string(m != nullptr ? m : "");
    }();
    if (!options_.pixelFormat.empty()) {
      arv_camera_set_pixel_format_from_string(camera_, options_.pixelFormat.c_str(), &error);
      if (error != nullptr) {
        return Error{name() + ": cannot select pixel format " + options_.pixelFormat + ": " +
                     takeError(error) + " (the camera offers " + availableFormats() + ")"};
      }
    }
    if (options_.exposure_us > 0.0) {
      if (arv_camera_is_exposure_auto_available(camera_, nullptr) != 0) {
        arv_camera_set_exposure_time_auto(camera_, ARV_AUTO_OFF, nullptr);
      }
      arv_camera_set_exposure_time(camera_, options_.exposure_us, &error);
      if (error != nullptr) {
        return Error{name() + ": cannot set exposure " + std::to_string(options_.exposure_us) +
                     " us: " + takeError(error)};
      }
    }
    if (options_.gain_db >= 0.0) {
      if (arv_camera_is_gain_auto_available(camera_, nullptr) != 0) {
        arv_camera_set_gain_auto(camera_, ARV_AUTO_OFF, nullptr);
      }
      arv_camera_set_gain(camera_, options_.gain_db, &error);
      if (error != nullptr) {
        return Error{name() + ": cannot set gain " + std::to_string(options_.gain_db) +
                     " dB: " + takeError(error)};
      }
    }
    if (options_.cameraFps > 0.0) {
      arv_camera_set_frame_rate(camera_, options_.cameraFps, &error);
      if (error != nullptr) {
        return Error{name() + ": cannot set frame rate " + num(options_.cameraFps) + " Hz: " +
                     takeError(error)};
      }
    }
    const ArvPixelFormat pf = arv_camera_get_pixel_format(camera_, &error);
    if (error != nullptr) return Error{name() + ": cannot read pixel format: " + takeError(error)};
    const auto info = mapFormat(pf);
    if (!info) {
      const char* s = arv_camera_get_pixel_format_as_string(camera_, nullptr);
      return Error{name() + ": pixel format " + (s != nullptr ? s : "?") +
                   " is not supported (use Mono8, Mono10/12/14/16, RGB8, Bayer 8/10/12/16; the "
                   "camera offers " + availableFormats() + ")"};
    }
    format_ = info->format;
    bitDepth_ = info->bitDepth;
    formatName_ = pixelFormatName(format_);
    if (bitDepth_ != 8 && bitDepth_ != 16) formatName_ += "/" + std::to_string(bitDepth_) + "bit";
    gint x = 0;
    gint y = 0;
    arv_camera_get_region(camera_, &x, &y, &width_, &height_, &error);
    if (error != nullptr) return Error{name() + ": cannot read the image size: " + takeError(error)};
    payload_ = arv_camera_get_payload(camera_, &error);
    if (error != nullptr || payload_ == 0) {
      return Error{name() + ": cannot read the payload size: " + takeError(error)};
    }
    hasExposure_ = arv_camera_is_exposure_time_available(camera_, nullptr) != 0;
    hasGain_ = arv_camera_is_gain_available(camera_, nullptr) != 0;
    exposureUs_ = hasExposure_ ? arv_camera_get_exposure_time(camera_, nullptr) : 0.0;
    gainDb_ = hasGain_ ? arv_camera_get_gain(camera_, nullptr) : 0.0;
    autoExposure_ = hasExposure_ && arv_camera_is_exposure_auto_available(camera_, nullptr) != 0 &&
                    arv_camera_get_exposure_time_auto(camera_, nullptr) != ARV_AUTO_OFF;
    autoGain_ = hasGain_ && arv_camera_is_gain_auto_available(camera_, nullptr) != 0 &&
                arv_camera_get_gain_auto(camera_, nullptr) != ARV_AUTO_OFF;
    // Chunk data carries the exposure of each frame itself; not every camera offers it.
    chunks_ = false;
    if (chunkParser_ != nullptr) {
      g_object_unref(chunkParser_);
      chunkParser_ = nullptr;
    }
    if (hasExposure_ && arv_camera_are_chunks_available(camera_, nullptr) != 0) {
      arv_camera_set_chunks(camera_, hasGain_ ? "ExposureTime,Gain" : "ExposureTime", &error);
      if (error == nullptr) {
        chunkParser_ = arv_camera_create_chunk_parser(camera_);
        chunks_ = chunkParser_ != nullptr;
      }
      g_clear_error(&error);
      if (chunks_) payload_ = arv_camera_get_payload(camera_, nullptr);  // chunks add bytes
    }
    frameRate_ = arv_camera_is_frame_rate_available(camera_, nullptr) != 0
                     ? arv_camera_get_frame_rate(camera_, nullptr)
                     : 0.0;
    // Pop timeout: three frame periods plus the exposure, at least 0.5 s.
    const double periodUs = frameRate_ > 0.0 ? 1e6 / frameRate_ : 1e5;
    timeoutUs_ = static_cast<guint64>(std::max(5e5, 3.0 * periodUs + exposureUs_));
    return {};
  }

  std::string availableFormats() {
    guint n = 0;
    const char** names = arv_camera_dup_available_pixel_formats_as_strings(camera_, &n, nullptr);
    std::string s;
    for (guint k = 0; names != nullptr && k < n; ++k) s += (k != 0 ? ", " : "") + std::string(names[k]);
    g_free(static_cast<gpointer>(names));
    return s.empty() ? "none listed" : s;
  }

  /// This buffer's exposure and gain (see the header comment for the order).
  void exposureOf(ArvBuffer* buffer, RawFrame& frame) {
    frame.exposure_us = exposureUs_;
    frame.gain_db = gainDb_;
    if (chunks_ && arv_buffer_has_chunks(buffer) != 0) {
      GError* error = nullptr;
      const double e = arv_chunk_parser_get_float_value(chunkParser_, buffer, "ChunkExposureTime", &error);
      if (error == nullptr && e > 0.0 && std::isfinite(e)) frame.exposure_us = e;
      g_clear_error(&error);
      if (hasGain_) {
        const double g = arv_chunk_parser_get_float_value(chunkParser_, buffer, "ChunkGain", &error);
        if (error == nullptr && std::isfinite(g)) frame.gain_db = g;
        g_clear_error(&error);
      }
      return;
    }
    if (isFake_) {
      std::lock_guard lock(fakeHook_->mutex);
      const auto it = fakeHook_->exposureUs.find(buffer);
      if (it != fakeHook_->exposureUs.end()) {
        frame.exposure_us = it->second;
        return;
      }
    }
    if (autoExposure_) frame.exposure_us = arv_camera_get_exposure_time(camera_, nullptr);
    if (autoGain_) frame.gain_db = arv_camera_get_gain(camera_, nullptr);
  }

  /// Checks a popped buffer and copies its pixels into `frame` (its storage reused).
  Status take(ArvBuffer* buffer, RawFrame& frame) {
    const ArvBufferStatus status = arv_buffer_get_status(buffer);
    const std::uint64_t id = arv_buffer_get_frame_id(buffer);
    if (status != ARV_BUFFER_STATUS_SUCCESS) {
      ++incomplete_;
      return Error{name() + ": frame " + std::to_string(id) + " incomplete (" +
                   statusName(status) + "), dropped"};
    }
    const ArvBufferPayloadType type = arv_buffer_get_payload_type(buffer);
    if (type != ARV_BUFFER_PAYLOAD_TYPE_IMAGE && type != ARV_BUFFER_PAYLOAD_TYPE_EXTENDED_CHUNK_DATA) {
      ++failures_;
      return Error{name() + ": frame " + std::to_string(id) + " holds no image, dropped"};
    }
    const auto info = mapFormat(arv_buffer_get_image_pixel_format(buffer));
    if (!info) {
      ++failures_;
      return Error{name() + ": frame " + std::to_string(id) + " has an unsupported pixel format"};
    }
    frame.width = arv_buffer_get_image_width(buffer);
    frame.height = arv_buffer_get_image_height(buffer);
    frame.format = info->format;
    frame.bitDepth = info->bitDepth;
    frame.sequence = id;
    frame.capture_time_ns = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
            .count());
    exposureOf(buffer, frame);
    std::size_t size = 0;
    const void* data = arv_buffer_get_image_data(buffer, &size);
    // Aravis 0.8.26's fake camera leaves the received size at 0 when a fill pattern other than
    // its own wrote the buffer; the buffer is ours and payload_ bytes long.
    if (isFake_ && size == 0) {
      data = arv_buffer_get_data(buffer, nullptr);
      size = payload_;
    }
    const std::size_t bytes = static_cast<std::size_t>(std::max(frame.width, 0)) *
                              static_cast<std::size_t>(std::max(frame.height, 0)) *
                              static_cast<std::size_t>(bytesPerPixel(frame.format));
    if (data == nullptr || bytes == 0 || size < bytes) {
      ++failures_;
      return Error{name() + ": frame " + std::to_string(id) + ": " + std::to_string(size) +
                   " bytes for a " + std::to_string(frame.width) + "x" +
                   std::to_string(frame.height) + " " + pixelFormatName(frame.format) +
                   " image, dropped"};
    }
    frame.data.resize(bytes);  // the same size every frame: no allocation
    std::memcpy(frame.data.data(), data, bytes);
    return {};
  }

  /// Closes the camera after a loss; the next call reconnects.
  Result<std::optional<RawFrame>> drop(const std::string& why) {
    lostSince_ = Clock::now();
    disconnect(/*lost=*/true);
    return Error{name() + ": " + why + "; reconnecting"};
  }

  /// True when every lost connection has been freed (joined).
  bool reapersDone() {
    for (auto it = reapers_.begin(); it != reapers_.end();) {
      if (!it->done->load()) return false;
      it->thread.join();
      it = reapers_.erase(it);
    }
    return true;
  }

  Status reconnect() {
    const double lostFor = std::chrono::duration<double>(Clock::now() - lostSince_).count();
    auto giveUpIfLate = [&](const std::string& last) -> Status {
      if (lostFor < options_.reconnectTimeout_s) return Error{name() + ": " + last};
      fatal_ = true;
      fatalReason_ = "camera lost for " + num(std::round(lostFor * 10.0) / 10.0) + " s (" +
                     std::to_string(reconnectAttempts_) + " reconnect attempts): giving up; last: " +
                     last;
      return Error{name() + ": " + fatalReason_};
    };
    // A lost GigE device says goodbye (releases control) when it is freed: wait for that
    // before opening the camera again, or the goodbye could reach the new connection.
    if (!reapersDone()) {
      std::this_thread::sleep_for(kReconnectPause);
      if (!reapersDone()) return giveUpIfLate("camera lost; closing the old connection");
    }
    if (reconnectAttempts_ > 0) std::this_thread::sleep_for(kReconnectPause);
    ++reconnectAttempts_;
    if (auto st = connect(); !st) {
      return giveUpIfLate("reconnect attempt " + std::to_string(reconnectAttempts_) +
                          " failed: " + st.error());
    }
    reconnectAttempts_ = 0;
    ++reconnects_;
    return {};
  }

  Counters liveCounters() const {
    Counters c;
    guint64 completed = 0;
    guint64 failures = 0;
    guint64 underruns = 0;
    arv_stream_get_statistics(stream_, &completed, &failures, &underruns);
    c.underruns = underruns;
    if (isA(stream_, arv_gv_stream_get_type())) {
      guint64 resent = 0;
      guint64 missing = 0;
      arv_gv_stream_get_statistics(reinterpret_cast<ArvGvStream*>(stream_), &resent, &missing);
      c.missing = missing;
    }
    return c;
  }

  /// Frees stream and camera. lost: the camera is gone, so acquisition is not stopped (that
  /// would wait on register timeouts).
  void disconnect(bool lost = false) {
    if (held_ != nullptr && stream_ != nullptr) arv_stream_push_buffer(stream_, held_);
    held_ = nullptr;
    if (stream_ != nullptr) {
      const Counters c = liveCounters();
      baseMissing_ += c.missing;
      baseUnderruns_ += c.underruns;
    }
    if (camera_ != nullptr) {
      if (started_ && !lost && !controlLost_.load()) arv_camera_stop_acquisition(camera_, nullptr);
      if (controlLostHandler_ != 0) {
        g_signal_handler_disconnect(arv_camera_get_device(camera_), controlLostHandler_);
        controlLostHandler_ = 0;
      }
    }
    if (lost && (stream_ != nullptr || camera_ != nullptr)) {
      // Freeing a lost GigE device waits on register writes that time out (seconds): do it on
      // a thread of its own so next() returns now.
      auto done = std::make_shared<std::atomic<bool>>(false);
      reapers_.push_back(Reaper{std::thread([stream = stream_, camera = camera_, done] {
                                  if (stream != nullptr) g_object_unref(stream);
                                  if (camera != nullptr) g_object_unref(camera);
                                  done->store(true);
                                }),
                                done});
    } else {
      if (stream_ != nullptr) g_object_unref(stream_);
      if (camera_ != nullptr) g_object_unref(camera_);
    }
    if (chunkParser_ != nullptr) g_object_unref(chunkParser_);
    chunkParser_ = nullptr;
    chunks_ = false;
    {
      std::lock_guard lock(fakeHook_->mutex);
      fakeHook_->exposureUs.clear();  // the buffers are gone
    }
    stream_ = nullptr;
    camera_ = nullptr;
    started_ = false;
    timeoutsInRow_ = 0;
  }

  std::string id_;
  std::string resolvedId_;
  SourceOptions options_;
  ArvCamera* camera_ = nullptr;
  ArvStream* stream_ = nullptr;
  gulong controlLostHandler_ = 0;
  std::atomic<bool> controlLost_{false};
  bool started_ = false;
  bool isFake_ = false;
  std::shared_ptr<FakeFillHook> fakeHook_;
  struct Reaper {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::vector<Reaper> reapers_;

  PixelFormat format_ = PixelFormat::Mono8;
  int bitDepth_ = 8;
  std::string formatName_;
  std::string model_;
  gint width_ = 0;
  gint height_ = 0;
  std::size_t payload_ = 0;
  double exposureUs_ = 0.0;
  double gainDb_ = 0.0;
  bool hasExposure_ = false;
  bool hasGain_ = false;
  bool autoExposure_ = false;
  bool autoGain_ = false;
  bool chunks_ = false;
  ArvChunkParser* chunkParser_ = nullptr;
  double frameRate_ = 0.0;
  int packetSize_ = 0;
  guint64 timeoutUs_ = 1000000;

  int timeoutsInRow_ = 0;
  int reconnectAttempts_ = 0;
  Clock::time_point lostSince_{};
  bool fatal_ = false;
  std::string fatalReason_;
  std::uint64_t delivered_ = 0;
  std::uint64_t stale_ = 0;  // complete buffers passed over for a newer one
  ArvBuffer* held_ = nullptr;  // a partial buffer popped after a complete one, handled next
  std::uint64_t completed_ = 0;
  std::uint64_t failures_ = 0;
  std::uint64_t incomplete_ = 0;
  std::uint64_t reconnects_ = 0;
  std::uint64_t baseMissing_ = 0;
  std::uint64_t baseUnderruns_ = 0;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> makeAravisSource(const std::string& id,
                                                      const SourceOptions& options) {
  auto source = std::make_unique<AravisSource>(id, options);
  if (auto st = source->connect(); !st) return Error{st.error()};
  return std::unique_ptr<FrameSource>(std::move(source));
}

Status setAravisFakeFill(FrameSource& source, FakeFrameFill fill) {
  if (!fill) return setAravisFakeExposedFill(source, FakeExposedFill{});
  return setAravisFakeExposedFill(source, FakeExposedFill([fill = std::move(fill)](
                                       std::span<std::uint8_t> pixels, int width, int height,
                                       PixelFormat format, std::uint64_t frameIndex, double) {
    fill(pixels, width, height, format, frameIndex);
  }));
}

Status setAravisFakeExposedFill(FrameSource& source, FakeExposedFill fill) {
  auto* aravis = dynamic_cast<AravisSource*>(&source);
  if (aravis == nullptr) return Error{"not an Aravis source"};
  return aravis->setFakeFill(std::move(fill));
}

Status setAravisExposure(FrameSource& source, double exposureUs) {
  auto* aravis = dynamic_cast<AravisSource*>(&source);
  if (aravis == nullptr) return Error{"not an Aravis source"};
  return aravis->setExposure(exposureUs);
}

}  // namespace ls::capture
