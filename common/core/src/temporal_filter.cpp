#include "ls/core/temporal_filter.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>

#include "ls/core/check.h"
#include "ls/core/sanitize.h"

namespace ls {
namespace {

constexpr float kMaxRgb = std::numeric_limits<float>::max();  // output clamp

double sanitizeFps(double fps) {
  if (!std::isfinite(fps)) return kPaperFps;
  return std::clamp(fps, 1.0, 1000.0);
}

// A valid rgb component is finite and >= 0; anything else (NaN, Inf, < 0) becomes 0.
inline float cleanRgb(float c) { return sanitizeRadiance(c); }

// The vec3 arrays of a LightSet as flat x, y, z floats.
static_assert(sizeof(glm::vec3) == 3 * sizeof(float));
const float* floats(const std::vector<glm::vec3>& v) { return reinterpret_cast<const float*>(v.data()); }
float* floats(std::vector<glm::vec3>& v) { return reinterpret_cast<float*>(v.data()); }

// Per-channel sums of a flat rgb array in double. Twelve accumulators (4 lights x 3 channels)
// keep each sum in order and let the loop vectorise; accumulator j holds channel j % 3.
template <bool kClean>
glm::dvec3 channelSums(const float* rgb, std::size_t n3) {
  double acc[12] = {};
  const std::size_t body = n3 - n3 % 12;
  for (std::size_t k = 0; k < body; k += 12)
    for (std::size_t j = 0; j < 12; ++j)
      acc[j] += static_cast<double>(kClean ? cleanRgb(rgb[k + j]) : rgb[k + j]);
  for (std::size_t k = body; k < n3; ++k) acc[k - body] += static_cast<double>(cleanRgb(rgb[k]));
  return {acc[0] + acc[3] + acc[6] + acc[9], acc[1] + acc[4] + acc[7] + acc[10],
          acc[2] + acc[5] + acc[8] + acc[11]};
}

// Per-stage factor a of y += a (x - y) such that two equal stages are -3 dB at omega:
// |H1|^2 = a^2 / (1 - 2p cos w + p^2) = 1/sqrt2 with p = 1 - a, the root p in [0, 1) of
// (sqrt2 - 1) p^2 + 2 (cos w - sqrt2) p + (sqrt2 - 1) = 0.
double iirAlphaFor(double omega) {
  const double a = std::numbers::sqrt2 - 1.0;
  const double b = 2.0 * (std::cos(omega) - std::numbers::sqrt2);
  const double p = (-b - std::sqrt(std::max(b * b - 4.0 * a * a, 0.0))) / (2.0 * a);
  return 1.0 - std::clamp(p, 0.0, 1.0 - 1e-9);
}

}  // namespace

FilterKind kindFor(double fps) {
  return std::abs(fps - kPaperFps) <= 0.5 ? FilterKind::PaperFir21Hz : FilterKind::DesignedFir;
}

NameTable<FilterChoice> filterChoiceNames() {
  static constexpr NamedValue<FilterChoice> kNames[] = {
      {"fir", FilterChoice::Fir}, {"iir", FilterChoice::Iir}, {"none", FilterChoice::None}};
  return kNames;
}

std::string_view filterChoiceName(FilterChoice c) { return nameOf(filterChoiceNames(), c); }

std::optional<FilterChoice> parseFilterChoice(std::string_view name) {
  return valueNamed(filterChoiceNames(), name);
}

FilterKind filterKindFor(FilterChoice choice, double fps) {
  switch (choice) {
    case FilterChoice::Fir: return kindFor(fps);
    case FilterChoice::Iir: return FilterKind::Iir;
    case FilterChoice::None: return FilterKind::None;
  }
  return kindFor(fps);
}

TemporalFilter::TemporalFilter(const TemporalFilterOptions& options)
    : options_(options),
      kind_(options.kind),
      fps_(sanitizeFps(options.fps)),
      w_(options.perLightPower ? (options.perLightExtent ? 7 : 6) : 3) {
  if (!(options_.gapFactor >= 1.0) || !std::isfinite(options_.gapFactor)) options_.gapFactor = 1.5;
  if (!(options_.minFilteredNorm >= 0.0f)) options_.minFilteredNorm = 1e-3f;
  switch (kind_) {
    case FilterKind::PaperFir21Hz: {
      const std::span<const double> t = paperTaps();
      taps_.assign(t.begin(), t.end());
      break;
    }
    case FilterKind::DesignedFir:
      taps_ = designLowpassFir(firSpecFor(fps_)).taps;
      break;
    case FilterKind::Iir: {
      // Cutoff: the pass-band edge rule of firSpecFor, min(7 Hz, fps / 3).
      const double fc = firSpecFor(fps_).passHz;
      alpha_ = iirAlphaFor(2.0 * std::numbers::pi * fc / fps_);
      break;
    }
    case FilterKind::None:
      break;
  }
  if (!taps_.empty()) {
    length_ = taps_.size();
    tapsF_.resize(length_);
    for (std::size_t k = 0; k < length_; ++k) tapsF_[k] = static_cast<float>(taps_[k]);
    powerHist_.assign(length_, glm::dvec3(0.0));
  }
}

void TemporalFilter::reset() {
  started_ = false;
  count_ = 0;
  head_ = 0;
}

double TemporalFilter::delayFrames() const {
  switch (kind_) {
    case FilterKind::PaperFir21Hz:
    case FilterKind::DesignedFir:
      return 0.5 * static_cast<double>(length_ - 1);
    case FilterKind::Iir:
      // Each stage y[n] = a x[n] + p y[n-1] delays DC by p / (1 - p); two stages.
      return 2.0 * (1.0 - alpha_) / alpha_;
    case FilterKind::None:
      break;
  }
  return 0.0;
}

double TemporalFilter::attenuationDb(double freqHz) const {
  if (!taps_.empty()) return ls::attenuationDb(taps_, freqHz, fps_);
  if (kind_ != FilterKind::Iir) return 0.0;
  // |H| = |H1|^2 = a^2 / (1 - 2p cos w + p^2).
  const double p = 1.0 - alpha_;
  const double w = 2.0 * std::numbers::pi * freqHz / fps_;
  const double h = alpha_ * alpha_ / (1.0 - 2.0 * p * std::cos(w) + p * p);
  return -20.0 * std::log10(std::max(h, 1e-15));
}

std::size_t TemporalFilter::gapFillLimitFrames() const {
  switch (kind_) {
    case FilterKind::PaperFir21Hz:
    case FilterKind::DesignedFir:
      return length_;
    case FilterKind::Iir: {
      const double p = 1.0 - alpha_;
      if (p <= 1e-12) return 1;
      return std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(std::log(1e-3) / std::log(p))));
    }
    case FilterKind::None:
      break;
  }
  return 0;
}

