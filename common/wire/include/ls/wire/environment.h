#pragma once
// The environment image (schema 1.5): a small HDR picture of the captured hemisphere that a
// render node draws behind its scene, on its own sticky topic "ls1/<id>/backdrop/"
// (topicForBackdrop). Never needed for lighting; slow (at most 2 Hz) and small (one message of
// at most kMaxEnvironmentMessageBytes).
//
// Layout (the PolarMap's): row 0 at the zenith, rows uniform in zenith angle down to the
// horizon (row i covers theta in [i pi / 2H, (i + 1) pi / 2H)), column j covers azimuth
// [2 pi j / W, 2 pi (j + 1) / W) from +x towards +y; linear RGB radiance, interleaved.
//
// Encoding (ENVIRONMENT_ENCODING_RGB9E5_ZSTD): each pixel one shared-exponent word (the
// GL_RGB9_E5 layout) of the radiance divided by 2^scale_log2, where scale_log2 puts the image's
// largest value in [2^15, 2^16); the words are stored as byte planes and zstd-compressed.
// Error bound, per channel: |decoded - encoded| <= max(r, g, b) / 511 of the pixel, for every
// pixel whose largest channel is at least 2^-30 of the image's largest (over 9 orders of
// magnitude); below that, within 2^(scale_log2 - 25) absolute (tests/wire/environment_test).
// The resampling from the PolarMap is solid-angle weighted (each output pixel the mean radiance
// over its cell), after the project's sanitising rule (NaN, Inf, negative -> 0; sanitize.h).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ls/core/polar_map.h"
#include "ls/core/result.h"

namespace ls::wire {

/// The hard bound of one EnvironmentImage message (serialised), bytes.
inline constexpr std::size_t kMaxEnvironmentMessageBytes = 16384;
/// The resolution the server tries first; halved (both sides) until the message fits. 256 x 64
/// fits no bundled map (every one compresses to 128 x 32 at 11-16 KB, tests/io/
/// environment_maps_test), and trying it costs ~10 ms per image against 0.3-5 ms from 128 x 32.
inline constexpr int kEnvironmentWidth = 128;
inline constexpr int kEnvironmentHeight = 32;
/// Decoder bounds: width * height at most this, each side at most kMaxEnvironmentSide.
inline constexpr std::size_t kMaxEnvironmentPixels = 1u << 16;
inline constexpr int kMaxEnvironmentSide = 4096;
/// scale_log2 range (any finite float image fits; outside it the values could overflow).
inline constexpr int kMinEnvironmentScaleLog2 = -170;
inline constexpr int kMaxEnvironmentScaleLog2 = 112;

/// One decoded environment image.
struct EnvironmentImageData {
  std::string streamId = "default";
  std::uint64_t sequence = 0;       ///< the frame whose map it shows
  std::uint64_t captureTimeNs = 0;  ///< that frame's capture time
  int width = 0;
  int height = 0;
  std::vector<float> rgb;  ///< 3 * width * height, linear radiance, layout above
};

/// Solid-angle-weighted resampling of `map` (sanitised value by value) to width x height in the
/// layout above, into `rgb` (resized to 3 * width * height). width, height >= 1.
void resampleHemisphere(const PolarMap& map, int width, int height, std::vector<float>& rgb);

/// The scale exponent for an image whose largest value is `maxValue` (>= 0, finite): the largest
/// value divided by 2^s lies in [2^15, 2^16); 0 for a black image.
int rgb9e5ScaleLog2(float maxValue);
/// One pixel (valid radiance, i.e. finite and >= 0) divided by 2^scaleLog2 as a shared-exponent
/// word; values above the format's largest (65408 * 2^scaleLog2) are clamped.
std::uint32_t packRgb9e5(const float* rgb, int scaleLog2);
void unpackRgb9e5(std::uint32_t word, int scaleLog2, float* rgb);

struct EnvironmentEncodeOptions {
  int width = kEnvironmentWidth;    ///< the resolution tried first
  int height = kEnvironmentHeight;
  std::size_t maxBytes = kMaxEnvironmentMessageBytes;  ///< bound of the serialised message
  /// zstd level: 3 is within 2 % of 9's size on the bundled maps and faster.
  int zstdLevel = 3;
};

/// What encodeEnvironment wrote.
struct EncodedEnvironment {
  std::string message;  ///< the serialised EnvironmentImage
  int width = 0;        ///< the resolution that fitted
  int height = 0;
  std::size_t dataBytes = 0;  ///< the compressed data alone
};

/// The map as one EnvironmentImage message of at most options.maxBytes: at options.width x
/// height, halved (both sides, deterministic) until it fits; an error when even 1 x 1 does not
/// (a bound below a few dozen bytes) or the sizes are out of range. `meta` gives the stream id,
/// sequence and capture time (its width, height and rgb are ignored).
Result<EncodedEnvironment> encodeEnvironment(const PolarMap& map, const EnvironmentImageData& meta,
                                             const EnvironmentEncodeOptions& options = {});
/// The same from an image already in the layout (meta.width x meta.height, meta.rgb): exactly
/// that resolution, no halving (tests, tools).
Result<std::string> encodeEnvironmentImage(const EnvironmentImageData& image, int zstdLevel = 3);

/// Why a message was refused.
enum class EnvironmentRefusal {
  kNone = 0,
  kMalformed,    ///< not an EnvironmentImage (protobuf, schema, stream id, encoding)
  kOtherMajor,   ///< another major schema version
  kOversize,     ///< message or data above the bound, or width x height out of range
  kCorrupt,      ///< data does not decompress to exactly 4 * width * height bytes
  kNotFinite,    ///< scale_log2 out of range, or a decoded value not finite
};
const char* environmentRefusalName(EnvironmentRefusal r);

/// Decodes one untrusted EnvironmentImage. Every size is bounded before decompression (message
/// and data <= kMaxEnvironmentMessageBytes, width * height <= kMaxEnvironmentPixels, the zstd
/// frame's declared content size exactly 4 * width * height) and every value checked finite.
/// On an error, `why` (when given) says which kind.
Result<EnvironmentImageData> decodeEnvironment(std::span<const std::uint8_t> bytes,
                                               EnvironmentRefusal* why = nullptr);

}  // namespace ls::wire
