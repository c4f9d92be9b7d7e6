#include "ls/capture/pipeline.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <tuple>
#include <utility>

#include "ls/io/text_util.h"

namespace ls::capture {
namespace {

using text::num;

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}


// The black / saturated check, cheap: "black" needs every code zero, so the scan stops at the
// first non-zero one (the first value, in a lit frame); the saturated fraction is estimated from
// every kStride-th value (odd and not a multiple of 3, so every Bayer phase and RGB channel is
// sampled): ~21 000 values of a 1 Mpx Mono16 frame, ~64 000 of an RGB16 one, a fraction within
// ~0.6% of the exact one (2 sigma at 25%), for a threshold meant as coarse ("a quarter of the
// frame"). Frames under 64 kStride values are counted exactly.
constexpr std::size_t kStride = 49;

template <class T>
T loadCode(const std::uint8_t* bytes, std::size_t i) {
  T v;
  std::memcpy(&v, bytes + i * sizeof(T), sizeof(T));
  return v;
}

template <class T>
bool allZero(const std::uint8_t* bytes, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (loadCode<T>(bytes, i) != 0) return false;
  }
  return true;
}

/// Sampled values and those at or above top, every kStride-th value.
template <class T>
std::pair<std::size_t, std::size_t> sampleTop(const std::uint8_t* bytes, std::size_t n,
                                              std::uint32_t top) {
  std::size_t sampled = 0, atTop = 0;
  for (std::size_t i = kStride / 2; i < n; i += kStride) {
    ++sampled;
    atTop += loadCode<T>(bytes, i) >= top ? 1u : 0u;
  }
  return {sampled, atTop};
}

enum class Exposure { Ok, Black, Saturated };

// Black (every value zero) or saturated (too many codes at the top of the range).
Exposure classify(const RawFrame& f, double saturatedFraction) {
  if (f.format == PixelFormat::RgbFloat) {
    const std::size_t n = f.data.size() / sizeof(float);
    for (std::size_t i = 0; i < n; ++i) {
      if (loadCode<float>(f.data.data(), i) > 0.0f) return Exposure::Ok;
    }
    return Exposure::Black;
  }
  const bool wide = bytesPerPixel(f.format) / channelCount(f.format) == 2;
  const std::uint32_t top = (1u << f.bitDepth) - 1u;
  const std::size_t n = wide ? f.data.size() / 2 : f.data.size();
  if (wide ? allZero<std::uint16_t>(f.data.data(), n) : allZero<std::uint8_t>(f.data.data(), n)) {
    return Exposure::Black;
  }
  // Small frames (tests, thumbnails) are counted exactly.
  std::size_t sampled = 0, atTop = 0;
  if (n < 64 * kStride) {
    for (std::size_t i = 0; i < n; ++i) {
      atTop += (wide ? loadCode<std::uint16_t>(f.data.data(), i) : f.data[i]) >= top ? 1u : 0u;
    }
    sampled = n;
  } else {
    std::tie(sampled, atTop) = wide ? sampleTop<std::uint16_t>(f.data.data(), n, top)
                                    : sampleTop<std::uint8_t>(f.data.data(), n, top);
  }
  if (static_cast<double>(atTop) > saturatedFraction * static_cast<double>(sampled)) {
    return Exposure::Saturated;
  }
  return Exposure::Ok;
}

bool isFloat(const RawFrame& f) { return f.format == PixelFormat::RgbFloat; }

}  // namespace

struct CapturePipeline::Impl {
  std::unique_ptr<FrameSource> source;
  Response response;
  bool responseGiven = false;        // a response file (or the source's own), not the identity
  std::unique_ptr<Unwarper> unwarper;
  PipelineOptions options;
  PipelineStats stats;
  std::string finalError;
  std::function<void(const std::string&)> warn;
  std::function<void(const std::string&)> note;
  std::uint64_t consecutiveErrors = 0;
  bool ended = false;
  RawFrame frame;                    // reused: the source fills it in place
  // Exposure reference: the response's, else the first frame with a known exposure.
  double referenceExposureUs = 0.0;
  double referenceGainDb = 0.0;
  bool notedUnknownExposure = false;
  bool warnedFloatResponse = false;

  void warning(const std::string& line) {
    if (warn) warn(line);
  }
  void noting(const std::string& line) {
    if (note) note(line);
  }

  // The factor that takes the response's radiance at the reference exposure and gain to this
  // frame's: E_ref / exposure / gain ratio; 1 when the exposure is unknown.
  double radianceScale(const RawFrame& f) {
    if (!(f.exposure_us > 0.0) || !std::isfinite(f.exposure_us)) {
      if (!notedUnknownExposure) {
        notedUnknownExposure = true;
        noting("frame " + std::to_string(f.sequence) + ": exposure unknown (" +
               source->describe() + " does not report it): radiance is not rescaled by exposure");
      }
      return 1.0;
    }
    if (referenceExposureUs <= 0.0) {
      referenceExposureUs = f.exposure_us;
      referenceGainDb = std::isfinite(f.gain_db) ? f.gain_db : 0.0;
      noting("radiance relative to frame " + std::to_string(f.sequence) + "'s exposure (" +
             num(referenceExposureUs) + " us, gain " + num(referenceGainDb) +
             " dB): the response states no reference_exposure_us");
    }
    const double gain = std::isfinite(f.gain_db) ? f.gain_db : referenceGainDb;
    return referenceExposureUs / f.exposure_us * std::pow(10.0, -(gain - referenceGainDb) / 20.0);
  }
};