void TemporalFilter::handleTime(std::uint64_t t_ns) {
  restart_ = false;
  if (!started_ || t_ns < lastTime_) {
    restart_ = true;
    lastTime_ = t_ns;
    return;
  }
  // Missing frames: k = round(dt / period) - 1 when dt > gapFactor periods.
  const double period = 1e9 / fps_;
  const double dt = static_cast<double>(t_ns - lastTime_);
  lastTime_ = t_ns;
  if (dt <= options_.gapFactor * period) return;
  const double k = std::max(1.0, std::round(dt / period) - 1.0);
  frame_.missingFrames = k >= 1e18 ? static_cast<std::size_t>(1e18) : static_cast<std::size_t>(k);
  if (kind_ == FilterKind::None) return;  // no history to fill
  if (frame_.missingFrames > gapFillLimitFrames()) {
    restart_ = true;
    return;
  }
  // Fill: repeat the last frame k times, as if the camera had held the picture.
  frame_.filledFrames = frame_.missingFrames;
  const std::size_t n3 = w_ * count_;
  for (std::size_t j = 0; j < frame_.filledFrames; ++j) {
    if (kind_ == FilterKind::Iir) {
      stepIir(prev_.data(), curPower_);
      continue;
    }
    const std::size_t from = head_;
    head_ = (head_ + 1) % length_;
    if (n3 > 0) std::memcpy(slot(head_), slot(from), n3 * sizeof(float));
    powerHist_[head_] = powerHist_[from];
  }
}

