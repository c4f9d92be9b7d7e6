#include "ls/wire/frame.h"

#include "ls/core/ladder.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <limits>

#include <glm/geometric.hpp>

#include "lightstream/v1/lightstream.pb.h"
#include "ls/core/polar_map.h"
#include "ls/core/reference.h"
#include "ls/core/sanitize.h"
#include "ls/wire/quantize.h"

namespace ls::wire {
namespace {

namespace pb = lightstream::v1;

// Largest total power a frame may carry: per-light values times channel_scale stay finite floats.
constexpr double kMaxTotal = static_cast<double>(FLT_MAX) / 128.0;
constexpr double kMinChannelScale = 1.0 / 64.0;
constexpr double kMaxChannelScale = 64.0;

// The per-frame parameters that turn light codes into rgb.
struct Dequant {
  bool equal = true;
  ChromaRange r, g;
  double yEqual = 0.0;  // Equal: Phi_Y / N
  double yMax = 0.0;    // Unequal: largest light luminance
  glm::dvec3 scale{1.0};
};

std::size_t bytesPerLight(bool equal) { return equal ? kBytesPerLightEqual : kBytesPerLightUnequal; }

std::uint16_t readU16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

// rgb of packed light `index` (of the whole list) before channel_scale, in double.
glm::dvec3 dequantColour(const std::uint8_t* p, std::size_t index, const Dequant& q) {
  const glm::dvec2 c(chromaDecode(p[4], q.r, ditherOffset(index, 0)),
                     chromaDecode(p[5], q.g, ditherOffset(index, 1)));
  const double y =
      q.equal ? q.yEqual : logLumDecode(readU16(p + 6), q.yMax, ditherOffset(index, 2));
  return colourFromChromaticity(c, y);
}

// The core's sanitising rule (sanitize.h), in the double precision the encoder works in.
glm::dvec3 sanitizedRgb(const glm::vec3& c) { return sanitizeRadiance(glm::dvec3(c)); }

// Names in frames: printable ASCII, at most kMaxNameBytes.
bool printableName(std::string_view s) {
  return s.size() <= kMaxNameBytes &&
         std::all_of(s.begin(), s.end(), [](char c) { return c >= 0x20 && c <= 0x7e; });
}

// Free text in StreamInfo: at most kMaxTextBytes, no control characters (UTF-8 passes).
bool plainText(std::string_view s) {
  return s.size() <= kMaxTextBytes && std::none_of(s.begin(), s.end(), [](char c) {
           return static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
         });
}

// Untrusted values are refused (not repaired) where the sanitising rule calls them invalid.
bool finiteNonNegative(double v) { return isValidRadiance(v); }

Error fail(const std::string& what) { return Error{"LightFrame: " + what}; }

const std::vector<glm::dvec3>& errorNormals() {
  static const std::vector<glm::dvec3> normals = referenceNormals(kErrorNormalCount);
  return normals;
}

}  // namespace

std::vector<std::size_t> layerBoundaries(std::size_t n) {
  std::vector<std::size_t> ends = ladderEnds(n);
  if (ends.empty()) ends.push_back(0);  // a frame of no lights is one empty layer
  return ends;
}

int layersForLights(std::size_t n, std::size_t lights) {
  const std::vector<std::size_t> ends = layerBoundaries(n);
  for (std::size_t k = 0; k < ends.size(); ++k)
    if (ends[k] >= lights) return static_cast<int>(k) + 1;
  return static_cast<int>(ends.size());
}

Status checkSchemaVersion(std::uint32_t major, std::string_view what) {
  if (major == 0)
    return Error{std::string(what) + ": no schema version (not a lightstream message)"};
  if (major != kSchemaMajor)
    return Error{std::string(what) + ": lightstream wire schema major version " +
                 std::to_string(major) + " (this build reads " + std::to_string(kSchemaMajor) +
                 "); upgrade the older side"};
  return {};
}

namespace {

// The error normals as structure of arrays (vectorisable over the normals).
struct ErrorNormals {
  double x[kErrorNormalCount], y[kErrorNormalCount], z[kErrorNormalCount];
};
const ErrorNormals& errorNormalsSoa() {
  static const ErrorNormals soa = [] {
    ErrorNormals out{};
    const std::vector<glm::dvec3>& normals = errorNormals();
    for (std::size_t k = 0; k < kErrorNormalCount; ++k) {
      out.x[k] = normals[k].x;
      out.y[k] = normals[k].y;
      out.z[k] = normals[k].z;
    }
    return out;
  }();
  return soa;
}

// e[k] += Y_i max(0, n_k . d_i) over lights [i0, i1), per normal in the lights' order (the
// dot product as glm::dot sums it: (x x' + y y') + z z'). On x86 a clone for AVX (4 normals
// per instruction; AVX has no fused multiply-add, so every lane rounds as the scalar code)
// is picked at load time.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx", "default")))
#endif
void addIrradiance(const LightSet& lights, std::size_t i0, std::size_t i1,
                   double (&e)[kErrorNormalCount]) {
  const ErrorNormals& nm = errorNormalsSoa();
  for (std::size_t i = i0; i < i1; ++i) {
    const glm::dvec3 d(lights.direction[i]);
    const glm::dvec3 c = sanitizedRgb(lights.rgb[i]);
    const double y = luminance(c.x, c.y, c.z);
    for (std::size_t k = 0; k < kErrorNormalCount; ++k)
      e[k] += y * std::max(0.0, nm.x[k] * d.x + nm.y[k] * d.y + nm.z[k] * d.z);
  }
}

// relativeRmse of (Y, Y, Y) vectors: est[k] = scale a[k] against full[k] (no allocation).
double relativeRmseOf(const double (&a)[kErrorNormalCount], double scale,
                      const double (&full)[kErrorNormalCount]) {
  std::array<glm::dvec3, kErrorNormalCount> est, ref;
  for (std::size_t k = 0; k < kErrorNormalCount; ++k) {
    est[k] = glm::dvec3(a[k] * scale);
    ref[k] = glm::dvec3(full[k]);
  }
  return relativeRmse(est, ref);
}

// Layers a frame can have: layerBoundaries(kMaxLightCount) has 13 entries.
constexpr std::size_t kMaxLayers = 24;

}  // namespace

void layerErrors(const LightSet& lights, std::vector<float>& errors) {
  const std::size_t n = lights.size();
  // The error is on luminance, so partial sums of luminance suffice:
  // S_k(n) = Sum_{i < n_k} Y_i max(0, n.d_i), per normal
  std::size_t ends[kMaxLayers];
  std::size_t layers = 0;
  for (std::size_t end = kLadderFirst; end < n && layers + 1 < kMaxLayers; end *= kLadderRatio)
    ends[layers++] = end;
  ends[layers++] = n;
  double atEnd[kMaxLayers][kErrorNormalCount];
  double partial[kErrorNormalCount] = {};
  std::size_t i = 0;
  for (std::size_t l = 0; l < layers; ++l) {
    addIrradiance(lights, i, ends[l], partial);
    i = ends[l];
    std::copy(std::begin(partial), std::end(partial), atEnd[l]);
  }
  errors.resize(layers);
  for (std::size_t l = 0; l < layers; ++l) {
    // E_k = S_k * N / n_k against E_N
    const double scale =
        ends[l] > 0 ? static_cast<double>(n) / static_cast<double>(ends[l]) : 0.0;
    const double err = l + 1 == layers ? 0.0 : relativeRmseOf(atEnd[l], scale, atEnd[layers - 1]);
    errors[l] = std::isfinite(err) ? static_cast<float>(err) : 0.0f;
  }
}

std::vector<float> layerErrors(const LightSet& lights) {
  std::vector<float> errors;
  layerErrors(lights, errors);
  return errors;
}

void levelErrors(std::span<const LightSet* const> levels, std::vector<float>& errors) {
  errors.resize(levels.size());
  if (levels.empty()) return;
  // E(n) = Sum rgb_i max(0, n.d_i), on luminance
  double full[kErrorNormalCount] = {};
  addIrradiance(*levels.back(), 0, levels.back()->size(), full);
  for (std::size_t l = 0; l < levels.size(); ++l) {
    double e[kErrorNormalCount] = {};
    if (l + 1 < levels.size()) addIrradiance(*levels[l], 0, levels[l]->size(), e);
    const double err = l + 1 == levels.size() ? 0.0 : relativeRmseOf(e, 1.0, full);
    errors[l] = std::isfinite(err) ? static_cast<float>(err) : 0.0f;
  }
}

std::vector<float> levelErrors(const std::vector<const LightSet*>& levels) {
  std::vector<float> errors;
  levelErrors(std::span<const LightSet* const>(levels), errors);
  return errors;
}

// The reusable state of an encoder: the per-light work arrays, the packed codes, one LightFrame
// message (cleared, never destroyed: its strings and repeated fields keep their storage), the
// topics of the stream, the heartbeat and StreamInfo messages.
struct FrameEncoder::Impl {
  std::vector<glm::dvec3> rgb;
  std::vector<glm::dvec2> chroma;
  std::string packed;
  bool equal = true;
  std::size_t bpl = kBytesPerLightEqual;
  pb::LightFrame msg;
  std::vector<std::size_t> ends;
  std::vector<float> errors;
  std::string topicStream;  // the stream id the topics below are for
  std::vector<std::string> layerTopics, levelTopics;
  pb::Heartbeat heartbeat;
  pb::StreamInfo info;
  std::string heartbeatBytes, infoBytes;

