#include "ls/capture/photometric_calibration.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cfloat>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include "image_frame.h"
#include "ls/io/text_util.h"

namespace ls::capture {
namespace {

using text::num;

double maxCode(int bits) { return std::ldexp(1.0, bits) - 1.0; }

// Limits of the dense normal equations: (knots + samples)^2 doubles, at most ~ 50 MB.
constexpr int kMaxKnots = 2048;
constexpr int kMaxSamples = 2000;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> splitFields(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = s.find(',', start);
    out.push_back(trim(s.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

// A whole field as a double, or false (empty, trailing characters, out of range).
bool parseDouble(std::string_view field, double& out) {
  if (field.empty()) return false;
  const std::string s(field);
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno != ERANGE;
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Where a patch came from, for messages: "line 7" or "patch 3".
std::string patchName(const Patch& p, std::size_t index) {
  return p.line > 0 ? "line " + std::to_string(p.line) : "patch " + std::to_string(index + 1);
}

// The checks every patch passes before a fit: finite luminance > 0, a code inside the range
// and not saturated at either end.
Status checkPatch(const Patch& p, std::size_t index, int bits) {
  const double top = maxCode(bits);
  if (!std::isfinite(p.luminance) || p.luminance <= 0.0) {
    return Error{patchName(p, index) + ": luminance " + num(p.luminance) + " must be finite and > 0"};
  }
  if (!std::isfinite(p.code) || p.code < 0.0 || p.code > top) {
    return Error{patchName(p, index) + ": code " + num(p.code) + " outside [0, " + num(top) + "] for " +
                 std::to_string(bits) + " bits"};
  }
  if (p.code <= 0.0 || p.code >= top) {
    return Error{patchName(p, index) + ": code " + num(p.code) + " is saturated (" + std::to_string(bits) +
                 "-bit range 0.." + num(top) + "): expose the patch inside the range"};
  }
  return {};
}

// Inverse of radianceAtCode: the fractional code of a radiance.
double codeAtRadiance(const Response& r, double radiance) {
  switch (r.model()) {
    case Response::Model::Identity: return radiance;
    case Response::Model::Logarithmic: return r.a() * std::log(radiance) + r.b();
    case Response::Model::Linear: return r.scale() * radiance;
    case Response::Model::Table: break;
  }
  const std::span<const float> lut = r.lut();
  const auto it = std::lower_bound(lut.begin(), lut.end(), static_cast<float>(radiance));
  if (it == lut.begin()) return 0.0;
  if (it == lut.end()) return static_cast<double>(lut.size() - 1);
  const std::size_t i = static_cast<std::size_t>(it - lut.begin());
  const double lo = static_cast<double>(lut[i - 1]), hi = static_cast<double>(lut[i]);
  const double t = hi > lo ? (radiance - lo) / (hi - lo) : 0.0;
  return static_cast<double>(i - 1) + std::clamp(t, 0.0, 1.0);
}

PatchResidual residualOf(const Response& r, const Patch& p) {
  PatchResidual out;
  out.patch = p;
  out.predictedCode = codeAtRadiance(r, p.luminance);
  out.codeResidual = p.code - out.predictedCode;
  out.predictedLuminance = radianceAtCode(r, p.code);
  out.relativeError = out.predictedLuminance / p.luminance - 1.0;
  return out;
}

// ---- frames of codes ----

bool integerFormat(PixelFormat f) {
  return f == PixelFormat::Mono8 || f == PixelFormat::Mono16 || f == PixelFormat::Rgb8 || f == PixelFormat::Rgb16;
}

std::uint32_t codeAt(const RawFrame& f, std::size_t index) {
  if (bytesPerPixel(f.format) / channelCount(f.format) == 2) {
    std::uint16_t v;
    std::memcpy(&v, f.data.data() + 2 * index, 2);
    return v;
  }
  return f.data[index];
}

// Frames of one static scene: same size, format and bit depth; exposures finite, > 0, not all
// equal. Returns the number of code values per frame (pixels x channels).
Result<std::size_t> checkExposureStack(std::span<const RawFrame> frames, std::span<const double> exposures_us) {
  if (frames.size() < 2) return Error{"at least 2 exposures needed, got " + std::to_string(frames.size())};
  if (exposures_us.size() != frames.size()) {
    return Error{std::to_string(frames.size()) + " frames but " + std::to_string(exposures_us.size()) +
                 " exposure times"};
  }
  const RawFrame& f0 = frames.front();
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const RawFrame& f = frames[j];
    if (Status v = f.validate(); !v) return Error{"exposure " + std::to_string(j + 1) + ": " + v.error()};
    if (!integerFormat(f.format)) {
      return Error{"exposure " + std::to_string(j + 1) + ": " + pixelFormatName(f.format) +
                   " frames are not supported (Mono8/16 or RGB8/16)"};
    }
    if (f.width != f0.width || f.height != f0.height || f.format != f0.format || f.bitDepth != f0.bitDepth) {
      return Error{"exposure " + std::to_string(j + 1) + ": " + std::to_string(f.width) + "x" +
                   std::to_string(f.height) + " " + pixelFormatName(f.format) + " " +
                   std::to_string(f.bitDepth) + "-bit differs from exposure 1 (" + std::to_string(f0.width) +
                   "x" + std::to_string(f0.height) + " " + pixelFormatName(f0.format) + " " +
                   std::to_string(f0.bitDepth) + "-bit)"};
    }
    if (!std::isfinite(exposures_us[j]) || exposures_us[j] <= 0.0) {
      return Error{"exposure " + std::to_string(j + 1) + ": time " + num(exposures_us[j]) + " us must be > 0"};
    }
  }
  const auto [lo, hi] = std::minmax_element(exposures_us.begin(), exposures_us.end());
  if (!(*hi > *lo)) return Error{"all exposure times are equal: the stack carries no response information"};
  return static_cast<std::size_t>(f0.width) * static_cast<std::size_t>(f0.height) *
         static_cast<std::size_t>(channelCount(f0.format));
}

// Knot coordinates of a code: g(z) = (1 - t) g[k] + t g[k + 1].
struct KnotPos {
  int k;
  double t;
};
KnotPos knotOf(double code, double top, int knots) {
  const double u = code * static_cast<double>(knots - 1) / top;
  int k = static_cast<int>(std::floor(u));
  k = std::clamp(k, 0, knots - 2);
  return {k, std::clamp(u - k, 0.0, 1.0)};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Patches

Result<PatchSet> parsePatches(std::string_view text, const std::string& source, int bits) {
  if (bits < 1 || bits > 16) return Error{source + ": bits " + std::to_string(bits) + " out of range [1, 16]"};
  PatchSet set;
  bool header = false;
  int lineNo = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    ++lineNo;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) continue;
    const std::string where = source + ":" + std::to_string(lineNo) + ": ";
    const std::vector<std::string_view> f = splitFields(line);
    if (!header) {
      if (f.size() != 3 || lower(f[0]) != "luminance" || lower(f[1]) != "code" || lower(f[2]) != "role") {
        return Error{where + "expected the header 'luminance,code,role', got '" + std::string(line) + "'"};
      }
      header = true;
      continue;
    }
    if (f.size() != 3) {
      return Error{where + std::to_string(f.size()) + " fields, expected 3 (luminance,code,role)"};
    }
    Patch p;
    p.line = lineNo;
    if (!parseDouble(f[0], p.luminance)) return Error{where + "luminance '" + std::string(f[0]) + "' is not a number"};
    if (!parseDouble(f[1], p.code)) return Error{where + "code '" + std::string(f[1]) + "' is not a number"};
    if (Status s = checkPatch(p, 0, bits); !s) {
      // checkPatch names "line N"; replace it with the file's own prefix.
      const std::string& m = s.error();
      return Error{where + m.substr(m.find(": ") + 2)};
    }
    const std::string role = lower(f[2]);
    if (role == "fit") {
      set.fit.push_back(p);
    } else if (role == "check") {
      set.check.push_back(p);
    } else {
      return Error{where + "role '" + std::string(f[2]) + "' is neither fit nor check"};
    }
  }
  if (!header) return Error{source + ": no patches (expected a header 'luminance,code,role' and rows)"};
  return set;
}

Result<PatchSet> readPatches(const std::filesystem::path& path, int bits) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{path.string() + ": cannot open"};
  std::ostringstream ss;
  ss << in.rdbuf();
  return parsePatches(ss.str(), path.string(), bits);
}

// ---------------------------------------------------------------------------------------------
// Logarithmic fit

double radianceAtCode(const Response& r, double code) {
  switch (r.model()) {
    case Response::Model::Identity: return code;
    case Response::Model::Logarithmic: return std::exp((code - r.b()) / r.a());
    case Response::Model::Linear: return code / r.scale();
    case Response::Model::Table: break;
  }
  // Table: linear interpolation between the two neighbouring codes, clamped to the range.
  const std::span<const float> lut = r.lut();
  if (lut.empty()) return code;
  if (lut.size() == 1) return static_cast<double>(lut[0]);
  const double top = static_cast<double>(lut.size() - 1);
  const double c = std::clamp(code, 0.0, top);
  const std::size_t i = std::min(static_cast<std::size_t>(c), lut.size() - 2);
  const double t = c - static_cast<double>(i);
  return (1.0 - t) * static_cast<double>(lut[i]) + t * static_cast<double>(lut[i + 1]);
}

Result<LogFit> fitLogResponse(std::span<const Patch> fit, int bits) {
  if (bits < 1 || bits > 16) return Error{"bits " + std::to_string(bits) + " out of range [1, 16]"};
  if (fit.size() < 2) {
    return Error{"the logarithmic fit needs at least 2 fit patches, got " + std::to_string(fit.size())};
  }
  for (std::size_t i = 0; i < fit.size(); ++i) {
    if (Status s = checkPatch(fit[i], i, bits); !s) return Error{s.error()};
  }
  // Centred sums: x = ln L, a = sum (x - mx)(c - mc) / sum (x - mx)^2, b = mc - a mx.
  const double n = static_cast<double>(fit.size());
  double mx = 0.0, mc = 0.0;
  for (const Patch& p : fit) {
    mx += std::log(p.luminance);
    mc += p.code;
  }
  mx /= n;
  mc /= n;
  double sxx = 0.0, sxc = 0.0;
  for (const Patch& p : fit) {
    const double dx = std::log(p.luminance) - mx;
    sxx += dx * dx;
    sxc += dx * (p.code - mc);
  }
  if (!(sxx > 1e-18 * n)) {
    return Error{"all fit patches have the same luminance: the slope is undetermined"};
  }
  LogFit out;
  out.bits = bits;
  out.a = sxc / sxx;
  out.b = mc - out.a * mx;
  if (!(out.a > 0.0) || !std::isfinite(out.b)) {
    return Error{"fitted slope a = " + num(out.a) + " is not > 0: codes do not rise with luminance"};
  }
  const Response r = out.response();
  double ss = 0.0;
  for (const Patch& p : fit) {
    PatchResidual res = residualOf(r, p);
    ss += res.codeResidual * res.codeResidual;
    out.maxRelativeError = std::max(out.maxRelativeError, std::abs(res.relativeError));
    out.residuals.push_back(res);
  }
  out.rmsCodeResidual = std::sqrt(ss / n);
  return out;
}

Result<std::vector<PatchResidual>> checkResponse(const Response& response, std::span<const Patch> check) {
  std::vector<PatchResidual> out;
  out.reserve(check.size());
  for (std::size_t i = 0; i < check.size(); ++i) {
    if (Status s = checkPatch(check[i], i, response.bits()); !s) return Error{"check " + s.error()};
    out.push_back(residualOf(response, check[i]));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Debevec-Malik

double hatWeight(double code, int bits) {
  // w(z) = 1 - |2 (z - m) / (zmax - 2 m) - 1|: 0 on [0, m] and [zmax - m, zmax], 1 at zmax / 2.
  const double top = maxCode(bits);
  const double m = hatMargin(bits);
  if (top - 2.0 * m <= 0.0) return 0.0;  // 1-bit codes: nothing is inside the margins
  return std::max(0.0, 1.0 - std::abs(2.0 * (code - m) / (top - 2.0 * m) - 1.0));
}

double hatMargin(int bits) { return std::max(1.0, std::floor((maxCode(bits) + 1.0) / 64.0)); }

Result<DebevecFit> fitDebevecMalik(std::span<const RawFrame> frames, std::span<const double> exposures_us,
                                   const DebevecOptions& options) {
  Result<std::size_t> count = checkExposureStack(frames, exposures_us);
  if (!count) return Error{count.error()};
  const std::size_t values = count.value();
  const int bits = frames.front().bitDepth;
  const double top = maxCode(bits);
  const int codes = 1 << bits;
  const int knots = options.knots > 0 ? std::min(options.knots, codes) : std::min(codes, 1024);
  if (knots < 3) return Error{"the curve needs at least 3 knots, got " + std::to_string(knots)};
  if (options.knots > kMaxKnots) {
    return Error{std::to_string(options.knots) + " knots, at most " + std::to_string(kMaxKnots)};
  }
  if (options.samples > kMaxSamples) {
    return Error{std::to_string(options.samples) + " samples, at most " + std::to_string(kMaxSamples) +
                 " (the normal equations are dense)"};
  }
  if (!std::isfinite(options.lambda) || options.lambda < 0.0) {
    return Error{"smoothness lambda " + num(options.lambda) + " must be finite and >= 0"};
  }
  const std::size_t P = frames.size();
  const double clampTop = top;
  auto code = [&](std::size_t j, std::size_t i) {
    return std::min(static_cast<double>(codeAt(frames[j], i)), clampTop);
  };

  // Step 1: deterministic samples. Candidates on a regular grid over all values; a candidate
  // needs >= 2 exposures with non-zero weight. They are sorted by their code sum (monotone in
  // E) and N are taken at evenly spaced values of that sum, so the radiance range is covered.
  int wanted = options.samples > 0
                   ? options.samples
                   : std::clamp(static_cast<int>(std::ceil(8.0 * knots / static_cast<double>(P - 1))), 50, 1000);
  const std::size_t stride = std::max<std::size_t>(1, values / (static_cast<std::size_t>(wanted) * 16));
  struct Candidate {
    double sum;
    std::size_t index;
  };
  std::vector<Candidate> cand;
  for (std::size_t i = 0; i < values; i += stride) {
    int useful = 0;
    double sum = 0.0;
    for (std::size_t j = 0; j < P; ++j) {
      const double z = code(j, i);
      sum += z;
      useful += hatWeight(z, bits) > 0.0 ? 1 : 0;
    }
    if (useful >= 2) cand.push_back({sum, i});
  }
  if (cand.size() < 2) {
    return Error{"fewer than 2 pixels are well exposed in 2 or more exposures: no response can be fitted"};
  }
  std::stable_sort(cand.begin(), cand.end(), [](const Candidate& x, const Candidate& y) { return x.sum < y.sum; });
  wanted = std::min<int>(wanted, static_cast<int>(cand.size()));
  std::vector<std::size_t> samples;
  std::vector<bool> taken(cand.size(), false);
  const double lo = cand.front().sum, hi = cand.back().sum;
  for (int k = 0; k < wanted; ++k) {
    const double target = lo + (hi - lo) * (k + 0.5) / wanted;
    auto it = std::lower_bound(cand.begin(), cand.end(), target,
                               [](const Candidate& c, double v) { return c.sum < v; });
    std::size_t at = static_cast<std::size_t>(it - cand.begin());
    if (at >= cand.size()) at = cand.size() - 1;
    std::size_t pick = at;
    // The nearest candidate not yet taken, searching outwards.
    for (std::size_t d = 0; d < cand.size(); ++d) {
      if (at + d < cand.size() && !taken[at + d]) { pick = at + d; break; }
      if (d <= at && !taken[at - d]) { pick = at - d; break; }
    }
    if (taken[pick]) break;
    taken[pick] = true;
    samples.push_back(cand[pick].index);
  }
  const std::size_t N = samples.size();
  const std::size_t K = static_cast<std::size_t>(knots);
  const std::size_t n = K + N;

  // Step 2: normal equations M x = r of the weighted least squares, rows added one at a time.
  cv::Mat M = cv::Mat::zeros(static_cast<int>(n), static_cast<int>(n), CV_64F);
  cv::Mat rhs = cv::Mat::zeros(static_cast<int>(n), 1, CV_64F);
  auto addRow = [&](std::span<const std::pair<std::size_t, double>> coef, double b) {
    for (const auto& [i, ci] : coef) {
      double* row = M.ptr<double>(static_cast<int>(i));
      for (const auto& [k, ck] : coef) row[k] += ci * ck;
      rhs.at<double>(static_cast<int>(i)) += ci * b;
    }
  };
  std::vector<double> logDt(P);
  for (std::size_t j = 0; j < P; ++j) logDt[j] = std::log(exposures_us[j]);
  // Data rows: w(Z_ij) [g(Z_ij) - ln E_i] = w(Z_ij) ln dt_j, each scaled by 1 / sqrt(count) so
  // that the objective is mean data residual^2 + lambda mean smoothness residual^2 (lambda does
  // not depend on the number of samples or knots).
  int equations = 0;
  for (std::size_t s = 0; s < N; ++s) {
    for (std::size_t j = 0; j < P; ++j) equations += hatWeight(code(j, samples[s]), bits) > 0.0 ? 1 : 0;
  }
  if (equations == 0) return Error{"no sample is well exposed: no response can be fitted"};
  const double dataScale = 1.0 / std::sqrt(static_cast<double>(equations));
  for (std::size_t s = 0; s < N; ++s) {
    for (std::size_t j = 0; j < P; ++j) {
      const double z = code(j, samples[s]);
      const double w = dataScale * hatWeight(z, bits);
      if (w <= 0.0) continue;
      const KnotPos kp = knotOf(z, top, knots);
      const std::pair<std::size_t, double> coef[3] = {{static_cast<std::size_t>(kp.k), w * (1.0 - kp.t)},
                                                      {static_cast<std::size_t>(kp.k) + 1, w * kp.t},
                                                      {K + s, -w}};
      addRow(coef, w * logDt[j]);
    }
  }
  // Smoothness rows: sqrt(lambda) v(k) [g(k-1) - 2 g(k) + g(k+1)] = 0, with the untrimmed hat
  // v(k) = 1 - |2 k / (K - 1) - 1| > 0 on every interior knot, so that the knots no data reach
  // (the trimmed ends) follow the curve's continuation and the system stays regular.
  const double sl = std::sqrt(options.lambda / static_cast<double>(K - 2));
  for (std::size_t k = 1; k + 1 < K; ++k) {
    const double v = 1.0 - std::abs(2.0 * static_cast<double>(k) / static_cast<double>(K - 1) - 1.0);
    const double w = sl * v * v;
    const std::pair<std::size_t, double> coef[3] = {{k - 1, w}, {k, -2.0 * w}, {k + 1, w}};
    addRow(coef, 0.0);
  }
  // Gauge: g(middle knot) = 0 (any weight fixes it; 1 keeps M well scaled).
  const std::size_t mid = K / 2;
  const std::pair<std::size_t, double> gauge[1] = {{mid, 1.0}};
  addRow(gauge, 0.0);

  cv::Mat x;
  if (!cv::solve(M, rhs, x, cv::DECOMP_CHOLESKY) && !cv::solve(M, rhs, x, cv::DECOMP_SVD)) {
    return Error{"the Debevec-Malik system is singular: too few well-exposed samples"};
  }
  DebevecFit out;
  out.g.resize(K);
  for (std::size_t k = 0; k < K; ++k) out.g[k] = x.at<double>(static_cast<int>(k));
  for (double v : out.g) {
    if (!std::isfinite(v)) return Error{"the Debevec-Malik solution is not finite"};
  }

  // Step 3: residuals of the data equations, in ln units.
  double ss = 0.0, wss = 0.0, ww = 0.0;
  for (std::size_t s = 0; s < N; ++s) {
    const double lnE = x.at<double>(static_cast<int>(K + s));
    for (std::size_t j = 0; j < P; ++j) {
      const double z = code(j, samples[s]);
      const double w = hatWeight(z, bits);
      if (w <= 0.0) continue;
      const KnotPos kp = knotOf(z, top, knots);
      const double g = (1.0 - kp.t) * out.g[static_cast<std::size_t>(kp.k)] + kp.t * out.g[static_cast<std::size_t>(kp.k) + 1];
      const double r = g - lnE - logDt[j];
      ss += r * r;
      wss += w * w * r * r;
      ww += w * w;
    }
  }
  out.samples = static_cast<int>(N);
  out.equations = equations;
  out.rmsResidual = equations > 0 ? std::sqrt(ss / equations) : 0.0;
  out.weightedRmsResidual = ww > 0.0 ? std::sqrt(wss / ww) : 0.0;

  // Step 4: g non-decreasing (the ends, fixed by smoothness alone, may bend back).
  for (std::size_t k = 1; k < K; ++k) {
    if (out.g[k] < out.g[k - 1]) {
      out.g[k] = out.g[k - 1];
      ++out.monotoneFixes;
    }
  }
  // Step 5: the table over every code, exp(g(z)).
  std::vector<float> table(static_cast<std::size_t>(codes));
  for (int z = 0; z < codes; ++z) {
    const KnotPos kp = knotOf(static_cast<double>(z), top, knots);
    const double g = (1.0 - kp.t) * out.g[static_cast<std::size_t>(kp.k)] + kp.t * out.g[static_cast<std::size_t>(kp.k) + 1];
    const double e = std::exp(g);
    table[static_cast<std::size_t>(z)] = e >= static_cast<double>(FLT_MAX) ? FLT_MAX : static_cast<float>(e);
  }
  for (std::size_t z = 1; z < table.size(); ++z) table[z] = std::max(table[z], table[z - 1]);
  if (Status s = checkTable(table, bits); !s) return Error{"recovered curve: " + s.error()};
  out.response = Response::table(std::move(table), bits);
  return out;
}

Result<Image> mergeExposures(std::span<const RawFrame> frames, std::span<const double> exposures_us,
                             const Response& response) {
  Result<std::size_t> count = checkExposureStack(frames, exposures_us);
  if (!count) return Error{count.error()};
  const RawFrame& f0 = frames.front();
  const int bits = f0.bitDepth;
  if (response.model() != Response::Model::Identity && response.bits() != bits) {
    return Error{std::to_string(bits) + "-bit frames, the response is for " + std::to_string(response.bits()) + " bits"};
  }
  const std::size_t P = frames.size();
  const std::size_t codes = std::size_t{1} << static_cast<unsigned>(bits);
  // Per code: ln L(z) (NaN where L = 0) and the hat weight.
  std::vector<double> lnL(codes), weight(codes);
  for (std::size_t z = 0; z < codes; ++z) {
    const double L = static_cast<double>(response.radiance(static_cast<std::uint32_t>(z)));
    lnL[z] = L > 0.0 && std::isfinite(L) ? std::log(L) : std::nan("");
    weight[z] = std::isnan(lnL[z]) ? 0.0 : hatWeight(static_cast<double>(z), bits);
  }
  std::vector<double> logDt(P);
  for (std::size_t j = 0; j < P; ++j) logDt[j] = std::log(exposures_us[j]);
  const double middle = maxCode(bits) / 2.0;

  const int channels = channelCount(f0.format);
  const std::size_t pixels = static_cast<std::size_t>(f0.width) * static_cast<std::size_t>(f0.height);
  Image out;
  out.width = f0.width;
  out.height = f0.height;
  out.rgb.assign(3 * pixels, 0.0f);
  for (std::size_t i = 0; i < count.value(); ++i) {
    // ln E = sum_j w(Z_j) (ln L(Z_j) - ln dt_j) / sum_j w(Z_j).
    double sw = 0.0, swl = 0.0;
    std::size_t best = P;
    double bestDist = 0.0;
    for (std::size_t j = 0; j < P; ++j) {
      const std::size_t z = std::min<std::size_t>(codeAt(frames[j], i), codes - 1);
      const double w = weight[z];
      if (w > 0.0) {
        sw += w;
        swl += w * (lnL[z] - logDt[j]);
      }
      const double d = std::abs(static_cast<double>(z) - middle);
      // Ties (the same code in several frames): bright codes take the shortest exposure,
      // dark ones the longest.
      const bool tieWins = best < P && d == bestDist &&
                           (static_cast<double>(z) > middle ? exposures_us[j] < exposures_us[best]
                                                            : exposures_us[j] > exposures_us[best]);
      if (!std::isnan(lnL[z]) && (best == P || d < bestDist || tieWins)) {
        best = j;
        bestDist = d;
      }
    }
    double lnE = 0.0;
    bool have = true;
    if (sw > 0.0) {
      lnE = swl / sw;
    } else if (best < P) {
      lnE = lnL[std::min<std::size_t>(codeAt(frames[best], i), codes - 1)] - logDt[best];
    } else {
      have = false;
    }
    const double e = have ? std::exp(lnE) : 0.0;
    const float v = e >= static_cast<double>(FLT_MAX) ? FLT_MAX : static_cast<float>(e);
    if (channels == 1) {
      out.rgb[3 * i] = out.rgb[3 * i + 1] = out.rgb[3 * i + 2] = v;
    } else {
      out.rgb[i] = v;
    }
  }
  sanitize(out.rgb);
  return out;
}

Result<RawFrame> readExposureImage(const std::filesystem::path& path, int bits) {
  const std::string name = path.string();
  Result<RawFrame> read = readImageFrame(path);  // the files: source's reader
  if (!read) return read;
  RawFrame& f = read.value();
  if (f.format == PixelFormat::RgbFloat) {
    return Error{name + ": not an 8- or 16-bit integer image (float files are radiance already)"};
  }
  const int container = f.bitDepth;
  if (bits == 0) bits = container;
  if (bits < 1 || bits > container) {
    return Error{name + ": " + std::to_string(bits) + " bits do not fit its " + std::to_string(container) +
                 "-bit samples"};
  }
  f.bitDepth = bits;
  if (bits < container) {
    std::uint32_t most = 0;
    if (container == 8) {
      for (std::uint8_t v : f.data) most = std::max<std::uint32_t>(most, v);
    } else {
      for (std::size_t k = 0; k + 1 < f.data.size(); k += 2) {
        std::uint16_t v = 0;
        std::memcpy(&v, f.data.data() + k, 2);
        most = std::max<std::uint32_t>(most, v);
      }
    }
    if (most > maxCode(bits)) {
      return Error{name + ": code " + std::to_string(most) + " above the " + std::to_string(bits) +
                   "-bit range 0.." + num(maxCode(bits))};
    }
  }
  return read;
}

}  // namespace ls::capture