void TemporalFilter::ensureCapacity(std::size_t n) {
  if (n <= capacity_) return;
  const std::size_t cap = std::max(n, 2 * capacity_);
  if (!taps_.empty()) {
    // Re-lay the history with the new stride, keeping the first w * count_ floats of each slot.
    std::vector<float> h(length_ * w_ * cap, 0.0f);
    for (std::size_t s = 0; s < length_; ++s)
      std::copy_n(hist_.begin() + static_cast<std::ptrdiff_t>(s * w_ * capacity_), w_ * count_,
                  h.begin() + static_cast<std::ptrdiff_t>(s * w_ * cap));
    hist_.swap(h);
  }
  capacity_ = cap;
  cur_.resize(w_ * cap);
  acc_.resize(w_ * cap);
  if (kind_ == FilterKind::Iir) {
    s1_.resize(w_ * cap);
    s2_.resize(w_ * cap);
  }
  prev_.resize(w_ * cap);
}

void TemporalFilter::sanitizeInput(const LightSet& in, std::span<const float> extent,
                                   const glm::dvec3& power, const float* prev) {
  const std::size_t n = in.size();
  const std::size_t known = restart_ ? 0 : count_;  // lights with a previous input
  const float* src = floats(in.direction);
  float* dst = cur_.data();
  // Fast pass: copy, and count directions that are not unit length to 1e-4 (NaN fails too).
  if (w_ == 3) {
    if (n > 0) std::memcpy(dst, src, 3 * n * sizeof(float));
  } else {
    for (std::size_t i = 0; i < n; ++i) std::memcpy(dst + w_ * i, src + 3 * i, 3 * sizeof(float));
  }
  std::size_t offUnit = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float x = src[3 * i], y = src[3 * i + 1], z = src[3 * i + 2];
    const float len2 = x * x + y * y + z * z;
    offUnit += !((len2 > 1.0f - 1e-4f) & (len2 < 1.0f + 1e-4f));
  }
  std::size_t bad = 0;
  if (offUnit > 0) {
    // Slow pass: renormalise what is off unit length, replace what cannot be.
    for (std::size_t i = 0; i < n; ++i) {
      glm::vec3 d(src[3 * i], src[3 * i + 1], src[3 * i + 2]);
      float len2 = glm::dot(d, d);
      if (len2 > 1.0f - 1e-4f && len2 < 1.0f + 1e-4f) continue;
      if (!std::isfinite(len2) && std::isfinite(d.x) && std::isfinite(d.y) && std::isfinite(d.z)) {
        // Finite but too long to square: scale by the largest component first.
        d /= std::max(std::abs(d.x), std::max(std::abs(d.y), std::abs(d.z)));
        len2 = glm::dot(d, d);
      }
      float* c = dst + w_ * i;
      if (std::isfinite(len2) && len2 >= 1e-12f) {
        const float r = 1.0f / std::sqrt(len2);
        c[0] = d.x * r;
        c[1] = d.y * r;
        c[2] = d.z * r;
      } else {
        ++bad;
        const bool hasPrev = i < known;
        c[0] = hasPrev ? prev[w_ * i] : 0.0f;
        c[1] = hasPrev ? prev[w_ * i + 1] : 0.0f;
        c[2] = hasPrev ? prev[w_ * i + 2] : 1.0f;
      }
    }
  }
  // rgb: Sum of the sanitised values per channel (NaN, Inf, < 0 count as 0).
  const float* rgb = floats(in.rgb);
  const std::size_t n3 = 3 * n;
  std::size_t badRgb = 0;
  for (std::size_t k = 0; k < n3; ++k) {
    const float c = rgb[k];
    badRgb += !isValidRadiance(c);  // NaN, Inf, < 0 (-0 is valid)
  }
  bad += badRgb;
  rgbClean_ = badRgb == 0;
  const glm::dvec3 sum = rgbClean_ ? channelSums<false>(rgb, n3) : channelSums<true>(rgb, n3);
  if (w_ >= 6) {
    // Per-light power: the sanitised rgb is filtered beside the direction.
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t c = 0; c < 3; ++c) dst[w_ * i + 3 + c] = cleanRgb(rgb[3 * i + c]);
  }
  if (w_ == 7) {
    // Per-light extent, as its square (the second moment); missing, < 0 or not finite: 0.
    const bool has = extent.size() == n;
    for (std::size_t i = 0; i < n; ++i) {
      const float a = has ? extent[i] : 0.0f;
      dst[7 * i + 6] = (a > 0.0f && a <= 4.0f) ? a * a : 0.0f;
    }
  }
  for (int ch = 0; ch < 3; ++ch) {
    if (isValidRadiance(power[ch])) {
      curPower_[ch] = power[ch];
    } else {
      curPower_[ch] = sum[ch];
      ++bad;
    }
  }
  sumRgb_ = sum;
  frame_.sanitizedValues = bad;
}