CapturePipeline::CapturePipeline(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CapturePipeline::CapturePipeline(CapturePipeline&&) noexcept = default;
CapturePipeline& CapturePipeline::operator=(CapturePipeline&&) noexcept = default;
CapturePipeline::~CapturePipeline() = default;

Result<CapturePipeline> CapturePipeline::open(std::unique_ptr<FrameSource> source,
                                              std::optional<FisheyeLens> lens,
                                              std::optional<Response> response,
                                              const PipelineOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  if (!lens) {
    if (source->ownLens() == nullptr) {
      return Error{source->describe() + ": a lens file is needed (--lens lens.yaml)"};
    }
    lens = *source->ownLens();
  }
  if (!response && source->ownResponse() != nullptr) response = *source->ownResponse();
  if (response) {
    impl->response = std::move(*response);
  } else {
    impl->response = Response();  // identity: float frames are radiance already
  }
  impl->responseGiven = impl->response.model() != Response::Model::Identity;
  impl->referenceExposureUs = impl->response.referenceExposureUs();
  impl->referenceGainDb = impl->response.referenceGainDb();
  impl->unwarper = std::make_unique<Unwarper>(*lens, options.unwarp);
  if (!impl->unwarper->lensStatus()) return Error{impl->unwarper->lensStatus().error()};
  impl->source = std::move(source);
  return CapturePipeline(std::move(impl));
}

std::optional<CapturedFrame> CapturePipeline::next() {
  CapturedFrame out;
  if (!next(out)) return std::nullopt;
  return out;
}

bool CapturePipeline::next(CapturedFrame& out) {
  Impl& s = *impl_;
  while (!s.ended) {
    const auto t0 = std::chrono::steady_clock::now();
    Result<Delivery> got = s.source->nextInto(s.frame);
    s.stats.captureMs += msSince(t0);
    if (!got) {
      ++s.stats.sourceErrors;
      s.warning("frame skipped: " + got.error());
      if (s.source->fatal() || ++s.consecutiveErrors >= s.options.maxConsecutiveErrors) {
        s.finalError = s.source->fatal()
                           ? got.error()
                           : std::to_string(s.consecutiveErrors) + " source errors in a row; last: " +
                                 got.error();
        s.ended = true;
      }
      continue;
    }
    s.consecutiveErrors = 0;
    if (got.value() == Delivery::Ended) {
      s.ended = true;
      break;
    }
    const RawFrame& frame = s.frame;
    const auto t1 = std::chrono::steady_clock::now();
    if (Status v = frame.validate(); !v) {
      ++s.stats.invalid;
      s.warning("frame skipped: " + v.error());
      continue;
    }
    const std::string where = "frame " + std::to_string(frame.sequence);
    if (!isFloat(frame) && !s.responseGiven) {
      // Codes are not radiance: reading them as such gives lights hundreds of times too bright.
      s.finalError = where + ": " + std::to_string(frame.bitDepth) + "-bit " +
                     pixelFormatName(frame.format) +
                     " sensor codes need a response: give --response FILE (the camera's code -> "
                     "radiance curve; see docs/usage.md, Response files)";
      s.ended = true;
      break;
    }
    if (isFloat(frame) && s.responseGiven && !s.warnedFloatResponse) {
      s.warnedFloatResponse = true;
      s.warning(where + " is float radiance (EXR/HDR/PFM): the response (" +
                modelName(s.response.model()) + ") is not applied to float frames");
    }
    switch (classify(frame, s.options.saturatedFraction)) {
      case Exposure::Black:
        ++s.stats.black;
        s.warning(where + " skipped: black (every value zero: lens cap or dead sensor?)");
        continue;
      case Exposure::Saturated:
        ++s.stats.saturated;
        s.warning(where + " skipped: saturated (more than " +
                  std::to_string(static_cast<int>(100 * s.options.saturatedFraction)) +
                  "% of the pixels at the top code)");
        continue;
      case Exposure::Ok:
        break;
    }
    if (Status st = s.unwarper->unwarpInto(frame, s.response, out.map); !st) {
      ++s.stats.invalid;
      s.warning(where + " skipped: " + st.error());
      continue;
    }
    // Exposure and gain relative to the reference (pipeline.h); constant exposure: 1.
    const double k = s.radianceScale(frame);
    if (k != 1.0) {
      const auto kf = static_cast<float>(k);
      for (float& v : out.map.rgb) v *= kf;
    }
    s.stats.calibrateMs += msSince(t1);
    ++s.stats.frames;
    out.sequence = frame.sequence;
    out.capture_time_ns = frame.capture_time_ns;
    out.exposure_us = frame.exposure_us;
    out.gain_db = frame.gain_db;
    out.radianceScale = k;
    return true;
  }
  return false;
}

const PipelineStats& CapturePipeline::stats() const { return impl_->stats; }
const std::string& CapturePipeline::finalError() const { return impl_->finalError; }
const FrameSource& CapturePipeline::source() const { return *impl_->source; }
const Unwarper& CapturePipeline::unwarper() const { return *impl_->unwarper; }
void CapturePipeline::setWarningHandler(std::function<void(const std::string&)> handler) {
  impl_->warn = std::move(handler);
}
void CapturePipeline::setNoteHandler(std::function<void(const std::string&)> handler) {
  impl_->note = std::move(handler);
}

}  // namespace ls::capture
