#pragma once
// LightSet <-> LightFrame messages: progressive layers, topics, validation of untrusted bytes.
//
// A frame of N ordered lights is cut into layers at layerBoundaries(N) (8, 24, 72, 216, 648,
// 1944, ... x3, clipped to N); each layer is one LightFrame message on its own topic
// "ls1/<stream>/layer/<k>/", so a subscriber that does not subscribe to a layer never receives
// its bytes. Layers 0..k hold exactly the first n_k lights; scaled by N / n_k they are
// LightSet::prefix(n_k) of the decoded list.
//
// Light levels (schema 1.2): a level k is the complete list of n_k lights (the same cuts), e.g.
// the first n_k sampled positions each carrying the power of its own cell. Each level is one
// self-contained LightFrame message on "ls1/<stream>/level/<k>/" (encodeLevel); levels are not
// prefixes of each other, so a subscriber takes exactly one. Layer 0 and every level message
// also carry the frame's SH L2 ambient as 27 half floats.
#include <array>
#include <cstddef>
#include <memory>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/result.h"
#include "ls/wire/topic.h"

namespace ls::wire {

inline constexpr std::uint32_t kSchemaMajor = 1;
/// 1.1: Stats fps, drops, window. 1.2: light levels (LightFrame list, stream_light_count;
/// StreamInfo level_counts, level_error, level_weighting) and the SH ambient (sh_half, sh_scale).
/// 1.3: Stats single_channel_frames. 1.4: Stats capture_to_publish_p50_us / _p99_us (latency
/// from capture), levels_computed, layers_computed, demand_reported (work only for what is
/// taken). 1.5: LightFrame light_extent (each level light's angular extent, one u8: quantize.h
/// extentEncode).
/// 1.5 also: the EnvironmentImage message on "ls1/<id>/backdrop/" (environment.h).
inline constexpr std::uint32_t kSchemaMinor = 5;

/// Limits a decoder enforces on untrusted messages.
inline constexpr std::size_t kMaxLightCount = 1u << 20;      ///< N per frame
inline constexpr std::size_t kMaxMessageBytes = 16u << 20;   ///< one serialised layer
inline constexpr std::size_t kMaxStreamIdBytes = 128;
inline constexpr std::size_t kMaxNameBytes = 256;            ///< filter name (printable ASCII)
inline constexpr std::size_t kMaxTextBytes = 1024;           ///< StreamInfo text fields
inline constexpr std::size_t kErrorNormalCount = 64;         ///< normals of layer_error

/// Bytes per light of each encoding.
inline constexpr std::size_t kBytesPerLightEqual = 6;
inline constexpr std::size_t kBytesPerLightUnequal = 8;
/// 1.5: a level light's extent (light_extent), besides its encoding's bytes.
inline constexpr std::size_t kBytesPerLightExtent = 1;

enum class LightEncoding {
  Auto,     ///< Equal when every light's luminance is within kEqualLuminanceTolerance of the mean
  Equal,    ///< 6 bytes: direction + chromaticity, every light at luminance Phi_Y / N
  Unequal,  ///< 8 bytes: + 16-bit log-luminance (median cut, clustered lists)
};
/// Relative luminance spread below which Auto picks Equal.
inline constexpr double kEqualLuminanceTolerance = 1e-3;

/// SH L2 of a frame's upper-hemisphere radiance: nine rgb coefficients, real basis, DESIGN.md
/// order (0,0),(1,-1),(1,0),(1,1),(2,-2),(2,-1),(2,0),(2,1),(2,2); L_lm = integral over the
/// hemisphere of L(w) Y_lm(w) dw. Irradiance: E(n) = Sum A_l L_lm Y_lm(n), A = (pi, 2pi/3, pi/4)
/// (Ramamoorthi-Hanrahan). On the wire as half floats (quantize.h: shEncode, error bound there).
using ShCoefficients = std::array<glm::dvec3, 9>;

/// Everything about a frame but its lights.
struct FrameMeta {
  std::string streamId = "default";  ///< topic-safe: [A-Za-z0-9_.-], 1..kMaxStreamIdBytes
  std::uint64_t sequence = 0;
  std::uint64_t captureTimeNs = 0;
  std::uint64_t publishTimeNs = 0;
  float fps = 0.0f;                  ///< nominal frame rate (Hz)
  std::string filter = "none";       ///< temporal filter name
  float filterDelayMs = 0.0f;        ///< group delay of the filter
  LightEncoding encoding = LightEncoding::Auto;
  /// SH ambient: encoded into layer 0 and every level message when set; decoded from them
  /// (nullopt for a message without SH: schema 1.1, or layers after 0).
  std::optional<ShCoefficients> sh = std::nullopt;
};

struct EncodedLayer {
  int layer = 0;        ///< layer index, or level index when `level`
  bool level = false;   ///< a level message (encodeLevel)
  std::string topic;    ///< topicForLayer(streamId, layer) or topicForLevel(streamId, layer)
  std::string bytes;    ///< serialised lightstream.v1.LightFrame
};

/// Cumulative layer ends n_0 < n_1 < ...: 8 * 3^k clipped to N, the last one N. N = 0 gives {0}
/// (one empty layer, so that an empty frame is still published).
std::vector<std::size_t> layerBoundaries(std::size_t n);
/// The fewest layers whose union holds at least `lights` lights (all layers if N < lights).
int layersForLights(std::size_t n, std::size_t lights);

/// Estimated diffuse error of every layer prefix against the whole list: for layer k, the
/// relative RMSE (luminance) over referenceNormals(kErrorNormalCount) of E_k(n) =
/// (N / n_k) Sum_{i < n_k} rgb_i max(0, n.d_i) against E_N(n). The last entry is 0.
std::vector<float> layerErrors(const LightSet& lights);
/// The same into `errors` (resized; no allocation once it has the capacity).
void layerErrors(const LightSet& lights, std::vector<float>& errors);

/// Encodes a frame as one message per layer. Negative or non-finite rgb is encoded as 0, a
/// non-finite direction as +z. Requires lights.size() <= kMaxLightCount and a valid stream id
/// (otherwise an error).
Result<std::vector<EncodedLayer>> encodeFrame(const LightSet& lights, const FrameMeta& meta);

/// Encodes the complete list of light level `level` of a stream of `streamLightCount` lights as
/// one message on topicForLevel(streamId, level). `lights.size()` must be
/// layerBoundaries(streamLightCount)[level]; `error` is this level's estimated error (levelErrors).
/// The message is self-contained: lights, totals, fps, filter, SH, and (1.5) each light's
/// angular extent when `extents` holds one per light (radians, LightLevel::extent; empty: not
/// sent, the level's extents are unknown). Errors as encodeFrame, for a level index or light
/// count that does not fit the stream, and for extents of another size than the lights.
Result<EncodedLayer> encodeLevel(const LightSet& lights, int level, std::size_t streamLightCount,
                                 float error, const FrameMeta& meta,
                                 std::span<const float> extents = {});

/// Estimated diffuse error of each list against the last one (the most accurate): relative RMSE
/// of luminance irradiance over referenceNormals(kErrorNormalCount), as layerErrors. The last
/// entry is 0; an empty input gives an empty output.
std::vector<float> levelErrors(const std::vector<const LightSet*>& levels);
/// The same into `errors` (resized; no allocation once it has the capacity).
void levelErrors(std::span<const LightSet* const> levels, std::vector<float>& errors);

/// One decoded layer: its lights as they are in the whole list (not yet rescaled by N / n_k).
/// A decoded level (isLevel): its complete list; layer is the level index, layerCount the
/// number of levels, lightCount = n_k, streamLightCount = N, layerError = {this level's error}.
/// fps, filter, filterDelayMs and layerError travel in layer 0 only: 0, "" and empty in the
/// other layers (the assembler takes them from layer 0).
struct DecodedLayer {
  FrameMeta meta;                ///< encoding is Equal or Unequal
  std::uint32_t schemaMinor = 0;
  std::size_t lightCount = 0;    ///< N
  int layer = 0;
  int layerCount = 0;
  std::size_t firstLight = 0;
  glm::dvec3 totalRgb{0.0};      ///< Sum rgb of the whole frame
  std::vector<float> layerError; ///< one per layer (layer 0; empty in the others)
  bool isLevel = false;          ///< a level message (schema 1.2)
  std::size_t streamLightCount = 0;  ///< levels: N of the stream (0 for layers)
  LightSet lights;               ///< lights [firstLight, firstLight + lights.size())
  /// 1.5, levels: each light's angular extent (radians, quantize.h extentDecode), one per
  /// light; empty when the message has none (layers, equal levels, 1.4 and older).
  std::vector<float> extents;
};

/// The start of decodeLayer's error for a light_extent of the wrong size (FrameReceiver counts
/// it as RejectReason::kExtentSize).
inline constexpr std::string_view kExtentSizeError = "light_extent of ";

/// Decodes one untrusted LightFrame message. Every size, count, index, code and value is
/// checked: malformed protobuf, a different major version, a missing field, counts that do not
/// match layerBoundaries(N), a lights field of the wrong size, non-finite or out-of-range values,
/// invalid direction codes, SH halves that are not finite, a light_extent that is neither
/// empty nor one byte per light of a level (any in a layer) give an Error with one line saying
/// what; never NaN in the output. Schema 1.1 messages (no list, no SH) decode as layers.
Result<DecodedLayer> decodeLayer(std::span<const std::uint8_t> bytes);
Result<DecodedLayer> decodeLayer(std::string_view bytes);

/// Stream info and heartbeat (plain structs over the schema's StreamInfo and Heartbeat).
struct StreamInfoData {
  std::string streamId = "default";
  std::string source;
  std::string calibration;
  int polarWidth = 0;
  int polarHeight = 0;
  std::string pattern;
  std::string method;
  std::size_t lightCount = 0;
  /// Layer ends of the progressive layers: layerBoundaries(lightCount), or empty for a stream
  /// that publishes levels only (1.2).
  std::vector<std::size_t> layerBoundaries;
  /// 1.2: light counts of the published levels (level k on topicForLevel(id, k)):
  /// layerBoundaries(lightCount), or empty when there are none (every 1.1 stream).
  std::vector<std::size_t> levels;
  /// 1.2: estimated error of each level (levelErrors) from a recent frame; empty until known.
  std::vector<float> levelError;
  std::string levelWeighting;   ///< 1.2: "cells" or "equal" (empty without levels)
  std::string serverVersion;
  float fps = 0.0f;
  std::string filter;
  std::uint64_t wallClockOffsetNs = 0;
};
std::string encodeStreamInfo(const StreamInfoData& info);
/// Checks as decodeLayer; layer boundaries and levels must each be layerBoundaries(lightCount)
/// or empty, not both empty (a 1.1 StreamInfo has layers and no levels), levelError one
/// finite value >= 0 per level or none.
Result<StreamInfoData> decodeStreamInfo(std::span<const std::uint8_t> bytes);

struct HeartbeatData {
  std::string streamId = "default";
  std::uint64_t sequence = 0;
  std::uint64_t publishTimeNs = 0;
};
std::string encodeHeartbeat(const HeartbeatData& hb);
Result<HeartbeatData> decodeHeartbeat(std::span<const std::uint8_t> bytes);

/// The server's statistics (the schema's Stats message), about once a second.
struct StageTimingData {
  std::string name;  ///< "capture", "sample", "filter", "encode", "publish", "frame"
  double medianUs = 0.0;
  double p99Us = 0.0;
};
struct StatsData {
  std::string streamId = "default";
  std::uint64_t sequence = 0;
  std::uint64_t publishTimeNs = 0;
  std::uint64_t framesPublished = 0;
  std::uint64_t framesSkipped = 0;
  std::uint64_t bytesPublished = 0;
  std::uint64_t messagesDropped = 0;
  std::uint64_t windowFrames = 0;
  std::uint64_t authRefused = 0;           ///< CURVE clients refused, since start
  std::uint64_t subscriptionsRefused = 0;  ///< subscriptions refused, since start
  /// Frames with a single-channel hot region (ls/core/channel_check.h), since start (1.3; 0 from
  /// an older server)
  std::uint64_t singleChannelFrames = 0;
  /// 1.4: what the window's last frame computed: the light counts of its levels and whether
  /// its layers (demandReported false: not said, an older server or a writer without demand).
  bool demandReported = false;
  std::vector<std::uint32_t> levelsComputed;
  bool layersComputed = false;
  /// Publish time minus capture time over the window, both on the capture host's monotonic
  /// clock, median and p99, us (1.4; 0 when the capture times are on another clock, or from an
  /// older server)
  double captureToPublishP50Us = 0.0;
  double captureToPublishP99Us = 0.0;
  float fps = 0.0f;
  double frameTimeUs = 0.0;
  std::vector<StageTimingData> stages;
};
/// At most this many stages (and computed levels) in one Stats message (decoder limit).
inline constexpr std::size_t kMaxStages = 64;
std::string encodeStats(const StatsData& stats);
/// One line of a Stats message: "seq 41 fps 21.0 (21 frames), published 42, skipped 0, dropped
/// 0, 123456 bytes, refused: 0 CURVE 0 subscriptions; median/p99 us: capture 210/380, ...";
/// with ", single-channel hot region in 17 frames" after the subscriptions when there were any,
/// "; computed: layers, levels 8 72" (or "computed: nothing") when the demand is reported, and
/// "; capture->publish p50/p99 us 5210/6034" after the frame time when it is known (1.4).
std::string describeStats(const StatsData& stats);
Result<StatsData> decodeStats(std::span<const std::uint8_t> bytes);

/// The encoders above with their storage kept between calls (the per-frame path of
/// StreamWriter): once it has seen a stream's sizes, encoding a frame, a level, a heartbeat or
/// StreamInfo allocates nothing (the output strings and EncodedLayer vectors passed in are
/// reused too). The bytes are those of the free functions, which run on it.
class FrameEncoder {
 public:
  FrameEncoder();
  ~FrameEncoder();
  FrameEncoder(FrameEncoder&&) noexcept;
  FrameEncoder& operator=(FrameEncoder&&) noexcept;
  /// encodeFrame into `out`: resized to the layer count, its elements' strings reused.
  Status encodeFrame(const LightSet& lights, const FrameMeta& meta, std::vector<EncodedLayer>& out);
  /// encodeLevel into `out`, its strings reused.
  Status encodeLevel(const LightSet& lights, int level, std::size_t streamLightCount, float error,
                     const FrameMeta& meta, EncodedLayer& out, std::span<const float> extents = {});
  /// encodeHeartbeat / encodeStreamInfo into a buffer of the encoder (valid until the next call
  /// of the same function).
  const std::string& encodeHeartbeat(std::string_view streamId, std::uint64_t sequence,
                                     std::uint64_t publishTimeNs);
  const std::string& encodeStreamInfo(const StreamInfoData& info);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// The check every decoder does first: "lightstream wire schema major version M (this build
/// reads 1)" for another major version, an error for 0 (field missing: not a lightstream message).
Status checkSchemaVersion(std::uint32_t major, std::string_view what);

}  // namespace ls::wire