void TemporalFilter::pushFir(bool restart) {
  const std::size_t n3 = w_ * countNew_;
  const std::size_t next = (head_ + 1) % length_;
  head_ = next;
  if (n3 > 0) std::memcpy(slot(head_), cur_.data(), n3 * sizeof(float));
  powerHist_[head_] = curPower_;
  // Start-up padding: the whole history (or the new lights' part of it) is the first value.
  const std::size_t from = restart ? 0 : w_ * count_;
  if (from < n3) {
    for (std::size_t s = 0; s < length_; ++s)
      if (s != head_) std::memcpy(slot(s) + from, cur_.data() + from, (n3 - from) * sizeof(float));
  }
  if (restart) std::fill(powerHist_.begin(), powerHist_.end(), curPower_);
}

void TemporalFilter::stepIir(const float* x, const glm::dvec3& p) {
  // Two equal one-pole stages: s1 += a (x - s1), s2 += a (s1 - s2).
  const float a = static_cast<float>(alpha_);
  float* s1 = s1_.data();
  float* s2 = s2_.data();
  const std::size_t n3 = w_ * count_;
  for (std::size_t k = 0; k < n3; ++k) {
    s1[k] += a * (x[k] - s1[k]);
    s2[k] += a * (s1[k] - s2[k]);
  }
  pw1_ += alpha_ * (p - pw1_);
  pw2_ += alpha_ * (pw1_ - pw2_);
}