  const std::string& layerTopic(const std::string& stream, int l) { return topic(stream, l, false); }
  const std::string& levelTopic(const std::string& stream, int l) { return topic(stream, l, true); }
  const std::string& topic(const std::string& stream, int l, bool level) {
    if (stream != topicStream) {
      topicStream = stream;
      layerTopics.clear();
      levelTopics.clear();
    }
    std::vector<std::string>& topics = level ? levelTopics : layerTopics;
    while (topics.size() <= static_cast<std::size_t>(l)) {
      const int k = static_cast<int>(topics.size());
      topics.push_back(level ? topicForLevel(stream, k) : topicForLayer(stream, k));
    }
    return topics[static_cast<std::size_t>(l)];
  }
};

namespace {

// A message into a reused buffer: the bytes SerializeAsString gives. A buffer that must grow
// gets half again as much (at least 256 bytes), so a list switching from 6 to 8 bytes per
// light (Equal -> Unequal) or a varint growing by a byte does not allocate again.
void serializeInto(const google::protobuf::MessageLite& msg, std::string& out) {
  const std::size_t size = msg.ByteSizeLong();
  if (out.capacity() < size || out.capacity() < 256) out.reserve(std::max<std::size_t>(256, size + size / 2));
  out.resize(size);
  msg.SerializeWithCachedSizesToArray(reinterpret_cast<std::uint8_t*>(out.data()));
}

void setSh(pb::LightFrame& msg, const std::optional<ShCoefficients>& sh) {
  if (!sh) return;
  const ShHalves h = shEncode(*sh);
  char bytes[kShBytes];
  for (std::size_t k = 0; k < kShValues; ++k) {
    bytes[2 * k] = static_cast<char>(h.half[k] & 0xff);
    bytes[2 * k + 1] = static_cast<char>(h.half[k] >> 8);
  }
  msg.mutable_sh_half()->assign(bytes, kShBytes);  // (set_ with a pointer makes a temporary)
  msg.set_sh_scale(h.scale);
}

// A list packed once into the encoder: the per-light codes (w.packed) and every message field
// its layers (or the level) share in w.msg (cleared first); layer, counts, lights, errors not
// yet set.
Status pack(const LightSet& lights, const FrameMeta& meta, const char* what,
            FrameEncoder::Impl& w) {
  if (!validStreamId(meta.streamId))
    return Error{std::string(what) + ": invalid stream id '" + meta.streamId + "'"};
  if (lights.size() > kMaxLightCount)
    return Error{std::string(what) + ": " + std::to_string(lights.size()) + " lights (at most " +
                 std::to_string(kMaxLightCount) + ")"};
  if (!printableName(meta.filter))
    return Error{std::string(what) + ": filter name too long or not printable ASCII"};
  const std::size_t n = lights.size();

  // Totals and luminance spread decide the encoding
  glm::dvec3 total(0.0);
  double yMin = std::numeric_limits<double>::infinity();
  double yMax = 0.0;
  std::vector<glm::dvec3>& rgb = w.rgb;
  rgb.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    rgb[i] = sanitizedRgb(lights.rgb[i]);
    total += rgb[i];
    const double y = luminance(rgb[i].x, rgb[i].y, rgb[i].z);
    yMin = std::min(yMin, y);
    yMax = std::max(yMax, y);
  }
  for (int k = 0; k < 3; ++k)
    if (total[k] > kMaxTotal) return Error{std::string(what) + ": total power too large"};
  // The total travels as float: everything the decoder derives from it uses the float value
  total = glm::dvec3(glm::vec3(total));
  const double yTotal = luminance(total.x, total.y, total.z);
  const double yMean = n > 0 ? yTotal / static_cast<double>(n) : 0.0;
  bool equal = meta.encoding == LightEncoding::Equal;
  if (meta.encoding == LightEncoding::Auto)
    equal = n == 0 || yMax - yMin <= kEqualLuminanceTolerance * yMean;

