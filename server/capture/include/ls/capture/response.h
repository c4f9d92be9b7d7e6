#pragma once
// Photometric calibration: sensor code -> relative radiance, applied per frame as a lookup
// table. Models: logarithmic (the paper's HDR sensor: code = a ln(L) + b), linear (code = s L),
// or a table recovered by a Debevec-Malik multi-exposure fit. Files are FileStorage YAML.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "ls/core/result.h"

namespace ls::capture {

class Response {
 public:
  enum class Model { Identity, Logarithmic, Linear, Table };

  /// Identity: code -> code (float RawFrames, tests).
  Response() = default;
  /// code = a ln(L) + b over codes [0, 2^bits - 1]; L = exp((code - b) / a).
  static Response logarithmic(double a, double b, int bits);
  /// code = scale * L over [0, 2^bits - 1].
  static Response linear(double scale, int bits);
  /// An explicit table of radiance per code (Debevec-Malik), 2^bits entries.
  static Response table(std::vector<float> radiancePerCode, int bits);

  Model model() const { return model_; }
  int bits() const { return bits_; }
  double a() const { return a_; }
  double b() const { return b_; }
  /// Radiance of a code (codes above the range clamp to the top).
  float radiance(std::uint32_t code) const {
    return lut_.empty() ? static_cast<float>(code) : lut_[code < lut_.size() ? code : lut_.size() - 1];
  }
  /// The lookup table, 2^bits entries (empty for Identity).
  std::span<const float> lut() const { return lut_; }

 private:
  Model model_ = Model::Identity;
  int bits_ = 16;
  double a_ = 0.0, b_ = 0.0;
  std::vector<float> lut_;
};

Result<Response> readResponse(const std::filesystem::path& path);
Status writeResponse(const std::filesystem::path& path, const Response& response);

}  // namespace ls::capture