void TemporalFilter::writeOutput(const LightSet& in, const float* filtered, const float* newest,
                                 const glm::dvec3& pf, LightSet& out) {
  const std::size_t n = in.size();
  out.direction.resize(n);
  out.rgb.resize(n);
  float* od = floats(out.direction);
  // Direction: normalise the filtered vector, or the newest input where it cancels.
  const std::size_t w = w_;
  if (kind_ == FilterKind::None) {
    for (std::size_t i = 0; i < n; ++i) std::memcpy(od + 3 * i, newest + w * i, 3 * sizeof(float));
  } else {
    const float eps2 = std::max(options_.minFilteredNorm * options_.minFilteredNorm, 1e-30f);
    std::size_t fallbacks = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const float x = filtered[w * i], y = filtered[w * i + 1], z = filtered[w * i + 2];
      const float len2 = x * x + y * y + z * z;
      const float r = 1.0f / std::sqrt(std::max(len2, 1e-30f));
      od[3 * i] = x * r;
      od[3 * i + 1] = y * r;
      od[3 * i + 2] = z * r;
      fallbacks += !(len2 >= eps2);
    }
    if (fallbacks > 0) {
      for (std::size_t i = 0; i < n; ++i) {
        const float* v = filtered + w * i;
        if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] >= eps2) continue;
        std::memcpy(od + 3 * i, newest + w * i, 3 * sizeof(float));
      }
    }
    frame_.directionFallbacks = fallbacks;
  }
  if (w >= 6) {
    writePerLightPower(filtered, pf, out);
    return;
  }
  // Power: clamp Pf >= 0, then rgb_i,c = in_i,c * Pf_c / Sum in_c (or Pf_c / n if Sum in_c = 0).
  glm::dvec3 p(0.0), scale(0.0), share(0.0);
  for (int ch = 0; ch < 3; ++ch) {
    p[ch] = sanitizeRadiance(pf[ch]);
    if (sumRgb_[ch] > 0.0)
      scale[ch] = p[ch] / sumRgb_[ch];
    else if (n > 0)
      share[ch] = p[ch] / static_cast<double>(n);
  }
  const float* rgb = floats(in.rgb);
  float* orgb = floats(out.rgb);
  const double big = std::max(std::max(p.x, std::max(p.y, p.z)),
                              std::max(scale.x, std::max(scale.y, scale.z)));
  if (big < 1e37) {
    // Float path: in_i <= Sum in, so in_i * scale <= Pf stays far from overflow.
    const float sc0 = static_cast<float>(scale.x), sc1 = static_cast<float>(scale.y),
                sc2 = static_cast<float>(scale.z);
    const float sh0 = static_cast<float>(share.x), sh1 = static_cast<float>(share.y),
                sh2 = static_cast<float>(share.z);
    if (rgbClean_) {
      for (std::size_t i = 0; i < n; ++i) {
        orgb[3 * i] = rgb[3 * i] * sc0 + sh0;
        orgb[3 * i + 1] = rgb[3 * i + 1] * sc1 + sh1;
        orgb[3 * i + 2] = rgb[3 * i + 2] * sc2 + sh2;
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        orgb[3 * i] = cleanRgb(rgb[3 * i]) * sc0 + sh0;
        orgb[3 * i + 1] = cleanRgb(rgb[3 * i + 1]) * sc1 + sh1;
        orgb[3 * i + 2] = cleanRgb(rgb[3 * i + 2]) * sc2 + sh2;
      }
    }
  } else {
    for (std::size_t k = 0; k < 3 * n; ++k) {
      const int ch = static_cast<int>(k % 3);
      const double v = static_cast<double>(cleanRgb(rgb[k])) * scale[ch] + share[ch];
      orgb[k] = static_cast<float>(std::min(v, static_cast<double>(kMaxRgb)));
    }
  }
  lastPower_ = n > 0 ? p : glm::dvec3(0.0);
}

void TemporalFilter::writePerLightPower(const float* filtered, const glm::dvec3& pf,
                                       LightSet& out) {
  // rgb_i,c = f_i,c * Pf_c / Sum_j f_j,c with f_i = max(0, filtered rgb of light i) (the FIR's
  // negative taps may undershoot), or Pf_c / n where Sum_j f_j,c = 0.
  const std::size_t n = out.size();
  float* orgb = floats(out.rgb);
  double acc[6] = {};
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t c = 0; c < 3; ++c) {
      const float f = std::max(filtered[w_ * i + 3 + c], 0.0f);
      orgb[3 * i + c] = f;
      acc[(i & 1) * 3 + c] += static_cast<double>(f);
    }
  }
  glm::dvec3 p(0.0);
  for (int ch = 0; ch < 3; ++ch) {
    p[ch] = sanitizeRadiance(pf[ch]);
    const double sum = acc[ch] + acc[3 + ch];
    const double scale = sum > 0.0 ? p[ch] / sum : 0.0;
    const double share = sum > 0.0 || n == 0 ? 0.0 : p[ch] / static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) {
      float& o = orgb[3 * i + static_cast<std::size_t>(ch)];
      const double v = static_cast<double>(o) * scale + share;
      o = static_cast<float>(std::min(v, static_cast<double>(kMaxRgb)));
    }
  }
  lastPower_ = n > 0 ? p : glm::dvec3(0.0);
}