  Dequant q;
  q.equal = equal;
  q.yEqual = yMean;
  q.yMax = static_cast<double>(static_cast<float>(yMax));
  // Chromaticity ranges of this frame
  std::vector<glm::dvec2>& chroma = w.chroma;
  chroma.resize(n);
  glm::dvec2 lo(1.0), hi(0.0);
  for (std::size_t i = 0; i < n; ++i) {
    chroma[i] = chromaticity(rgb[i]);
    lo = glm::min(lo, chroma[i]);
    hi = glm::max(hi, chroma[i]);
  }
  if (n == 0) lo = hi = glm::dvec2(1.0 / 3.0);
  // Float bounds that enclose the double ones
  auto floatDown = [](double v) { return std::nextafter(static_cast<float>(v), -1.0f); };
  auto floatUp = [](double v) { return std::nextafter(static_cast<float>(v), 2.0f); };
  q.r = {std::max(0.0f, floatDown(lo.x)), std::min(1.0f, floatUp(hi.x))};
  q.g = {std::max(0.0f, floatDown(lo.y)), std::min(1.0f, floatUp(hi.y))};

  // Pack every light
  w.equal = equal;
  w.bpl = bytesPerLight(equal);
  std::string& packed = w.packed;
  packed.reserve(n * kBytesPerLightUnequal);  // either encoding fits without growing again
  packed.resize(n * w.bpl);
  auto* out = reinterpret_cast<std::uint8_t*>(packed.data());
  const auto put16 = [](std::uint8_t* p, std::uint16_t v) {
    p[0] = static_cast<std::uint8_t>(v & 0xff);
    p[1] = static_cast<std::uint8_t>(v >> 8);
  };
  for (std::size_t i = 0; i < n; ++i, out += w.bpl) {
    const OctCode oc = octEncode(lights.direction[i]);
    put16(out, oc.u);
    put16(out + 2, oc.v);
    out[4] = chromaEncode(chroma[i].x, q.r, ditherOffset(i, 0));
    out[5] = chromaEncode(chroma[i].y, q.g, ditherOffset(i, 1));
    if (!equal)
      put16(out + 6, logLumEncode(luminance(rgb[i].x, rgb[i].y, rgb[i].z), q.yMax,
                                  ditherOffset(i, 2)));
  }
  // Channel scale: the decoded whole list sums to the transmitted total
  glm::dvec3 decodedSum(0.0);
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(packed.data());
  for (std::size_t i = 0; i < n; ++i) decodedSum += dequantColour(bytes + i * w.bpl, i, q);
  glm::vec3 scale(1.0f);
  for (int k = 0; k < 3; ++k)
    if (decodedSum[k] > 0.0 && total[k] > 0.0)
      scale[k] = static_cast<float>(
          std::clamp(total[k] / decodedSum[k], kMinChannelScale, kMaxChannelScale));

