#include "ls/capture/response.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include <opencv2/core.hpp>

#include "ls/io/text_util.h"

namespace ls::capture {
namespace {

constexpr int kMaxBits = 16;

std::size_t codeCount(int bits) { return std::size_t{1} << static_cast<unsigned>(bits); }

int clampBits(int bits) { return std::clamp(bits, 1, kMaxBits); }

// A radiance as a float that is never Inf or NaN: overflow clamps to FLT_MAX, NaN -> 0.
float toRadiance(double v) {
  if (std::isnan(v) || v <= 0.0) return 0.0f;
  if (v >= static_cast<double>(FLT_MAX)) return FLT_MAX;
  return static_cast<float>(v);
}

using text::firstLine;  // an OpenCV exception's message spans several lines
using text::num;

}  // namespace

const char* modelName(Response::Model model) {
  switch (model) {
    case Response::Model::Identity: return "identity";
    case Response::Model::Logarithmic: return "logarithmic";
    case Response::Model::Linear: return "linear";
    case Response::Model::Table: return "table";
  }
  return "unknown";
}

Response Response::logarithmic(double a, double b, int bits) {
  Response r;
  r.model_ = Model::Logarithmic;
  r.bits_ = clampBits(bits);
  r.a_ = a;
  r.b_ = b;
  // L(c) = exp((c - b) / a), evaluated in double and clamped to float range.
  r.lut_.resize(codeCount(r.bits_));
  for (std::size_t c = 0; c < r.lut_.size(); ++c) {
    r.lut_[c] = toRadiance(std::exp((static_cast<double>(c) - b) / a));
  }
  return r;
}

Response Response::linear(double scale, int bits) {
  Response r;
  r.model_ = Model::Linear;
  r.bits_ = clampBits(bits);
  r.scale_ = scale;
  // L(c) = c / scale.
  r.lut_.resize(codeCount(r.bits_));
  for (std::size_t c = 0; c < r.lut_.size(); ++c) {
    r.lut_[c] = toRadiance(static_cast<double>(c) / scale);
  }
  return r;
}

Response Response::table(std::vector<float> radiancePerCode, int bits) {
  Response r;
  r.model_ = Model::Table;
  r.bits_ = clampBits(bits);
  const std::size_t n = codeCount(r.bits_);
  const float last = radiancePerCode.empty() ? 0.0f : radiancePerCode.back();
  radiancePerCode.resize(n, last);
  for (float& v : radiancePerCode) v = toRadiance(static_cast<double>(v));
  r.lut_ = std::move(radiancePerCode);
  return r;
}

Status checkResponseParameters(Response::Model model, double a, double b, double scale, int bits) {
  if (bits < 1 || bits > kMaxBits) {
    return Error{"bits " + std::to_string(bits) + " out of range [1, 16]"};
  }
  if (model == Response::Model::Logarithmic) {
    if (!std::isfinite(a) || a <= 0.0) {
      return Error{"logarithmic response: slope a = " + num(a) + " must be finite and > 0"};
    }
    if (!std::isfinite(b)) return Error{"logarithmic response: offset b = " + num(b) + " is not finite"};
  }
  if (model == Response::Model::Linear && (!std::isfinite(scale) || scale <= 0.0)) {
    return Error{"linear response: scale = " + num(scale) + " must be finite and > 0"};
  }
  return {};
}

Status checkTable(std::span<const float> t, int bits) {
  if (bits < 1 || bits > kMaxBits) return Error{"bits " + std::to_string(bits) + " out of range [1, 16]"};
  if (t.size() != codeCount(bits)) {
    return Error{"table has " + std::to_string(t.size()) + " entries, " + std::to_string(bits) +
                 " bits need " + std::to_string(codeCount(bits))};
  }
  for (std::size_t c = 0; c < t.size(); ++c) {
    if (!std::isfinite(t[c]) || t[c] < 0.0f) {
      return Error{"table entry " + std::to_string(c) + " = " + num(static_cast<double>(t[c])) +
                   " is not a finite radiance >= 0"};
    }
    if (c > 0 && t[c] < t[c - 1]) {
      return Error{"table is not monotone: entry " + std::to_string(c) + " = " +
                   num(static_cast<double>(t[c])) + " < entry " + std::to_string(c - 1) +
                   " = " + num(static_cast<double>(t[c - 1]))};
    }
  }
  if (!(t.back() > t.front())) return Error{"table is constant: every code has the same radiance"};
  return {};
}

Response Response::withReference(double exposureUs, double gainDb) const {
  Response r = *this;
  r.referenceExposureUs_ = std::isfinite(exposureUs) && exposureUs > 0.0 ? exposureUs : 0.0;
  r.referenceGainDb_ = std::isfinite(gainDb) ? gainDb : 0.0;
  return r;
}

namespace {
Result<Response> readResponseModel(const cv::FileStorage& fs, const std::string& name);
}  // namespace

Result<Response> readResponse(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return Error{name + ": no such file"};
  try {
    cv::FileStorage fs(name, cv::FileStorage::READ);
    if (!fs.isOpened()) return Error{name + ": cannot read as YAML"};
    const cv::FileNode root = fs.root();
    if (!root.isMap()) return Error{name + ": not a YAML map of response fields"};
    Result<Response> r = readResponseModel(fs, name);
    if (!r) return r;
    double reference[2] = {0.0, 0.0};
    const char* keys[2] = {"reference_exposure_us", "reference_gain_db"};
    for (int k = 0; k < 2; ++k) {
      const cv::FileNode n = fs[keys[k]];
      if (n.empty()) continue;
      if (!n.isReal() && !n.isInt()) return Error{name + ": field '" + keys[k] + "' is not a number"};
      reference[k] = n.real();
      if (!std::isfinite(reference[k]) || (k == 0 && reference[k] < 0.0)) {
        return Error{name + ": " + keys[k] + " = " + num(reference[k]) +
                     (k == 0 ? " must be finite and >= 0 (0: not stated)" : " is not finite")};
      }
    }
    return r->withReference(reference[0], reference[1]);
  } catch (const cv::Exception& e) {
    return Error{name + ": bad YAML: " + firstLine(e.what())};
  }
}

namespace {
Result<Response> readResponseModel(const cv::FileStorage& fs, const std::string& name) {
  {
    const cv::FileNode modelNode = fs["model"];
    if (modelNode.empty() || !modelNode.isString()) return Error{name + ": missing field 'model'"};
    const std::string model = modelNode.string();
    const auto number = [&](const char* key, double& out) -> Status {
      const cv::FileNode n = fs[key];
      if (n.empty()) return Error{name + ": missing field '" + key + "'"};
      if (!n.isReal() && !n.isInt()) return Error{name + ": field '" + key + "' is not a number"};
      out = n.real();
      return {};
    };
    double bitsValue = 0.0;
    if (Status s = number("bits", bitsValue); !s) return Error{s.error()};
    if (bitsValue != std::floor(bitsValue) || bitsValue < 1.0 || bitsValue > kMaxBits) {
      return Error{name + ": bits " + num(bitsValue) + " out of range [1, 16]"};
    }
    const int bits = static_cast<int>(bitsValue);
    if (model == "identity") {
      Response r;
      return r;
    }
    if (model == "logarithmic") {
      double a = 0.0, b = 0.0;
      if (Status s = number("a", a); !s) return Error{s.error()};
      if (Status s = number("b", b); !s) return Error{s.error()};
      if (Status s = checkResponseParameters(Response::Model::Logarithmic, a, b, 0.0, bits); !s) {
        return Error{name + ": " + s.error()};
      }
      return Response::logarithmic(a, b, bits);
    }
    if (model == "linear") {
      double scale = 0.0;
      if (Status s = number("scale", scale); !s) return Error{s.error()};
      if (Status s = checkResponseParameters(Response::Model::Linear, 0.0, 0.0, scale, bits); !s) {
        return Error{name + ": " + s.error()};
      }
      return Response::linear(scale, bits);
    }
    if (model == "table") {
      const cv::FileNode tableNode = fs["table"];
      if (tableNode.empty()) return Error{name + ": missing field 'table'"};
      if (!tableNode.isSeq()) return Error{name + ": field 'table' is not a sequence of numbers"};
      std::vector<float> table;
      table.reserve(tableNode.size());
      for (cv::FileNodeIterator it = tableNode.begin(); it != tableNode.end(); ++it) {
        const cv::FileNode v = *it;
        if (!v.isReal() && !v.isInt()) {
          return Error{name + ": table entry " + std::to_string(table.size()) + " is not a number"};
        }
        table.push_back(v.isInt() ? static_cast<float>(static_cast<int>(v)) : static_cast<float>(v));
      }
      if (Status s = checkTable(table, bits); !s) return Error{name + ": " + s.error()};
      return Response::table(std::move(table), bits);
    }
    return Error{name + ": unknown model '" + model + "' (identity, logarithmic, linear or table)"};
  }
}
}  // namespace

Status writeResponse(const std::filesystem::path& path, const Response& response) {
  const std::string name = path.string();
  try {
    cv::FileStorage fs(name, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return Error{name + ": cannot open for writing"};
    fs << "model" << modelName(response.model());
    fs << "bits" << response.bits();
    fs << "a" << response.a();
    fs << "b" << response.b();
    fs << "scale" << response.scale();
    if (response.referenceExposureUs() > 0.0) {
      fs << "reference_exposure_us" << response.referenceExposureUs();
      fs << "reference_gain_db" << response.referenceGainDb();
    }
    if (response.model() == Response::Model::Table) {
      const std::span<const float> lut = response.lut();
      fs << "table" << std::vector<float>(lut.begin(), lut.end());
    }
    fs.release();
  } catch (const cv::Exception& e) {
    return Error{name + ": cannot write: " + firstLine(e.what())};
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// applyResponse

namespace {

// Code of channel c at pixel i (the frame was validated: sizes fit).
template <class T>
std::uint32_t codeAt(const std::uint8_t* data, std::size_t index) {
  T v;
  std::memcpy(&v, data + index * sizeof(T), sizeof(T));
  return static_cast<std::uint32_t>(v);
}

// Colour (0 R, 1 G, 2 B) of mosaic site (x, y) for a 2x2 pattern given by its top-left pair.
struct BayerPattern {
  int colour[2][2];
  int at(int x, int y) const { return colour[y & 1][x & 1]; }
};

bool bayerPattern(PixelFormat f, BayerPattern& p) {
  switch (f) {
    case PixelFormat::BayerRG8:
    case PixelFormat::BayerRG16: p = {{{0, 1}, {1, 2}}}; return true;
    case PixelFormat::BayerGR8:
    case PixelFormat::BayerGR16: p = {{{1, 0}, {2, 1}}}; return true;
    case PixelFormat::BayerGB8:
    case PixelFormat::BayerGB16: p = {{{1, 2}, {0, 1}}}; return true;
    case PixelFormat::BayerBG8:
    case PixelFormat::BayerBG16: p = {{{2, 1}, {1, 0}}}; return true;
    default: return false;
  }
}

// Bilinear demosaic as a normalised convolution over the 3x3 neighbourhood:
// out_c(p) = sum_q w_c(q - p) m_c(q) L(q) / sum_q w_c(q - p) m_c(q), with w_G = [0 1 0; 1 4 1; 0 1 0]
// and w_R = w_B = [1 2 1; 2 4 2; 1 2 1]; in the interior this is the textbook bilinear demosaic.
void demosaicPixel(const float* mosaic, int width, int height, const BayerPattern& pattern, int x, int y,
                   float* o) {
  static constexpr float kRB[3][3] = {{1, 2, 1}, {2, 4, 2}, {1, 2, 1}};
  static constexpr float kG[3][3] = {{0, 1, 0}, {1, 4, 1}, {0, 1, 0}};
  float sum[3] = {0, 0, 0};
  float weight[3] = {0, 0, 0};
  for (int dy = -1; dy <= 1; ++dy) {
    const int qy = y + dy;
    if (qy < 0 || qy >= height) continue;
    for (int dx = -1; dx <= 1; ++dx) {
      const int qx = x + dx;
      if (qx < 0 || qx >= width) continue;
      const int c = pattern.at(qx, qy);
      const float w = c == 1 ? kG[dy + 1][dx + 1] : kRB[dy + 1][dx + 1];
      sum[c] += w * mosaic[static_cast<std::size_t>(qy) * static_cast<std::size_t>(width) + static_cast<std::size_t>(qx)];
      weight[c] += w;
    }
  }
  for (int c = 0; c < 3; ++c) o[c] = weight[c] > 0.0f ? sum[c] / weight[c] : 0.0f;
}

void demosaic(const std::vector<float>& mosaic, int width, int height, const BayerPattern& pattern, Image& out) {
  const float* m = mosaic.data();
  const std::size_t W = static_cast<std::size_t>(width);
  for (int y = 0; y < height; ++y) {
    const bool border = y == 0 || y == height - 1;
    if (border || width < 3) {
      for (int x = 0; x < width; ++x) demosaicPixel(m, width, height, pattern, x, y, out.pixel(x, y));
      continue;
    }
    demosaicPixel(m, width, height, pattern, 0, y, out.pixel(0, y));
    demosaicPixel(m, width, height, pattern, width - 1, y, out.pixel(width - 1, y));
    // Interior: the same weights written out per site. At an R (B) site: G = mean of the 4
    // orthogonal neighbours, B (R) = mean of the 4 diagonals; at a G site: the colour of its
    // row = mean of left and right, the other = mean of up and down.
    const float* up = m + (static_cast<std::size_t>(y) - 1) * W;
    const float* row = m + static_cast<std::size_t>(y) * W;
    const float* down = m + (static_cast<std::size_t>(y) + 1) * W;
    for (int x = 1; x < width - 1; ++x) {
      const std::size_t i = static_cast<std::size_t>(x);
      const int c = pattern.at(x, y);
      float* o = out.pixel(x, y);
      if (c == 1) {
        const float horizontal = 0.5f * (row[i - 1] + row[i + 1]);
        const float vertical = 0.5f * (up[i] + down[i]);
        const int rowColour = pattern.at(x + 1, y);  // R or B beside this G
        o[1] = row[i];
        o[rowColour] = horizontal;
        o[2 - rowColour] = vertical;
      } else {
        o[c] = row[i];
        o[1] = 0.25f * ((up[i] + down[i]) + (row[i - 1] + row[i + 1]));
        o[2 - c] = 0.25f * ((up[i - 1] + up[i + 1]) + (down[i - 1] + down[i + 1]));
      }
    }
  }
}

// Codes -> radiance, value by value, with the LUT (or the identity).
template <class T>
void lookUp(const RawFrame& frame, const Response& response, std::size_t n, float* out) {
  const std::uint8_t* data = frame.data.data();
  const std::span<const float> lut = response.lut();
  if (lut.empty()) {
    for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(codeAt<T>(data, i));
    return;
  }
  const std::uint32_t top = static_cast<std::uint32_t>(lut.size() - 1);
  for (std::size_t i = 0; i < n; ++i) out[i] = lut[std::min(codeAt<T>(data, i), top)];
}

// Mono codes -> R = G = B.
template <class T>
void lookUpMono(const RawFrame& frame, const Response& response, std::size_t pixels, float* out) {
  const std::uint8_t* data = frame.data.data();
  for (std::size_t i = 0; i < pixels; ++i) {
    const float v = response.radiance(codeAt<T>(data, i));
    out[3 * i] = out[3 * i + 1] = out[3 * i + 2] = v;
  }
}

}  // namespace

Status applyResponse(const RawFrame& frame, const Response& response, Image& out) {
  if (Status v = frame.validate(); !v) return Error{v.error()};
  const std::size_t pixels = static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(frame.height);
  // Float frames are radiance already: copy and sanitise.
  if (frame.format == PixelFormat::RgbFloat) {
    out.width = frame.width;
    out.height = frame.height;
    out.rgb.resize(3 * pixels);
    std::memcpy(out.rgb.data(), frame.data.data(), out.rgb.size() * sizeof(float));
    sanitize(out.rgb);
    return {};
  }
  if (response.model() != Response::Model::Identity && frame.bitDepth != response.bits()) {
    return Error{"frame " + std::to_string(frame.sequence) + ": " + std::to_string(frame.bitDepth) +
                 "-bit codes, the response is for " + std::to_string(response.bits()) + " bits"};
  }
  out.width = frame.width;
  out.height = frame.height;
  out.rgb.resize(3 * pixels);  // keeps the storage of an image of the same size
  const int channels = channelCount(frame.format);
  const bool wide = 8 * bytesPerPixel(frame.format) / channels == 16;
  // The LUT holds finite radiances >= 0 and the identity maps integers: no sanitising needed.
  BayerPattern pattern{};
  if (bayerPattern(frame.format, pattern)) {
    thread_local std::vector<float> mosaic;
    mosaic.resize(pixels);
    wide ? lookUp<std::uint16_t>(frame, response, pixels, mosaic.data())
         : lookUp<std::uint8_t>(frame, response, pixels, mosaic.data());
    demosaic(mosaic, frame.width, frame.height, pattern, out);
  } else if (channels == 1) {
    wide ? lookUpMono<std::uint16_t>(frame, response, pixels, out.rgb.data())
         : lookUpMono<std::uint8_t>(frame, response, pixels, out.rgb.data());
  } else {
    wide ? lookUp<std::uint16_t>(frame, response, 3 * pixels, out.rgb.data())
         : lookUp<std::uint8_t>(frame, response, 3 * pixels, out.rgb.data());
  }
  return {};
}

Result<Image> applyResponse(const RawFrame& frame, const Response& response) {
  Image out;
  if (Status s = applyResponse(frame, response, out); !s) return Error{s.error()};
  return out;
}

}  // namespace ls::capture