void TemporalFilter::process(const LightSet& in, const glm::dvec3& power,
                             std::uint64_t capture_time_ns, LightSet& out) {
  run(in, {}, power, capture_time_ns, out, nullptr);
}

void TemporalFilter::process(const LightSet& in, std::span<const float> extent,
                             const glm::dvec3& power, std::uint64_t capture_time_ns, LightSet& out,
                             std::vector<float>& extentOut) {
  run(in, extent, power, capture_time_ns, out, &extentOut);
}

void TemporalFilter::run(const LightSet& in, std::span<const float> extent,
                         const glm::dvec3& power, std::uint64_t capture_time_ns, LightSet& out,
                         std::vector<float>* extentOut) {
  frame_ = TemporalFilterFrame{};
  const std::size_t n = in.size();
  handleTime(capture_time_ns);
  if (restart_) {
    frame_.historyReset = true;
    count_ = 0;
  }
  ensureCapacity(n);
  LS_DCHECK(capacity_ >= n && cur_.size() >= w_ * n && prev_.size() >= w_ * n);
  countNew_ = n;
  const bool fir = !taps_.empty();
  LS_DCHECK(!fir || hist_.size() >= length_ * w_ * capacity_);
  sanitizeInput(in, extent, power, fir ? slot(head_) : prev_.data());
  if (!restart_ && n > count_) frame_.newLights = n - count_;

  glm::dvec3 pf(0.0);
  const float* filtered = cur_.data();
  const std::size_t n3 = w_ * n;
  if (fir) {
    pushFir(restart_);
    // acc = Sum_k w_k d[t-k], contiguous per tap.
    float* acc = acc_.data();
    {
      const float w = tapsF_[0];
      const float* h = slot(head_);
      for (std::size_t j = 0; j < n3; ++j) acc[j] = w * h[j];
      pf = taps_[0] * powerHist_[head_];
    }
    for (std::size_t k = 1; k < length_; ++k) {
      const std::size_t s = slotBack(k);
      const float w = tapsF_[k];
      const float* h = slot(s);
      for (std::size_t j = 0; j < n3; ++j) acc[j] += w * h[j];
      pf += taps_[k] * powerHist_[s];
    }
    filtered = acc;
    count_ = n;
  } else if (kind_ == FilterKind::Iir) {
    // Start-up padding: states of the whole set (or of the new lights) start at the input.
    const std::size_t from = restart_ ? 0 : w_ * count_;
    if (from < n3) {
      std::copy(cur_.begin() + static_cast<std::ptrdiff_t>(from),
                cur_.begin() + static_cast<std::ptrdiff_t>(n3),
                s1_.begin() + static_cast<std::ptrdiff_t>(from));
      std::copy(cur_.begin() + static_cast<std::ptrdiff_t>(from),
                cur_.begin() + static_cast<std::ptrdiff_t>(n3),
                s2_.begin() + static_cast<std::ptrdiff_t>(from));
    }
    if (restart_) pw1_ = pw2_ = curPower_;
    count_ = n;
    stepIir(cur_.data(), curPower_);
    std::copy_n(cur_.begin(), n3, prev_.begin());
    filtered = s2_.data();
    pf = pw2_;
  } else {
    count_ = n;
    std::copy_n(cur_.begin(), n3, prev_.begin());
    pf = curPower_;
  }
  writeOutput(in, filtered, cur_.data(), pf, out);
  if (extentOut) {
    if (w_ == 7) {
      extentOut->resize(n);
      for (std::size_t i = 0; i < n; ++i)
        (*extentOut)[i] = std::sqrt(std::max(filtered[7 * i + 6], 0.0f));
    } else {
      extentOut->clear();
    }
  }
  LS_DCHECK(out.size() == n && count_ == n);
  started_ = true;
}

LightSet TemporalFilter::process(const LightSet& in, const glm::dvec3& power,
                                 std::uint64_t capture_time_ns) {
  LightSet out;
  process(in, power, capture_time_ns, out);
  return out;
}

}  // namespace ls