  pb::LightFrame& msg = w.msg;
  msg.Clear();  // keeps the storage of its strings and repeated fields
  msg.mutable_lights()->reserve(n * kBytesPerLightUnequal);
  msg.set_schema_major(kSchemaMajor);
  msg.set_schema_minor(kSchemaMinor);
  msg.set_stream_id(meta.streamId);
  msg.set_sequence(meta.sequence);
  msg.set_capture_time_ns(meta.captureTimeNs);
  msg.set_publish_time_ns(meta.publishTimeNs);
  for (int k = 0; k < 3; ++k) msg.add_total_rgb(static_cast<float>(total[k]));
  msg.set_light_count(static_cast<std::uint32_t>(n));
  msg.set_encoding(equal ? pb::LIGHT_ENCODING_OCT16_CHROMA8
                         : pb::LIGHT_ENCODING_OCT16_CHROMA8_LOGLUM16);
  for (const float v : {q.r.lo, q.r.hi, q.g.lo, q.g.hi}) msg.add_chroma_bounds(v);
  for (int k = 0; k < 3; ++k) msg.add_channel_scale(scale[k]);
  msg.set_max_luminance(equal ? 0.0f : static_cast<float>(q.yMax));
  return {};
}

}  // namespace

FrameEncoder::FrameEncoder() : impl_(std::make_unique<Impl>()) {}
FrameEncoder::~FrameEncoder() = default;
FrameEncoder::FrameEncoder(FrameEncoder&&) noexcept = default;
FrameEncoder& FrameEncoder::operator=(FrameEncoder&&) noexcept = default;

Status FrameEncoder::encodeFrame(const LightSet& lights, const FrameMeta& meta,
                                 std::vector<EncodedLayer>& out) {
  Impl& w = *impl_;
  if (Status s = pack(lights, meta, "encodeFrame", w); !s) return s;
  std::vector<std::size_t>& ends = w.ends;
  ends.clear();
  ladderEnds(lights.size(), ends);
  if (ends.empty()) ends.push_back(0);  // no lights: one empty layer
  layerErrors(lights, w.errors);
  out.resize(ends.size());
  pb::LightFrame& msg = w.msg;
  msg.set_layer_count(static_cast<std::uint32_t>(ends.size()));
  std::size_t first = 0;
  for (std::size_t l = 0; l < ends.size(); ++l) {
    msg.set_layer(static_cast<std::uint32_t>(l));
    msg.set_first_light(static_cast<std::uint32_t>(first));
    msg.set_layer_light_count(static_cast<std::uint32_t>(ends[l] - first));
    msg.mutable_lights()->assign(w.packed.data() + first * w.bpl, (ends[l] - first) * w.bpl);
    // Frame-wide fields a subscriber needs once, in layer 0 only (without layer 0 no later
    // layer is usable): the frame rate, the filter, the layer errors and the SH ambient
    if (l == 0) {
      msg.set_fps(meta.fps);
      msg.set_filter(meta.filter);
      msg.set_filter_delay_ms(meta.filterDelayMs);
      for (const float e : w.errors) msg.add_layer_error(e);
      setSh(msg, meta.sh);
    } else if (l == 1) {
      msg.clear_fps();
      msg.clear_filter();
      msg.clear_filter_delay_ms();
      msg.clear_layer_error();
      msg.clear_sh_half();
      msg.clear_sh_scale();
    }
    EncodedLayer& layer = out[l];
    layer.layer = static_cast<int>(l);
    layer.level = false;
    layer.topic = w.layerTopic(meta.streamId, layer.layer);
    serializeInto(msg, layer.bytes);
    first = ends[l];
  }
  return {};
}

Status FrameEncoder::encodeLevel(const LightSet& lights, int level, std::size_t streamLightCount,
                                 float error, const FrameMeta& meta, EncodedLayer& out,
                                 std::span<const float> extents) {
  Impl& w = *impl_;
  if (!extents.empty() && extents.size() != lights.size())
    return Error{"encodeLevel: " + std::to_string(extents.size()) + " extents for " +
                 std::to_string(lights.size()) + " lights"};
  if (streamLightCount > kMaxLightCount)
    return Error{"encodeLevel: stream of " + std::to_string(streamLightCount) +
                 " lights (at most " + std::to_string(kMaxLightCount) + ")"};
  std::vector<std::size_t>& ends = w.ends;
  ends.clear();
  ladderEnds(streamLightCount, ends);
  if (ends.empty()) ends.push_back(0);
  if (level < 0 || static_cast<std::size_t>(level) >= ends.size() ||
      ends[static_cast<std::size_t>(level)] != lights.size())
    return Error{"encodeLevel: level " + std::to_string(level) + " of " +
                 std::to_string(lights.size()) + " lights does not fit a stream of " +
                 std::to_string(streamLightCount) + " lights"};
  if (Status s = pack(lights, meta, "encodeLevel", w); !s) return s;
  pb::LightFrame& msg = w.msg;
  msg.set_list(pb::LIGHT_LIST_LEVEL);
  msg.set_stream_light_count(static_cast<std::uint32_t>(streamLightCount));
  msg.set_layer(static_cast<std::uint32_t>(level));
  msg.set_layer_count(static_cast<std::uint32_t>(ends.size()));
  msg.set_first_light(0);
  msg.set_layer_light_count(static_cast<std::uint32_t>(lights.size()));
  msg.set_lights(w.packed);
  msg.set_fps(meta.fps);
  msg.set_filter(meta.filter);
  msg.set_filter_delay_ms(meta.filterDelayMs);
  msg.add_layer_error(std::isfinite(error) && error >= 0.0f ? error : 0.0f);
  setSh(msg, meta.sh);
  if (!extents.empty()) {
    std::string& e = *msg.mutable_light_extent();
    e.resize(extents.size());
    for (std::size_t i = 0; i < extents.size(); ++i)
      e[i] = static_cast<char>(extentEncode(extents[i]));
  }
  out.layer = level;
  out.level = true;
  out.topic = w.levelTopic(meta.streamId, level);
  serializeInto(msg, out.bytes);
  return {};
}

