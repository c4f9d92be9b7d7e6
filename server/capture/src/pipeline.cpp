#include "ls/capture/pipeline.h"

#include <chrono>
#include <cstring>

#include "ls/capture/synth_camera.h"

namespace ls::capture {
namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

enum class Exposure { Ok, Black, Saturated };

// One pass over the codes: all zero (black) or too many at the top of the range (saturated).
Exposure classify(const RawFrame& f, double saturatedFraction) {
  if (f.format == PixelFormat::RgbFloat) {
    const std::size_t n = f.data.size() / sizeof(float);
    const auto* v = reinterpret_cast<const unsigned char*>(f.data.data());
    for (std::size_t i = 0; i < n; ++i) {
      float x;
      std::memcpy(&x, v + i * sizeof(float), sizeof x);
      if (x > 0.0f) return Exposure::Ok;
    }
    return Exposure::Black;
  }
  const bool wide = bytesPerPixel(f.format) / channelCount(f.format) == 2;
  const std::uint32_t top = (1u << f.bitDepth) - 1u;
  std::uint64_t atTop = 0, nonZero = 0;
  const std::size_t n = wide ? f.data.size() / 2 : f.data.size();
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t c;
    if (wide) {
      std::uint16_t v;
      std::memcpy(&v, f.data.data() + 2 * i, 2);
      c = v;
    } else {
      c = f.data[i];
    }
    nonZero += c != 0;
    atTop += c >= top;
  }
  if (nonZero == 0) return Exposure::Black;
  if (static_cast<double>(atTop) > saturatedFraction * static_cast<double>(n)) {
    return Exposure::Saturated;
  }
  return Exposure::Ok;
}

}  // namespace

struct CapturePipeline::Impl {
  std::unique_ptr<FrameSource> source;
  Response response;
  std::unique_ptr<Unwarper> unwarper;
  const SynthSource* synth = nullptr;  // the synthetic camera scales radiance per exposure
  PipelineOptions options;
  PipelineStats stats;
  std::string finalError;
  std::function<void(const std::string&)> warn;
  std::uint64_t consecutiveErrors = 0;
  bool ended = false;

  void warning(const std::string& line) {
    if (warn) warn(line);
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
  impl->synth = dynamic_cast<const SynthSource*>(source.get());
  if (!lens) {
    if (!impl->synth) {
      return Error{source->describe() + ": a lens file is needed (--lens lens.yaml)"};
    }
    lens = impl->synth->camera().lens();
  }
  if (!response) {
    if (impl->synth) {
      response = impl->synth->camera().response();
    } else {
      response = Response();  // identity: float frames are radiance already
    }
  }
  impl->response = std::move(*response);
  impl->unwarper = std::make_unique<Unwarper>(*lens, options.unwarp);
  if (!impl->unwarper->lensStatus()) return Error{impl->unwarper->lensStatus().error()};
  impl->source = std::move(source);
  return CapturePipeline(std::move(impl));
}

std::optional<CapturedFrame> CapturePipeline::next() {
  Impl& s = *impl_;
  while (!s.ended) {
    const auto t0 = std::chrono::steady_clock::now();
    Result<std::optional<RawFrame>> raw = s.source->next();
    s.stats.captureMs += msSince(t0);
    if (!raw) {
      ++s.stats.sourceErrors;
      s.warning("frame skipped: " + raw.error());
      if (s.source->fatal() || ++s.consecutiveErrors >= s.options.maxConsecutiveErrors) {
        s.finalError = s.source->fatal()
                           ? raw.error()
                           : std::to_string(s.consecutiveErrors) + " source errors in a row; last: " +
                                 raw.error();
        s.ended = true;
      }
      continue;
    }
    s.consecutiveErrors = 0;
    if (!raw.value()) {
      s.ended = true;
      break;
    }
    const RawFrame& frame = *raw.value();
    const auto t1 = std::chrono::steady_clock::now();
    const std::string where = "frame " + std::to_string(frame.sequence);
    if (Result<bool> v = frame.validate(); !v) {
      ++s.stats.invalid;
      s.warning("frame skipped: " + v.error());
      continue;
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
    CapturedFrame out;
    if (Status st = s.unwarper->unwarpInto(frame, s.response, out.map); !st) {
      ++s.stats.invalid;
      s.warning(where + " skipped: " + st.error());
      continue;
    }
    // The synthetic camera's response is for its reference exposure; other frames scale.
    if (s.synth) {
      const auto k = static_cast<float>(s.synth->camera().radianceScale(frame));
      if (k != 1.0f) {
        for (float& v : out.map.rgb) v *= k;
      }
    }
    s.stats.calibrateMs += msSince(t1);
    ++s.stats.frames;
    out.sequence = frame.sequence;
    out.capture_time_ns = frame.capture_time_ns;
    return out;
  }
  return std::nullopt;
}

const PipelineStats& CapturePipeline::stats() const { return impl_->stats; }
const std::string& CapturePipeline::finalError() const { return impl_->finalError; }
const FrameSource& CapturePipeline::source() const { return *impl_->source; }
const Unwarper& CapturePipeline::unwarper() const { return *impl_->unwarper; }
void CapturePipeline::setWarningHandler(std::function<void(const std::string&)> handler) {
  impl_->warn = std::move(handler);
}

}  // namespace ls::capture
