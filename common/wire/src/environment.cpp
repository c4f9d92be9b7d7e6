#include "ls/wire/environment.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <zstd.h>

#include "lightstream/v1/lightstream.pb.h"
#include "ls/core/sanitize.h"
#include "ls/wire/frame.h"
#include "ls/wire/topic.h"

namespace ls::wire {
namespace pb = lightstream::v1;
namespace {

// One output cell's source cells along one axis and their weights.
struct Tap {
  int index;
  double weight;
};

// Along azimuth: overlap lengths of [u/W, (u+1)/W) with the source's [j/Ws, (j+1)/Ws).
std::vector<std::vector<Tap>> azimuthTaps(int out, int src) {
  std::vector<std::vector<Tap>> taps(static_cast<std::size_t>(out));
  for (int u = 0; u < out; ++u) {
    const double a = static_cast<double>(u) / out, b = static_cast<double>(u + 1) / out;
    const int j0 = std::max(0, static_cast<int>(std::floor(a * src)));
    const int j1 = std::min(src - 1, static_cast<int>(std::ceil(b * src)));
    for (int j = j0; j <= j1; ++j) {
      const double lo = std::max(a, static_cast<double>(j) / src);
      const double hi = std::min(b, static_cast<double>(j + 1) / src);
      if (hi > lo) taps[static_cast<std::size_t>(u)].push_back({j, hi - lo});
    }
  }
  return taps;
}

// Along zenith angle (rows over [0, pi/2)): the solid-angle factor cos(lo) - cos(hi) of the
// overlap of output row v with source row i.
std::vector<std::vector<Tap>> zenithTaps(int out, int src) {
  std::vector<std::vector<Tap>> taps(static_cast<std::size_t>(out));
  const double half = std::numbers::pi / 2.0;
  for (int v = 0; v < out; ++v) {
    const double a = half * v / out, b = half * (v + 1) / out;
    const int i0 = std::max(0, static_cast<int>(std::floor(a / half * src)));
    const int i1 = std::min(src - 1, static_cast<int>(std::ceil(b / half * src)));
    for (int i = i0; i <= i1; ++i) {
      const double lo = std::max(a, half * i / src), hi = std::min(b, half * (i + 1) / src);
      if (hi > lo) taps[static_cast<std::size_t>(v)].push_back({i, std::cos(lo) - std::cos(hi)});
    }
  }
  return taps;
}

Result<std::string> serialise(const EnvironmentImageData& meta, int width, int height,
                              const std::vector<float>& rgb, int zstdLevel,
                              std::size_t* dataBytes) {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  float maxValue = 0.0f;
  for (const float v : rgb) maxValue = std::max(maxValue, sanitizeRadiance(v));
  const int scale = rgb9e5ScaleLog2(maxValue);
  // Byte planes: every word's byte 0, then byte 1, ... (the exponents and high mantissa bits
  // of a smooth sky repeat, which zstd finds far better than in interleaved words).
  std::string planes(4 * n, '\0');
  for (std::size_t p = 0; p < n; ++p) {
    const float c[3] = {sanitizeRadiance(rgb[3 * p]), sanitizeRadiance(rgb[3 * p + 1]),
                        sanitizeRadiance(rgb[3 * p + 2])};
    const std::uint32_t w = packRgb9e5(c, scale);
    for (int b = 0; b < 4; ++b)
      planes[static_cast<std::size_t>(b) * n + p] = static_cast<char>((w >> (8 * b)) & 0xffu);
  }
  std::string data(ZSTD_compressBound(planes.size()), '\0');
  const std::size_t z =
      ZSTD_compress(data.data(), data.size(), planes.data(), planes.size(), zstdLevel);
  if (ZSTD_isError(z))
    return Error{std::string("EnvironmentImage: zstd: ") + ZSTD_getErrorName(z)};
  data.resize(z);
  if (dataBytes) *dataBytes = z;
  pb::EnvironmentImage msg;
  msg.set_schema_major(kSchemaMajor);
  msg.set_schema_minor(kSchemaMinor);
  msg.set_stream_id(meta.streamId);
  msg.set_sequence(meta.sequence);
  msg.set_capture_time_ns(meta.captureTimeNs);
  msg.set_width(static_cast<std::uint32_t>(width));
  msg.set_height(static_cast<std::uint32_t>(height));
  msg.set_encoding(pb::ENVIRONMENT_ENCODING_RGB9E5_ZSTD);
  msg.set_data(std::move(data));
  msg.set_scale_log2(scale);
  return msg.SerializeAsString();
}

bool validSize(int width, int height) {
  return width >= 1 && height >= 1 && width <= kMaxEnvironmentSide &&
         height <= kMaxEnvironmentSide &&
         static_cast<std::size_t>(width) * static_cast<std::size_t>(height) <=
             kMaxEnvironmentPixels;
}

}  // namespace

void resampleHemisphere(const PolarMap& map, int width, int height, std::vector<float>& rgb) {
  const std::size_t n = static_cast<std::size_t>(std::max(width, 0)) *
                        static_cast<std::size_t>(std::max(height, 0));
  rgb.assign(3 * n, 0.0f);
  if (n == 0 || map.width < 1 || map.height < 1 || map.rgb.size() != 3 * map.cellCount()) return;
  const auto rows = zenithTaps(height, map.height);
  const auto cols = azimuthTaps(width, map.width);
  // Rows first: each output row's solid-angle-weighted mean of the source rows, per source
  // column; then the columns (the weights are separable).
  std::vector<double> tmp(3 * static_cast<std::size_t>(map.width));
  for (int v = 0; v < height; ++v) {
    std::fill(tmp.begin(), tmp.end(), 0.0);
    double sum = 0.0;
    for (const Tap& t : rows[static_cast<std::size_t>(v)]) {
      sum += t.weight;
      for (int j = 0; j < map.width; ++j) {
        const glm::dvec3 c = sanitizedRadiance(map.cell(j, t.index));
        double* d = tmp.data() + 3 * static_cast<std::size_t>(j);
        d[0] += t.weight * c.x;
        d[1] += t.weight * c.y;
        d[2] += t.weight * c.z;
      }
    }
    if (sum <= 0.0) continue;
    for (int u = 0; u < width; ++u) {
      double acc[3] = {0.0, 0.0, 0.0}, wsum = 0.0;
      for (const Tap& t : cols[static_cast<std::size_t>(u)]) {
        wsum += t.weight;
        for (int k = 0; k < 3; ++k) acc[k] += t.weight * tmp[3 * static_cast<std::size_t>(t.index) + k];
      }
      float* out = rgb.data() + 3 * (static_cast<std::size_t>(v) * width + u);
      for (int k = 0; k < 3; ++k)
        out[k] = sanitizeRadiance(static_cast<float>(acc[k] / (wsum * sum)));
    }
  }
}

int rgb9e5ScaleLog2(float maxValue) {
  if (!(maxValue > 0.0f) || !std::isfinite(maxValue)) return 0;
  int e = 0;
  std::frexp(static_cast<double>(maxValue), &e);  // maxValue in [2^(e-1), 2^e)
  return std::clamp(e - 16, kMinEnvironmentScaleLog2, kMaxEnvironmentScaleLog2);
}

std::uint32_t packRgb9e5(const float* rgb, int scaleLog2) {
  constexpr double kMax = 65408.0;  // 511 * 2^7: the format's largest value
  double c[3];
  double maxc = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double v = std::ldexp(static_cast<double>(sanitizeRadiance(rgb[k])), -scaleLog2);
    c[k] = std::min(v, kMax);
    maxc = std::max(maxc, c[k]);
  }
  if (!(maxc > 0.0)) return 0;
  int f = 0;
  std::frexp(maxc, &f);  // floor(log2 maxc) = f - 1
  int e = std::max(-16, f - 1) + 16;  // biased shared exponent, 0..31
  double step = std::ldexp(1.0, e - 24);
  if (std::lround(maxc / step) >= 512 && e < 31) {
    ++e;
    step *= 2.0;
  }
  std::uint32_t word = static_cast<std::uint32_t>(e) << 27;
  for (int k = 0; k < 3; ++k) {
    const long m = std::min(511L, std::lround(c[k] / step));
    word |= static_cast<std::uint32_t>(m) << (9 * k);
  }
  return word;
}