const std::string& FrameEncoder::encodeHeartbeat(std::string_view streamId,
                                                 std::uint64_t sequence,
                                                 std::uint64_t publishTimeNs) {
  Impl& w = *impl_;
  pb::Heartbeat& msg = w.heartbeat;
  msg.set_schema_major(kSchemaMajor);
  msg.set_schema_minor(kSchemaMinor);
  msg.mutable_stream_id()->assign(streamId.data(), streamId.size());
  msg.set_sequence(sequence);
  msg.set_publish_time_ns(publishTimeNs);
  serializeInto(msg, w.heartbeatBytes);
  return w.heartbeatBytes;
}

const std::string& FrameEncoder::encodeStreamInfo(const StreamInfoData& info) {
  Impl& w = *impl_;
  pb::StreamInfo& msg = w.info;
  msg.Clear();
  msg.set_schema_major(kSchemaMajor);
  msg.set_schema_minor(kSchemaMinor);
  msg.set_stream_id(info.streamId);
  msg.set_source(info.source);
  msg.set_calibration(info.calibration);
  msg.set_polar_width(static_cast<std::uint32_t>(std::max(0, info.polarWidth)));
  msg.set_polar_height(static_cast<std::uint32_t>(std::max(0, info.polarHeight)));
  msg.set_pattern(info.pattern);
  msg.set_method(info.method);
  msg.set_light_count(static_cast<std::uint32_t>(info.lightCount));
  for (const std::size_t b : info.layerBoundaries)
    msg.add_layer_boundaries(static_cast<std::uint32_t>(b));
  msg.set_server_version(info.serverVersion);
  msg.set_fps(info.fps);
  msg.set_filter(info.filter);
  msg.set_wall_clock_offset_ns(info.wallClockOffsetNs);
  for (const std::size_t c : info.levels) msg.add_level_counts(static_cast<std::uint32_t>(c));
  for (const float e : info.levelError) msg.add_level_error(e);
  msg.set_level_weighting(info.levelWeighting);
  serializeInto(msg, w.infoBytes);
  return w.infoBytes;
}

Result<std::vector<EncodedLayer>> encodeFrame(const LightSet& lights, const FrameMeta& meta) {
  FrameEncoder encoder;
  std::vector<EncodedLayer> out;
  if (Status s = encoder.encodeFrame(lights, meta, out); !s) return Error{s.error()};
  return out;
}

Result<EncodedLayer> encodeLevel(const LightSet& lights, int level, std::size_t streamLightCount,
                                 float error, const FrameMeta& meta,
                                 std::span<const float> extents) {
  FrameEncoder encoder;
  EncodedLayer out;
  if (Status s = encoder.encodeLevel(lights, level, streamLightCount, error, meta, out, extents); !s)
    return Error{s.error()};
  return out;
}

