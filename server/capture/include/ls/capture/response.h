#pragma once
// Photometric calibration: sensor code -> relative radiance, applied per frame as a lookup
// table. Models: logarithmic (the paper's HDR sensor: code = a ln(L) + b), linear (code = s L),
// or a table recovered by a Debevec-Malik multi-exposure fit. Files are FileStorage YAML.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "ls/capture/frame_source.h"
#include "ls/core/image.h"
#include "ls/core/result.h"

namespace ls::capture {

class Response {
 public:
  enum class Model { Identity, Logarithmic, Linear, Table };

  /// Identity: code -> code (float RawFrames, tests).
  Response() = default;
  /// code = a ln(L) + b over codes [0, 2^bits - 1]; L = exp((code - b) / a). Needs a > 0 and
  /// bits in [1, 16] (checkResponseParameters); radiances beyond float range clamp to FLT_MAX.
  static Response logarithmic(double a, double b, int bits);
  /// code = scale * L over [0, 2^bits - 1]; L = code / scale. Needs scale > 0.
  static Response linear(double scale, int bits);
  /// An explicit table of radiance per code (Debevec-Malik), 2^bits entries (checkTable()
  /// first: a shorter table is padded with its last entry, a longer one cut).
  static Response table(std::vector<float> radiancePerCode, int bits);

  Model model() const { return model_; }
  int bits() const { return bits_; }
  double a() const { return a_; }
  double b() const { return b_; }
  /// Linear model: codes per unit radiance (0 otherwise).
  double scale() const { return scale_; }
  /// Radiance of a code (codes above the range clamp to the top).
  float radiance(std::uint32_t code) const {
    return lut_.empty() ? static_cast<float>(code) : lut_[code < lut_.size() ? code : lut_.size() - 1];
  }
  /// The lookup table, 2^bits entries (empty for Identity).
  std::span<const float> lut() const { return lut_; }

  /// The exposure (microseconds) and gain (dB) the table is for: a frame taken with
  /// exposure_us and gain_db has radiance = radiance(code) * (referenceExposureUs /
  /// exposure_us) / 10^((gain_db - referenceGainDb) / 20). 0: not stated (the pipeline then
  /// takes the first frame's exposure as the reference). File keys reference_exposure_us and
  /// reference_gain_db.
  double referenceExposureUs() const { return referenceExposureUs_; }
  double referenceGainDb() const { return referenceGainDb_; }
  /// The same response with a stated reference (exposureUs finite and >= 0, gainDb finite).
  Response withReference(double exposureUs, double gainDb = 0.0) const;

 private:
  Model model_ = Model::Identity;
  int bits_ = 16;
  double a_ = 0.0, b_ = 0.0, scale_ = 0.0;
  double referenceExposureUs_ = 0.0;
  double referenceGainDb_ = 0.0;
  std::vector<float> lut_;
};

const char* modelName(Response::Model model);  ///< "identity", "logarithmic", "linear", "table"

/// Parameters a factory accepts: bits in [1, 16], a / scale finite and > 0, b finite.
Status checkResponseParameters(Response::Model model, double a, double b, double scale, int bits);
/// A radiance table: exactly 2^bits entries, finite, >= 0, non-decreasing, not constant.
Status checkTable(std::span<const float> radiancePerCode, int bits);

/// FileStorage YAML: model, bits, a, b, scale, table (the table only for Model::Table; the
/// other models rebuild their LUT from the parameters, so a round trip is exact), and the
/// optional reference_exposure_us, reference_gain_db (docs/usage.md, "Response files").
Result<Response> readResponse(const std::filesystem::path& path);
Status writeResponse(const std::filesystem::path& path, const Response& response);

/// A frame's codes -> float RGB radiance through the LUT. Mono is copied to R = G = B; Bayer
/// mosaics are turned to radiance first and then demosaiced bilinearly (missing colours are
/// the kernel-weighted mean of the 3x3 neighbours of that colour, borders included); RgbFloat
/// is already radiance (the response is not applied). NaN, Inf and negatives come out as 0.
/// Errors: an invalid frame, or integer codes of another bit depth than the response's.
Result<Image> applyResponse(const RawFrame& frame, const Response& response);
/// The same into a caller's image, reusing its storage when the size repeats (the per-frame
/// path: no allocation, no page faults). On error `out` is left as it was.
Status applyResponse(const RawFrame& frame, const Response& response, Image& out);

}  // namespace ls::capture