void unpackRgb9e5(std::uint32_t word, int scaleLog2, float* rgb) {
  const int e = static_cast<int>(word >> 27);
  for (int k = 0; k < 3; ++k) {
    const double m = static_cast<double>((word >> (9 * k)) & 0x1ffu);
    rgb[k] = static_cast<float>(std::ldexp(m, e - 24 + scaleLog2));
  }
}

Result<EncodedEnvironment> encodeEnvironment(const PolarMap& map, const EnvironmentImageData& meta,
                                             const EnvironmentEncodeOptions& options) {
  if (!validSize(options.width, options.height))
    return Error{"EnvironmentImage: size " + std::to_string(options.width) + "x" +
                 std::to_string(options.height) + " out of range"};
  int w = options.width, h = options.height;
  std::vector<float> rgb;
  for (;;) {
    resampleHemisphere(map, w, h, rgb);
    EncodedEnvironment out;
    Result<std::string> msg = serialise(meta, w, h, rgb, options.zstdLevel, &out.dataBytes);
    if (!msg) return Error{msg.error()};
    if (msg->size() <= options.maxBytes) {
      out.message = std::move(msg.value());
      out.width = w;
      out.height = h;
      return out;
    }
    if (w == 1 && h == 1)
      return Error{"EnvironmentImage: even 1x1 exceeds " + std::to_string(options.maxBytes) +
                   " bytes"};
    w = std::max(1, w / 2);
    h = std::max(1, h / 2);
  }
}

Result<std::string> encodeEnvironmentImage(const EnvironmentImageData& image, int zstdLevel) {
  if (!validSize(image.width, image.height) ||
      image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * image.height)
    return Error{"EnvironmentImage: image size out of range or not width x height"};
  return serialise(image, image.width, image.height, image.rgb, zstdLevel, nullptr);
}