Result<DecodedLayer> decodeLayer(std::string_view bytes) {
  return decodeLayer(std::span<const std::uint8_t>(
      reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
}

Result<DecodedLayer> decodeLayer(std::span<const std::uint8_t> bytes) {
  if (bytes.size() > kMaxMessageBytes)
    return fail(std::to_string(bytes.size()) + " bytes, more than the limit of " +
                std::to_string(kMaxMessageBytes));
  pb::LightFrame msg;
  if (!msg.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return fail("malformed protobuf (" + std::to_string(bytes.size()) + " bytes)");
  if (Status s = checkSchemaVersion(msg.schema_major(), "LightFrame"); !s) return Error{s.error()};
  if (!validStreamId(msg.stream_id())) return fail("invalid stream id");
  if (!printableName(msg.filter())) return fail("filter name too long or not printable ASCII");
  const bool equal = msg.encoding() == pb::LIGHT_ENCODING_OCT16_CHROMA8;
  if (!equal && msg.encoding() != pb::LIGHT_ENCODING_OCT16_CHROMA8_LOGLUM16)
    return fail("unknown light encoding " + std::to_string(msg.encoding()));

  if (msg.list() != pb::LIGHT_LIST_LAYER && msg.list() != pb::LIGHT_LIST_LEVEL)
    return fail("unknown list kind " + std::to_string(msg.list()));
  const bool isLevel = msg.list() == pb::LIGHT_LIST_LEVEL;

  // Counts and indices against the layer boundaries of N (a level: of the stream's N)
  const std::size_t n = msg.light_count();
  if (n > kMaxLightCount)
    return fail("light count " + std::to_string(n) + " above the limit of " +
                std::to_string(kMaxLightCount));
  const std::size_t streamN = isLevel ? msg.stream_light_count() : n;
  if (!isLevel && msg.stream_light_count() != 0) return fail("stream light count in a layer");
  if (streamN > kMaxLightCount)
    return fail("stream light count " + std::to_string(streamN) + " above the limit of " +
                std::to_string(kMaxLightCount));
  const std::vector<std::size_t> ends = layerBoundaries(streamN);
  const char* unit = isLevel ? "level" : "layer";
  if (msg.layer_count() != ends.size())
    return fail(std::string(unit) + " count " + std::to_string(msg.layer_count()) +
                ", expected " + std::to_string(ends.size()) + " for " + std::to_string(streamN) +
                " lights");
  if (msg.layer() >= ends.size())
    return fail(std::string(unit) + " " + std::to_string(msg.layer()) + " of " +
                std::to_string(ends.size()));
  const std::size_t layer = msg.layer();
  const std::size_t first = layer == 0 || isLevel ? 0 : ends[layer - 1];
  const std::size_t count = ends[layer] - first;
  if (isLevel && n != count)
    return fail("level " + std::to_string(layer) + " of " + std::to_string(n) +
                " lights, expected " + std::to_string(count));
  if (msg.first_light() != first || msg.layer_light_count() != count)
    return fail(std::string(unit) + " " + std::to_string(layer) + " holds lights [" +
                std::to_string(msg.first_light()) + ", +" +
                std::to_string(msg.layer_light_count()) + "), expected [" +
                std::to_string(first) + ", +" + std::to_string(count) + ")");
  const std::size_t bpl = bytesPerLight(equal);
  if (msg.lights().size() != count * bpl)
    return fail("lights field of " + std::to_string(msg.lights().size()) + " bytes, expected " +
                std::to_string(count * bpl) + " for " + std::to_string(count) + " lights");
  // 1.5: a level's extents, one byte per light, or none
  const std::size_t extentBytes = msg.light_extent().size();
  if (extentBytes != 0 && (!isLevel || extentBytes != count))
    return fail(std::string(kExtentSizeError) + std::to_string(extentBytes) + " bytes, expected " +
                (isLevel ? "0 or " + std::to_string(count) : std::string("0 in a layer")));

  // Frame values
  if (!std::isfinite(msg.fps()) || msg.fps() < 0.0f) return fail("fps not finite and >= 0");
  if (!std::isfinite(msg.filter_delay_ms())) return fail("filter delay not finite");
  if (msg.total_rgb_size() != 3) return fail("total_rgb needs 3 values");
  glm::dvec3 total;
  for (int k = 0; k < 3; ++k) {
    total[k] = msg.total_rgb(k);
    if (!finiteNonNegative(total[k]) || total[k] > kMaxTotal)
      return fail("total_rgb not finite, >= 0 and <= " + std::to_string(kMaxTotal));
  }
  if (msg.chroma_bounds_size() != 4) return fail("chroma_bounds needs 4 values");
  for (int k = 0; k < 4; ++k) {
    const float v = msg.chroma_bounds(k);
    if (!(v >= 0.0f && v <= 1.0f)) return fail("chroma bound outside [0, 1]");
  }
  if (msg.chroma_bounds(0) > msg.chroma_bounds(1) || msg.chroma_bounds(2) > msg.chroma_bounds(3))
    return fail("chroma bounds lo > hi");
  if (msg.channel_scale_size() != 3) return fail("channel_scale needs 3 values");
  Dequant q;
  for (int k = 0; k < 3; ++k) {
    const float s = msg.channel_scale(k);
    if (!(s >= kMinChannelScale && s <= kMaxChannelScale))
      return fail("channel scale outside [1/64, 64]");
    q.scale[k] = s;
  }
  const float yMax = msg.max_luminance();
  if (!equal && !(finiteNonNegative(yMax) && yMax <= kMaxTotal))
    return fail("max luminance not finite and >= 0");
  const auto errorCount = static_cast<std::size_t>(msg.layer_error_size());
  if (isLevel && errorCount > 1) return fail("layer_error of a level holds one value");
  if (!isLevel && errorCount != ends.size() && !(layer > 0 && errorCount == 0))
    return fail("layer_error needs one value per layer (optional after layer 0)");
  for (const float e : msg.layer_error())
    if (!finiteNonNegative(e)) return fail("layer error not finite and >= 0");
  // SH ambient: absent, or 27 finite halves and a power-of-two scale, in layer 0 or a level
  std::optional<ShCoefficients> sh;
  if (!msg.sh_half().empty() || msg.sh_scale() != 0.0f) {
    if (!isLevel && layer != 0) return fail("SH ambient outside layer 0");
    if (msg.sh_half().size() != kShBytes)
      return fail("sh_half of " + std::to_string(msg.sh_half().size()) + " bytes, expected " +
                  std::to_string(kShBytes));
    ShHalves h;
    const auto* sp = reinterpret_cast<const std::uint8_t*>(msg.sh_half().data());
    for (std::size_t k = 0; k < kShValues; ++k) h.half[k] = readU16(sp + 2 * k);
    h.scale = msg.sh_scale();
    sh = shDecode(h);
    if (!sh) return fail("SH ambient not finite (or its scale not a power of two)");
  }

  q.equal = equal;
  q.r = {msg.chroma_bounds(0), msg.chroma_bounds(1)};
  q.g = {msg.chroma_bounds(2), msg.chroma_bounds(3)};
  q.yEqual = n > 0 ? luminance(total.x, total.y, total.z) / static_cast<double>(n) : 0.0;
  q.yMax = yMax;

  DecodedLayer out;
  out.meta.streamId = msg.stream_id();
  out.meta.sequence = msg.sequence();
  out.meta.captureTimeNs = msg.capture_time_ns();
  out.meta.publishTimeNs = msg.publish_time_ns();
  out.meta.fps = msg.fps();
  out.meta.filter = msg.filter();
  out.meta.filterDelayMs = msg.filter_delay_ms();
  out.meta.encoding = equal ? LightEncoding::Equal : LightEncoding::Unequal;
  out.schemaMinor = msg.schema_minor();
  out.lightCount = n;
  out.layer = static_cast<int>(layer);
  out.layerCount = static_cast<int>(ends.size());
  out.firstLight = first;
  out.totalRgb = total;
  out.layerError.assign(msg.layer_error().begin(), msg.layer_error().end());
  out.isLevel = isLevel;
  out.streamLightCount = isLevel ? streamN : 0;
  out.meta.sh = sh;

  // Lights: direction codes in range, values finite
  const auto* p = reinterpret_cast<const std::uint8_t*>(msg.lights().data());
  out.lights.reserve(count);
  for (std::size_t i = 0; i < count; ++i, p += bpl) {
    const OctCode oc{readU16(p), readU16(p + 2)};
    if (oc.u > kOctMaxCode || oc.v > kOctMaxCode)
      return fail("light " + std::to_string(first + i) + ": invalid direction code");
    const glm::vec3 c(q.scale * dequantColour(p, first + i, q));
    if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z))
      return fail("light " + std::to_string(first + i) + ": colour not finite");
    out.lights.push(octDecode(oc), c);
  }
  if (extentBytes != 0) {
    const auto* e = reinterpret_cast<const std::uint8_t*>(msg.light_extent().data());
    out.extents.resize(extentBytes);
    for (std::size_t i = 0; i < extentBytes; ++i) out.extents[i] = extentDecode(e[i]);
  }
  return out;
}

std::string encodeStreamInfo(const StreamInfoData& info) {
  return FrameEncoder().encodeStreamInfo(info);
}

Result<StreamInfoData> decodeStreamInfo(std::span<const std::uint8_t> bytes) {
  if (bytes.size() > kMaxMessageBytes) return Error{"StreamInfo: message too large"};
  pb::StreamInfo msg;
  if (!msg.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return Error{"StreamInfo: malformed protobuf"};
  if (Status s = checkSchemaVersion(msg.schema_major(), "StreamInfo"); !s) return Error{s.error()};
  if (!validStreamId(msg.stream_id())) return Error{"StreamInfo: invalid stream id"};
  if (msg.light_count() > kMaxLightCount) return Error{"StreamInfo: light count above limit"};
  if (msg.polar_width() > 1u << 16 || msg.polar_height() > 1u << 16)
    return Error{"StreamInfo: polar size above 65536"};
  if (!std::isfinite(msg.fps()) || msg.fps() < 0.0f) return Error{"StreamInfo: fps not finite"};
  for (const std::string* text : {&msg.source(), &msg.calibration(), &msg.pattern(), &msg.method(),
                                  &msg.server_version(), &msg.filter(), &msg.level_weighting()})
    if (!plainText(*text)) return Error{"StreamInfo: text field too long or with control characters"};
  StreamInfoData info;
  info.streamId = msg.stream_id();
  info.source = msg.source();
  info.calibration = msg.calibration();
  info.polarWidth = static_cast<int>(msg.polar_width());
  info.polarHeight = static_cast<int>(msg.polar_height());
  info.pattern = msg.pattern();
  info.method = msg.method();
  info.lightCount = msg.light_count();
  info.layerBoundaries.assign(msg.layer_boundaries().begin(), msg.layer_boundaries().end());
  // Layers, levels or both (1.1 streams: layers only), each cut at layerBoundaries(N)
  const std::vector<std::size_t> ends = layerBoundaries(info.lightCount);
  info.levels.assign(msg.level_counts().begin(), msg.level_counts().end());
  if (!info.layerBoundaries.empty() && info.layerBoundaries != ends)
    return Error{"StreamInfo: layer boundaries do not match the light count"};
  if (!info.levels.empty() && info.levels != ends)
    return Error{"StreamInfo: level light counts do not match the light count"};
  if (info.layerBoundaries.empty() && info.levels.empty())
    return Error{"StreamInfo: neither layers nor levels"};
  if (msg.level_error_size() != 0 &&
      static_cast<std::size_t>(msg.level_error_size()) != info.levels.size())
    return Error{"StreamInfo: level_error needs one value per level"};
  for (const float e : msg.level_error())
    if (!finiteNonNegative(e)) return Error{"StreamInfo: level error not finite and >= 0"};
  info.levelError.assign(msg.level_error().begin(), msg.level_error().end());
  info.levelWeighting = msg.level_weighting();
  info.serverVersion = msg.server_version();
  info.fps = msg.fps();
  info.filter = msg.filter();
  info.wallClockOffsetNs = msg.wall_clock_offset_ns();
  return info;
}

std::string encodeHeartbeat(const HeartbeatData& hb) {
  return FrameEncoder().encodeHeartbeat(hb.streamId, hb.sequence, hb.publishTimeNs);
}

Result<HeartbeatData> decodeHeartbeat(std::span<const std::uint8_t> bytes) {
  if (bytes.size() > kMaxMessageBytes) return Error{"Heartbeat: message too large"};
  pb::Heartbeat msg;
  if (!msg.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return Error{"Heartbeat: malformed protobuf"};
  if (Status s = checkSchemaVersion(msg.schema_major(), "Heartbeat"); !s) return Error{s.error()};
  if (!validStreamId(msg.stream_id())) return Error{"Heartbeat: invalid stream id"};
  return HeartbeatData{msg.stream_id(), msg.sequence(), msg.publish_time_ns()};
}

std::string encodeStats(const StatsData& stats) {
  pb::Stats msg;
  msg.set_schema_major(kSchemaMajor);
  msg.set_schema_minor(kSchemaMinor);
  msg.set_stream_id(stats.streamId);
  msg.set_sequence(stats.sequence);
  msg.set_publish_time_ns(stats.publishTimeNs);
  msg.set_frames_published(stats.framesPublished);
  msg.set_frames_skipped(stats.framesSkipped);
  msg.set_bytes_published(stats.bytesPublished);
  msg.set_messages_dropped(stats.messagesDropped);
  msg.set_window_frames(stats.windowFrames);
  msg.set_auth_refused(stats.authRefused);
  msg.set_subscriptions_refused(stats.subscriptionsRefused);
  msg.set_single_channel_frames(stats.singleChannelFrames);
  if (stats.demandReported) {
    msg.set_demand_reported(true);
    msg.set_layers_computed(stats.layersComputed);
    for (std::uint32_t n : stats.levelsComputed) msg.add_levels_computed(n);
  }
  msg.set_capture_to_publish_p50_us(stats.captureToPublishP50Us);
  msg.set_capture_to_publish_p99_us(stats.captureToPublishP99Us);
  msg.set_fps(stats.fps);
  msg.set_frame_time_us(stats.frameTimeUs);
  for (const StageTimingData& st : stats.stages) {
    pb::StageTiming* t = msg.add_stages();
    t->set_name(st.name);
    t->set_median_us(st.medianUs);
    t->set_p99_us(st.p99Us);
  }
  return msg.SerializeAsString();
}

std::string describeStats(const StatsData& s) {
  char head[256];
  std::snprintf(head, sizeof head,
                "seq %llu fps %.1f (%llu frames), published %llu, skipped %llu, dropped %llu, "
                "%llu bytes, refused: %llu CURVE %llu subscriptions",
                static_cast<unsigned long long>(s.sequence), static_cast<double>(s.fps),
                static_cast<unsigned long long>(s.windowFrames),
                static_cast<unsigned long long>(s.framesPublished),
                static_cast<unsigned long long>(s.framesSkipped),
                static_cast<unsigned long long>(s.messagesDropped),
                static_cast<unsigned long long>(s.bytesPublished),
                static_cast<unsigned long long>(s.authRefused),
                static_cast<unsigned long long>(s.subscriptionsRefused));
  std::string out = head;
  if (s.singleChannelFrames > 0) {
    out += ", single-channel hot region in " + std::to_string(s.singleChannelFrames) + " frames";
  }
  if (s.demandReported) {
    std::string what;
    if (s.layersComputed) what = "layers";
    if (!s.levelsComputed.empty()) {
      what += what.empty() ? "levels" : ", levels";
      for (std::uint32_t n : s.levelsComputed) what += " " + std::to_string(n);
    }
    out += "; computed: " + (what.empty() ? std::string("nothing") : what);
  }
  char frame[48];
  std::snprintf(frame, sizeof frame, "; frame %.0f us", s.frameTimeUs);
  out += frame;
  if (s.captureToPublishP50Us > 0.0 || s.captureToPublishP99Us > 0.0) {
    char latency[80];
    std::snprintf(latency, sizeof latency, "; capture->publish p50/p99 us %.0f/%.0f",
                  s.captureToPublishP50Us, s.captureToPublishP99Us);
    out += latency;
  }
  if (!s.stages.empty()) out += "; median/p99 us:";
  for (std::size_t k = 0; k < s.stages.size(); ++k) {
    char stage[64];
    std::snprintf(stage, sizeof stage, " %.0f/%.0f", s.stages[k].medianUs, s.stages[k].p99Us);
    out += (k > 0 ? ", " : " ") + s.stages[k].name + stage;
  }
  return out;
}

Result<StatsData> decodeStats(std::span<const std::uint8_t> bytes) {
  if (bytes.size() > kMaxMessageBytes) return Error{"Stats: message too large"};
  pb::Stats msg;
  if (!msg.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    return Error{"Stats: malformed protobuf"};
  if (Status s = checkSchemaVersion(msg.schema_major(), "Stats"); !s) return Error{s.error()};
  if (!validStreamId(msg.stream_id())) return Error{"Stats: invalid stream id"};
  if (static_cast<std::size_t>(msg.stages_size()) > kMaxStages) return Error{"Stats: too many stages"};
  if (static_cast<std::size_t>(msg.levels_computed_size()) > kMaxStages)
    return Error{"Stats: too many computed levels"};
  const auto finiteNonNegative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!finiteNonNegative(msg.fps()) || !finiteNonNegative(msg.frame_time_us()))
    return Error{"Stats: fps or frame time not finite"};
  if (!finiteNonNegative(msg.capture_to_publish_p50_us()) ||
      !finiteNonNegative(msg.capture_to_publish_p99_us()))
    return Error{"Stats: capture-to-publish latency not finite"};
  StatsData out;
  out.streamId = msg.stream_id();
  out.sequence = msg.sequence();
  out.publishTimeNs = msg.publish_time_ns();
  out.framesPublished = msg.frames_published();
  out.framesSkipped = msg.frames_skipped();
  out.bytesPublished = msg.bytes_published();
  out.messagesDropped = msg.messages_dropped();
  out.windowFrames = msg.window_frames();
  out.authRefused = msg.auth_refused();
  out.subscriptionsRefused = msg.subscriptions_refused();
  out.singleChannelFrames = msg.single_channel_frames();
  out.demandReported = msg.demand_reported();
  out.layersComputed = msg.layers_computed();
  out.levelsComputed.assign(msg.levels_computed().begin(), msg.levels_computed().end());
  out.captureToPublishP50Us = msg.capture_to_publish_p50_us();
  out.captureToPublishP99Us = msg.capture_to_publish_p99_us();
  out.fps = msg.fps();
  out.frameTimeUs = msg.frame_time_us();
  for (const pb::StageTiming& t : msg.stages()) {
    if (t.name().size() > kMaxNameBytes || !plainText(t.name()))
      return Error{"Stats: stage name too long or with control characters"};
    if (!finiteNonNegative(t.median_us()) || !finiteNonNegative(t.p99_us()))
      return Error{"Stats: stage time not finite"};
    out.stages.push_back({t.name(), t.median_us(), t.p99_us()});
  }
  return out;
}

}  // namespace ls::wire