const char* environmentRefusalName(EnvironmentRefusal r) {
  switch (r) {
    case EnvironmentRefusal::kNone: return "none";
    case EnvironmentRefusal::kMalformed: return "backdrop malformed";
    case EnvironmentRefusal::kOtherMajor: return "backdrop schema major version differs";
    case EnvironmentRefusal::kOversize: return "backdrop too large";
    case EnvironmentRefusal::kCorrupt: return "backdrop data corrupt";
    case EnvironmentRefusal::kNotFinite: return "backdrop not finite";
  }
  return "?";
}

Result<EnvironmentImageData> decodeEnvironment(std::span<const std::uint8_t> bytes,
                                               EnvironmentRefusal* why) {
  const auto refuse = [&](EnvironmentRefusal r, std::string what) -> Error {
    if (why) *why = r;
    return Error{"EnvironmentImage: " + std::move(what)};
  };
  if (why) *why = EnvironmentRefusal::kNone;
  if (bytes.size() > kMaxEnvironmentMessageBytes)
    return refuse(EnvironmentRefusal::kOversize, "message of " + std::to_string(bytes.size()) +
                                                     " bytes exceeds " +
                                                     std::to_string(kMaxEnvironmentMessageBytes));
  pb::EnvironmentImage msg;
  if (!msg.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return refuse(EnvironmentRefusal::kMalformed, "malformed protobuf");
  if (Status s = checkSchemaVersion(msg.schema_major(), "EnvironmentImage"); !s) {
    if (why) *why = msg.schema_major() == 0 ? EnvironmentRefusal::kMalformed
                                            : EnvironmentRefusal::kOtherMajor;
    return Error{s.error()};
  }
  if (!validStreamId(msg.stream_id()))
    return refuse(EnvironmentRefusal::kMalformed, "invalid stream id");
  if (msg.encoding() != pb::ENVIRONMENT_ENCODING_RGB9E5_ZSTD)
    return refuse(EnvironmentRefusal::kMalformed,
                  "unknown encoding " + std::to_string(static_cast<int>(msg.encoding())));
  if (msg.width() > static_cast<std::uint32_t>(kMaxEnvironmentSide) ||
      msg.height() > static_cast<std::uint32_t>(kMaxEnvironmentSide) ||
      !validSize(static_cast<int>(msg.width()), static_cast<int>(msg.height())))
    return refuse(EnvironmentRefusal::kOversize, "size " + std::to_string(msg.width()) + "x" +
                                                     std::to_string(msg.height()) +
                                                     " out of range");
  if (msg.scale_log2() < kMinEnvironmentScaleLog2 || msg.scale_log2() > kMaxEnvironmentScaleLog2)
    return refuse(EnvironmentRefusal::kNotFinite,
                  "scale_log2 " + std::to_string(msg.scale_log2()) + " out of range");
  const int width = static_cast<int>(msg.width()), height = static_cast<int>(msg.height());
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  const std::string& data = msg.data();
  // Sizes before any decompression: one zstd frame declaring exactly 4 * n bytes, nothing after.
  const unsigned long long declared = ZSTD_getFrameContentSize(data.data(), data.size());
  if (declared == ZSTD_CONTENTSIZE_ERROR || declared == ZSTD_CONTENTSIZE_UNKNOWN ||
      declared != 4 * n)
    return refuse(EnvironmentRefusal::kCorrupt, "data does not declare " +
                                                    std::to_string(4 * n) + " bytes");
  const std::size_t frame = ZSTD_findFrameCompressedSize(data.data(), data.size());
  if (ZSTD_isError(frame) || frame != data.size())
    return refuse(EnvironmentRefusal::kCorrupt, "data is not one zstd frame");
  std::vector<std::uint8_t> planes(4 * n);
  const std::size_t got = ZSTD_decompress(planes.data(), planes.size(), data.data(), data.size());
  if (ZSTD_isError(got) || got != planes.size())
    return refuse(EnvironmentRefusal::kCorrupt, "data does not decompress to its size");
  EnvironmentImageData out;
  out.streamId = msg.stream_id();
  out.sequence = msg.sequence();
  out.captureTimeNs = msg.capture_time_ns();
  out.width = width;
  out.height = height;
  out.rgb.resize(3 * n);
  for (std::size_t p = 0; p < n; ++p) {
    const std::uint32_t w = static_cast<std::uint32_t>(planes[p]) |
                            static_cast<std::uint32_t>(planes[n + p]) << 8 |
                            static_cast<std::uint32_t>(planes[2 * n + p]) << 16 |
                            static_cast<std::uint32_t>(planes[3 * n + p]) << 24;
    unpackRgb9e5(w, msg.scale_log2(), out.rgb.data() + 3 * p);
  }
  for (const float v : out.rgb)
    if (!isValidRadiance(v)) return refuse(EnvironmentRefusal::kNotFinite, "value not finite");
  return out;
}

}  // namespace ls::wire
