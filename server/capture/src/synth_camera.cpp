#include "ls/capture/synth_camera.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <system_error>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ls/core/mapping.h"
#include "ls/io/image_io.h"

namespace ls::capture {
namespace {

constexpr std::uint32_t kOutside = std::numeric_limits<std::uint32_t>::max();

// Counter-based random numbers: splitmix64 of (stream, index), so any frame, pixel and
// channel can be generated alone and in any order.
std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A pair of independent N(0,1) values from one 64-bit key (Box-Muller).
std::pair<double, double> gaussianPair(std::uint64_t key) {
  const std::uint64_t r1 = splitmix(key);
  const std::uint64_t r2 = splitmix(r1 ^ 0xD1B54A32D192ED03ull);
  const double u1 = (static_cast<double>(r1 >> 11) + 0.5) * 0x1.0p-53;  // (0, 1)
  const double u2 = static_cast<double>(r2 >> 11) * 0x1.0p-53;          // [0, 1)
  const double m = std::sqrt(-2.0 * std::log(u1));
  return {m * std::cos(kTwoPi * u2), m * std::sin(kTwoPi * u2)};
}

std::uint64_t streamKey(std::uint64_t seed, std::uint64_t stream) {
  return splitmix(splitmix(seed) ^ (stream * 0xA24BAED4963EE407ull));
}

// Fine cell index of a pixel position, kOutside beyond the image circle or below the horizon.
std::uint32_t sampleCell(const FisheyeLens& lens, double x, double y, int fineW, int fineH) {
  const std::optional<glm::dvec3> w = lens.unproject({x, y});
  if (!w || !(w->z >= 0.0)) return kOutside;
  const Cell c = directionToPolarCell(*w, fineW, fineH);
  return static_cast<std::uint32_t>(c.i) * static_cast<std::uint32_t>(fineW) +
         static_cast<std::uint32_t>(c.j);
}

double maxValue(const PolarMap& m) {
  float mx = 0.0f;
  for (float v : m.rgb) mx = std::max(mx, v);
  return mx;
}

// The brightest radiance an animation can reach on top of the base map (auto exposure).
double animationPeak(const PolarMap& base, double lmax, const AnimationOptions& o) {
  const glm::dvec3 p = totalPower(base);
  const double lum = luminance(p.x, p.y, p.z);
  const double discSolidAngle =
      kTwoPi * (1.0 - std::cos(o.sourceRadiusDeg * kPi / 180.0));
  switch (o.kind) {
    case AnimationKind::PowerFlicker: return lmax * (1.0 + std::abs(o.flickerAmplitude));
    case AnimationKind::SensorNoise: return lmax * (1.0 + 5.0 * std::abs(o.noiseSigma));
    case AnimationKind::FluorescentBlink:
      return lmax + 2.0 * o.lampPowerRatio * lum / discSolidAngle;
    case AnimationKind::SeamSun: return lmax + o.lampPowerRatio * lum / discSolidAngle;
    default: return lmax;
  }
}


// Noise-free code of black (E = 0): far below code 0, whatever the noise.
constexpr float kBlackCode = -1e9f;
// Refined pixels whose sample runs the cache keeps before it starts afresh (~0.5 KB each).
constexpr std::size_t kMaxRefinedPixels = 1u << 17;

// ln v for v > 0 (finite or +inf; subnormal too), branch-free so that loops vectorise:
// v = m 2^e with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh(z) = 2 (z + z^3/3 + z^5/5 + z^7/7),
// z = (m - 1)/(m + 1), |z| <= 0.172: error < 1e-7 + float rounding (~3e-6 at e = 128), while
// one code is 1/216.9 = 4.6e-3 of ln.
float fastLn(float v) {
  const bool tiny = v < 0x1p-100f;  // subnormal or near: scale up first
  const float scaled = tiny ? v * 0x1p100f : v;
  std::uint32_t bits = std::bit_cast<std::uint32_t>(scaled);
  int e = static_cast<int>(bits >> 23) - 127 - (tiny ? 100 : 0);
  bits = (bits & 0x007FFFFFu) | 0x3F800000u;  // m in [1, 2)
  float m = std::bit_cast<float>(bits);
  const bool high = m > 1.41421356f;
  m = high ? 0.5f * m : m;
  e += high ? 1 : 0;
  const float z = (m - 1.0f) / (m + 1.0f), z2 = z * z;
  const float series = 1.0f + z2 * (1.0f / 3.0f + z2 * (1.0f / 5.0f + z2 * (1.0f / 7.0f)));
  return static_cast<float>(e) * 0.693147181f + 2.0f * z * series;
}

// N(0, 1) as 4096 equiprobable levels: level k = Phi^-1((k + 1/2) / 4096), scaled so that the
// table's variance is exactly 1 (it ends at +-3.67 sigma). Codes are integers, so the levels'
// spacing (<= 0.02 sigma in the bulk) is invisible.
constexpr int kGaussianBits = 12;
const std::vector<float>& gaussianTable() {
  static const std::vector<float> table = [] {
    const int n = 1 << kGaussianBits;
    std::vector<double> z(static_cast<std::size_t>(n));
    double var = 0.0;
    for (int k = 0; k < n; ++k) {
      // Phi(x) = erfc(-x / sqrt 2) / 2 = p, by bisection.
      const double p = (k + 0.5) / n;
      double lo = -10.0, hi = 10.0;
      for (int it = 0; it < 80; ++it) {
        const double mid = 0.5 * (lo + hi);
        (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
      }
      z[static_cast<std::size_t>(k)] = 0.5 * (lo + hi);
      var += z[static_cast<std::size_t>(k)] * z[static_cast<std::size_t>(k)];
    }
    const double scale = 1.0 / std::sqrt(var / n);
    std::vector<float> t(static_cast<std::size_t>(n));
    for (std::size_t k = 0; k < t.size(); ++k) t[k] = static_cast<float>(z[k] * scale);
    return t;
  }();
  return table;
}

// Per frame: the stream key of its noise, sigma, the code shift a ln g of its exposure and the
// top code.
struct Noise {
  std::uint64_t key;
  float sigma;
  float shift;
  float maxCode;
};

// Step: codes of a frame from the noise-free codes: c = round(signal + a ln g + sigma n),
// clamped to [0, maxCode]. n of value k is field k mod 4 (12 of 16 bits) of
// splitmix(key + k / 4): counter-based, so any frame and value can be produced alone.
void quantise(const std::vector<float>& signal, const Noise& noise, std::uint8_t* out) {
  const float* table = gaussianTable().data();
  const std::size_t n = signal.size();
  const bool noisy = noise.sigma > 0.0f;
  for (std::size_t k0 = 0; k0 < n; k0 += 4) {
    const std::uint64_t bits = noisy ? splitmix(noise.key + k0 / 4) : 0;
    const std::size_t m = std::min<std::size_t>(4, n - k0);
    for (std::size_t j = 0; j < m; ++j) {
      float x = signal[k0 + j] + noise.shift;
      if (noisy) x += noise.sigma * table[(bits >> (16 * j + 4)) & 0xFFF];
      x = std::clamp(x, 0.0f, noise.maxCode);
      const auto c = static_cast<std::uint16_t>(x + 0.5f);
      std::memcpy(out + 2 * (k0 + j), &c, sizeof c);
    }
  }
}

// The refineSupersample^2 samples of pixel (x, y) as sorted (fine cell, count) runs, outside
// samples left out. Sample directions bilinear in the pixel's four corner directions (exact to
// second order in the pixel's angular size); the exact unprojection on the rim.
std::vector<std::uint32_t> refinedCells(const FisheyeLens& lens, int x, int y, int r, int fineW,
                                        int fineH) {
  std::vector<std::uint32_t> samples;
  samples.reserve(static_cast<std::size_t>(r) * r);
  const std::optional<glm::dvec3> c00 = lens.unproject({x, y});
  const std::optional<glm::dvec3> c10 = lens.unproject({x + 1.0, y});
  const std::optional<glm::dvec3> c01 = lens.unproject({x, y + 1.0});
  const std::optional<glm::dvec3> c11 = lens.unproject({x + 1.0, y + 1.0});
  const bool corners = c00 && c10 && c01 && c11;
  for (int b = 0; b < r; ++b) {
    for (int a = 0; a < r; ++a) {
      const double u = (a + 0.5) / r, v = (b + 0.5) / r;
      std::uint32_t cell = kOutside;
      if (corners) {
        const glm::dvec3 d =
            (1.0 - v) * ((1.0 - u) * *c00 + u * *c10) + v * ((1.0 - u) * *c01 + u * *c11);
        if (d.z >= 0.0) {
          const Cell fc = directionToPolarCell(d, fineW, fineH);
          cell = static_cast<std::uint32_t>(fc.i) * static_cast<std::uint32_t>(fineW) +
                 static_cast<std::uint32_t>(fc.j);
        }
      } else {
        cell = sampleCell(lens, x + u, y + v, fineW, fineH);
      }
      if (cell != kOutside) samples.push_back(cell);
    }
  }
  std::sort(samples.begin(), samples.end());
  std::vector<std::uint32_t> runs;
  for (std::size_t k = 0; k < samples.size();) {
    std::size_t e = k;
    while (e < samples.size() && samples[e] == samples[k]) ++e;
    runs.push_back(samples[k]);
    runs.push_back(static_cast<std::uint32_t>(e - k));
    k = e;
  }
  return runs;
}
}  // namespace

// The render cache, shared by copies of a camera: the noise-free codes of the last scene
// rendered (its rgb stays in scratch, to compare), and the refined pixels' sample runs (fixed
// by the lens, so kept across scenes).
struct SynthCamera::Scratch {
  std::vector<float> rgb;      // the scene + one black cell
  std::vector<float> lo, hi, rowLo, rowHi;
  std::vector<float> means;    // E per pixel and channel
};

struct SynthCamera::Cache {
  std::mutex mutex;
  Scratch scratch;  // per-render buffers, kept to spare the allocations
  bool valid = false;         // signal holds the codes of the scene in scratch.rgb
  std::vector<float> signal;
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> refined;
};

FisheyeLens defaultSynthLens(int width, int height) {
  FisheyeLens lens;
  lens.width = width;
  lens.height = height;
  lens.cx = 0.5 * width;
  lens.cy = 0.5 * height;
  lens.k = {-0.01, 0.0, 0.0, 0.0};
  lens.maxThetaRad = kHalfPi;
  // Image circle radius 500/1024 of the smaller side at theta = 90 degrees: f = R / theta_d.
  const double radius = 500.0 / 1024.0 * std::min(width, height);
  lens.fx = lens.fy = radius / lens.distortTheta(kHalfPi);
  return lens;
}

Result<std::vector<ExposureStep>> parseExposureSteps(const std::string& text) {
  std::vector<ExposureStep> steps;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find(',', pos);
    if (end == std::string::npos) end = text.size();
    const std::string item = text.substr(pos, end - pos);
    const std::size_t colon = item.find(':');
    ExposureStep s;
    bool ok = colon != std::string::npos;
    if (ok) {
      const char* b = item.data();
      auto r1 = std::from_chars(b, b + colon, s.frame);
      auto r2 = std::from_chars(b + colon + 1, b + item.size(), s.factor);
      ok = r1.ec == std::errc{} && r1.ptr == b + colon && r2.ec == std::errc{} &&
           r2.ptr == b + item.size() && std::isfinite(s.factor) && s.factor > 0.0;
    }
    if (!ok) {
      return Error{"exposure steps: '" + item + "' is not FRAME:FACTOR with a factor > 0"};
    }
    steps.push_back(s);
    pos = end + 1;
  }
  std::stable_sort(steps.begin(), steps.end(),
                   [](const ExposureStep& a, const ExposureStep& b) { return a.frame < b.frame; });
  return steps;
}

Result<PolarMap> downsamplePolar(const PolarMap& fine, int width, int height) {
  if (width < 1 || height < 1 || fine.width % width != 0 || fine.height % height != 0) {
    return Error{"downsample: " + std::to_string(width) + "x" + std::to_string(height) +
                 " does not divide " + std::to_string(fine.width) + "x" +
                 std::to_string(fine.height)};
  }
  const int bx = fine.width / width, by = fine.height / height;
  PolarMap out(width, height);
  for (int i = 0; i < height; ++i) {
    // Sum of L dOmega over the block / sum of dOmega: every fine cell of a row has one weight.
    std::vector<double> acc(3 * static_cast<std::size_t>(width), 0.0);
    double omega = 0.0;
    for (int r = i * by; r < (i + 1) * by; ++r) {
      const double w = polarCellSolidAngle(r, fine.width, fine.height);
      omega += w * bx;
      for (int j = 0; j < fine.width; ++j) {
        const float* c = fine.cell(j, r);
        double* a = &acc[3 * static_cast<std::size_t>(j / bx)];
        for (int k = 0; k < 3; ++k) a[k] += w * c[k];
      }
    }
    for (int j = 0; j < width; ++j) {
      float* o = out.cell(j, i);
      for (int k = 0; k < 3; ++k) {
        o[k] = static_cast<float>(acc[3 * static_cast<std::size_t>(j) + k] / omega);
      }
    }
  }
  return out;
}

Result<SynthCamera> SynthCamera::open(const std::filesystem::path& map,
                                      const SynthCameraOptions& options) {
  Result<LoadedMap> loaded = loadEnvironmentMap(map, options.fineWidth, options.fineHeight);
  if (!loaded) return Error{loaded.error()};
  return fromFineMap(std::move(loaded->map), options);
}

Result<SynthCamera> SynthCamera::fromEquirect(const Image& equirect,
                                              const SynthCameraOptions& options) {
  if (equirect.empty()) return Error{"synthetic camera: empty map"};
  Image clean = equirect;
  sanitize(clean.rgb);
  return fromFineMap(polarFromEquirect(clean, options.fineWidth, options.fineHeight), options);
}

Result<SynthCamera> SynthCamera::fromFineMap(PolarMap fine, const SynthCameraOptions& options) {
  SynthCamera cam;
  Status s = cam.init(std::move(fine), options);
  if (!s) return Error{s.error()};
  return cam;
}

Status SynthCamera::init(PolarMap fine, const SynthCameraOptions& options) {
  const SynthCameraOptions& o = options;
  const FisheyeLens& lens = o.lens;
  if (fine.width != o.fineWidth || fine.height != o.fineHeight ||
      fine.rgb.size() != 3 * fine.cellCount()) {
    return Error{"synthetic camera: fine map is " + std::to_string(fine.width) + "x" +
                 std::to_string(fine.height) + ", expected " + std::to_string(o.fineWidth) +
                 "x" + std::to_string(o.fineHeight)};
  }
  if (o.truthWidth < 1 || o.truthHeight < 1 || o.fineWidth % o.truthWidth != 0 ||
      o.fineHeight % o.truthHeight != 0) {
    return Error{"synthetic camera: truth size must divide the fine size"};
  }
  if (Status v = validateLens(lens); !v) return Error{"synthetic camera: " + v.error()};
  if (lens.width > 16384 || lens.height > 16384) {
    return Error{"synthetic camera: sensor larger than 16384 x 16384"};
  }
  if (o.bits < 2 || o.bits > 16 || !(o.highCode > o.lowCode) || !(o.decades > 0.0) ||
      o.highCode > std::ldexp(1.0, o.bits) - 1.0) {
    return Error{"synthetic camera: bad response window"};
  }
  if (o.supersample < 1 || o.supersample > 16 || o.refineSupersample < 1 ||
      o.refineSupersample > 64 || !(o.fps > 0.0) || !(o.noiseSigmaCodes >= 0.0) ||
      !(o.fixedPatternSigmaCodes >= 0.0) || !(o.vignetting >= 0.0) || !(o.exposure >= 0.0) ||
      !(o.referenceExposureUs > 0.0)) {
    return Error{"synthetic camera: bad options"};
  }
  for (const ExposureStep& e : o.exposureSteps) {
    if (!(e.factor > 0.0) || !std::isfinite(e.factor)) {
      return Error{"synthetic camera: exposure factors must be > 0"};
    }
  }
  options_ = o;
  std::stable_sort(options_.exposureSteps.begin(), options_.exposureSteps.end(),
                   [](const ExposureStep& a, const ExposureStep& b) { return a.frame < b.frame; });
  options_.animation.fps = o.fps;
  sanitize(fine.rgb);
  base_ = std::move(fine);
  animator_ = std::make_shared<const Animator>(base_, options_.animation);

  // Response: code = a ln X + lowCode with X = exposure L -> b = lowCode + a ln(exposure).
  const double window = std::pow(10.0, o.decades);
  slope_ = (o.highCode - o.lowCode) / std::log(window);
  mapMax_ = maxValue(base_);
  if (o.exposure > 0.0) {
    exposure_ = o.exposure;
  } else if (mapMax_ > 0.0) {
    float lmin = std::numeric_limits<float>::max();
    for (float v : base_.rgb) {
      if (v > 0.0f) lmin = std::min(lmin, v);
    }
    const double peak = animationPeak(base_, mapMax_, options_.animation);
    const double centre = std::sqrt(window / (static_cast<double>(lmin) * mapMax_));
    exposure_ = std::min(centre, window / (2.0 * peak));
    if (exposure_ * lmin < 1.0) exposure_ = std::min(1.0 / lmin, window / mapMax_);
  } else {
    exposure_ = 1.0;
  }
  // The table is for the reference exposure: a frame's exposure_us (reference * g(t)) is
  // divided out by the pipeline through the response's reference.
  response_ = Response::logarithmic(slope_, o.lowCode + slope_ * std::log(exposure_), o.bits)
                  .withReference(o.referenceExposureUs);

  // Sample table: the fine cell of every sub-sample of every pixel, built once.
  const int s = o.supersample;
  const std::size_t pixels = static_cast<std::size_t>(lens.width) * lens.height;
  const std::size_t perPixel = static_cast<std::size_t>(s) * s;
  auto cells = std::make_shared<std::vector<std::uint32_t>>(pixels * perPixel);
  std::uint32_t* out = cells->data();
  const auto black = static_cast<std::uint32_t>(o.fineWidth) * static_cast<std::uint32_t>(o.fineHeight);
  for (int y = 0; y < lens.height; ++y) {
    for (int x = 0; x < lens.width; ++x) {
      for (int b = 0; b < s; ++b) {
        for (int a = 0; a < s; ++a) {
          const std::uint32_t c = sampleCell(lens, x + (a + 0.5) / s, y + (b + 0.5) / s,
                                             o.fineWidth, o.fineHeight);
          *out++ = c == kOutside ? black : c;
        }
      }
    }
  }
  sampleCells_ = std::move(cells);
  cache_ = std::make_shared<Cache>();

  // Per pixel and channel: a ln V (vignetting) + fixed-pattern offset, in codes.
  const int channels = o.color ? 3 : 1;
  if (o.vignetting > 0.0 || o.fixedPatternSigmaCodes > 0.0) {
    auto gain = std::make_shared<std::vector<float>>(pixels * static_cast<std::size_t>(channels));
    const std::uint64_t key = streamKey(o.seed, 0xF1ED0000ull);
    for (int y = 0; y < lens.height; ++y) {
      for (int x = 0; x < lens.width; ++x) {
        const std::size_t p = static_cast<std::size_t>(y) * lens.width + x;
        const double v = slope_ * std::log(vignettingGain(x + 0.5, y + 0.5));
        for (int c = 0; c < channels; ++c) {
          const double f = o.fixedPatternSigmaCodes > 0.0
                               ? o.fixedPatternSigmaCodes *
                                     gaussianPair(key + p * 3 + static_cast<std::size_t>(c)).first
                               : 0.0;
          (*gain)[p * static_cast<std::size_t>(channels) + static_cast<std::size_t>(c)] =
              static_cast<float>(v + f);
        }
      }
    }
    logGain_ = std::move(gain);
  }
  return {};
}

double SynthCamera::exposureFactor(std::uint64_t t) const {
  double g = 1.0;
  for (const ExposureStep& e : options_.exposureSteps) {
    if (e.frame <= t) g = e.factor;
  }
  return g;
}

double SynthCamera::radianceScale(const RawFrame& frame) const {
  return frame.exposure_us > 0.0 ? options_.referenceExposureUs / frame.exposure_us : 1.0;
}

double SynthCamera::vignettingGain(double x, double y) const {
  if (options_.vignetting <= 0.0) return 1.0;
  const FisheyeLens& l = options_.lens;
  // rho = (distorted angle of the pixel) / (distorted angle of the circle's rim).
  const double rim = l.distortTheta(l.maxThetaRad);
  const double rho = std::hypot((x - l.cx) / l.fx, (y - l.cy) / l.fy) / rim;
  const double q = 1.0 + options_.vignetting * rho * rho;
  return 1.0 / (q * q);
}

PolarMap SynthCamera::scene(std::uint64_t t) const {
  if (t == 0 || options_.animation.kind == AnimationKind::Static) return base_;
  return animator_->frame(t);
}

PolarMap SynthCamera::truth(std::uint64_t t) const {
  // The sizes were checked in init(), so this cannot fail.
  return std::move(downsamplePolar(scene(t), options_.truthWidth, options_.truthHeight).value());
}

RawFrame SynthCamera::frame(std::uint64_t t) const {
  // A static scene is the base map itself: no copy, and the signal cache always hits.
  if (t == 0 || options_.animation.kind == AnimationKind::Static) return render(base_, t);
  return render(animator_->frame(t), t);
}

void SynthCamera::frameInto(std::uint64_t t, RawFrame& out) const {
  if (t == 0 || options_.animation.kind == AnimationKind::Static) {
    renderInto(base_, t, false, out);
  } else {
    renderInto(animator_->frame(t), t, false, out);
  }
}

RawFrame SynthCamera::render(const PolarMap& scene, std::uint64_t t) const {
  return renderWith(scene, t, false);
}

RawFrame SynthCamera::renderUncached(const PolarMap& scene, std::uint64_t t) const {
  return renderWith(scene, t, true);
}

void SynthCamera::signalCodes(const PolarMap& scene, bool exactLog, Cache* cache,
                              std::vector<float>& out) const {
  const SynthCameraOptions& o = options_;
  const FisheyeLens& lens = o.lens;
  const int channels = o.color ? 3 : 1;
  const int w = lens.width, h = lens.height;
  const std::size_t pixels = static_cast<std::size_t>(w) * h;
  out.resize(pixels * static_cast<std::size_t>(channels));
  const double offset = o.lowCode + slope_ * std::log(exposure_);  // code of L = 1 at g = 1
  const int s = o.supersample;
  const std::size_t perPixel = static_cast<std::size_t>(s) * s;
  const std::uint32_t* cells = sampleCells_->data();
  const float* logGain = logGain_ ? logGain_->data() : nullptr;
  Scratch local;
  Scratch& sc = cache ? cache->scratch : local;

  // The scene's rgb with one black cell appended (index cellCount: the samples outside the
  // image circle); the largest channel value of the scene.
  const std::size_t cellCount = scene.cellCount();
  sc.rgb.resize(3 * (cellCount + 1));
  std::copy(scene.rgb.begin(), scene.rgb.end(), sc.rgb.begin());
  std::fill(sc.rgb.end() - 3, sc.rgb.end(), 0.0f);
  float sceneMax = 0.0f;
  for (float v : sc.rgb) sceneMax = std::max(sceneMax, v);
  const float* rgb = sc.rgb.data();
  const float bright = static_cast<float>(o.refineFraction * sceneMax);
  const bool refining = o.refineSupersample > s;

  // Pass 1: pixel footprint means E per pixel and channel (Mono16: the luminance) from the s x s
  // samples of the table, nearest fine cell each (outside: the black cell); with them lo, hi =
  // the smallest and largest sample radiance (max over channels), for the refinement test.
  sc.means.resize(out.size());
  float* means = sc.means.data();
  if (refining) {
    sc.lo.resize(pixels);
    sc.hi.resize(pixels);
  }
  float* lo = sc.lo.data();
  float* hi = sc.hi.data();
  const double inverseCount = 1.0 / static_cast<double>(perPixel);
  for (std::size_t p = 0; p < pixels; ++p) {
    const std::uint32_t* pc = cells + p * perPixel;
    float e[3] = {0.0f, 0.0f, 0.0f};
    float l = std::numeric_limits<float>::max(), hh = 0.0f;
    for (std::size_t k = 0; k < perPixel; ++k) {
      const float* c = rgb + 3 * static_cast<std::size_t>(pc[k]);
      e[0] += c[0];
      e[1] += c[1];
      e[2] += c[2];
      const float m = std::max(c[0], std::max(c[1], c[2]));
      l = std::min(l, m);
      hh = std::max(hh, m);
    }
    if (refining) {
      lo[p] = l;
      hi[p] = hh;
    }
    const double v[3] = {e[0] * inverseCount, e[1] * inverseCount, e[2] * inverseCount};
    if (o.color) {
      means[3 * p] = static_cast<float>(v[0]);
      means[3 * p + 1] = static_cast<float>(v[1]);
      means[3 * p + 2] = static_cast<float>(v[2]);
    } else {
      means[p] = static_cast<float>(luminance(v[0], v[1], v[2]));
    }
  }

  // Pass 2: refine where the 3 x 3 neighbourhood is bright and not uniform (a sun's edge may
  // pass between a pixel's own samples): its 3 x 3 min of lo and max of hi (rows first, then
  // columns), and for those pixels E again from refineSupersample^2 samples, as (cell, count)
  // runs cached per pixel (they depend on the lens only).
  if (refining) {
    sc.rowLo.resize(pixels);
    sc.rowHi.resize(pixels);
    float* rowLo = sc.rowLo.data();
    float* rowHi = sc.rowHi.data();
    for (int y = 0; y < h; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        float l = lo[row + x], hh = hi[row + x];
        if (x > 0) l = std::min(l, lo[row + x - 1]), hh = std::max(hh, hi[row + x - 1]);
        if (x + 1 < w) l = std::min(l, lo[row + x + 1]), hh = std::max(hh, hi[row + x + 1]);
        rowLo[row + x] = l;
        rowHi[row + x] = hh;
      }
    }
    const int r = o.refineSupersample;
    const double refineCount = static_cast<double>(r) * r;
    std::vector<std::uint32_t> scratch;
    if (cache && cache->refined.size() > kMaxRefinedPixels) cache->refined.clear();
    for (int y = 0; y < h; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        float nl = rowLo[row + x], nh = rowHi[row + x];
        if (y > 0) nl = std::min(nl, rowLo[row - w + x]), nh = std::max(nh, rowHi[row - w + x]);
        if (y + 1 < h) {
          nl = std::min(nl, rowLo[row + w + x]);
          nh = std::max(nh, rowHi[row + w + x]);
        }
        if (!(nh >= bright && nh > 0.0f && nl < 0.5f * nh)) continue;
        const std::size_t p = row + x;
        const std::vector<std::uint32_t>* runs = &scratch;
        if (cache) {
          auto it = cache->refined.find(static_cast<std::uint32_t>(p));
          if (it == cache->refined.end()) {
            it = cache->refined.emplace(static_cast<std::uint32_t>(p),
                                        refinedCells(lens, x, y, r, o.fineWidth, o.fineHeight))
                     .first;
          }
          runs = &it->second;
        } else {
          scratch = refinedCells(lens, x, y, r, o.fineWidth, o.fineHeight);
        }
        double e[3] = {0.0, 0.0, 0.0};
        for (std::size_t k = 0; k + 1 < runs->size(); k += 2) {
          const float* c = rgb + 3 * static_cast<std::size_t>((*runs)[k]);
          const double count = (*runs)[k + 1];
          e[0] += count * c[0];
          e[1] += count * c[1];
          e[2] += count * c[2];
        }
        const double v[3] = {e[0] / refineCount, e[1] / refineCount, e[2] / refineCount};
        if (o.color) {
          means[3 * p] = static_cast<float>(v[0]);
          means[3 * p + 1] = static_cast<float>(v[1]);
          means[3 * p + 2] = static_cast<float>(v[2]);
        } else {
          means[p] = static_cast<float>(luminance(v[0], v[1], v[2]));
        }
      }
    }
  }

  // Pass 3: noise-free codes a ln E + offset (+ a ln V + pattern); black far below code 0.
  const std::size_t n = out.size();
  float* codes = out.data();
  if (exactLog) {
    for (std::size_t k = 0; k < n; ++k) {
      codes[k] = means[k] > 0.0f
                     ? static_cast<float>(slope_ * std::log(static_cast<double>(means[k])) + offset)
                     : kBlackCode;
    }
  } else {
    const float a = static_cast<float>(slope_), b = static_cast<float>(offset);
    for (std::size_t k = 0; k < n; ++k) {
      const float m = means[k];
      codes[k] = m > 0.0f ? a * fastLn(m) + b : kBlackCode;
    }
  }
  if (logGain) {
    for (std::size_t k = 0; k < n; ++k) codes[k] += logGain[k];
  }
}

RawFrame SynthCamera::renderWith(const PolarMap& scene, std::uint64_t t, bool reference) const {
  RawFrame f;
  renderInto(scene, t, reference, f);
  return f;
}

void SynthCamera::renderInto(const PolarMap& scene, std::uint64_t t, bool reference,
                             RawFrame& f) const {
  const SynthCameraOptions& o = options_;
  const FisheyeLens& lens = o.lens;
  const int channels = o.color ? 3 : 1;
  f.width = lens.width;
  f.height = lens.height;
  f.format = o.color ? PixelFormat::Rgb16 : PixelFormat::Mono16;
  f.bitDepth = o.bits;
  f.sequence = t;
  f.capture_time_ns = static_cast<std::uint64_t>(std::llround(static_cast<double>(t) * 1e9 / o.fps));
  const double g = exposureFactor(t);
  f.exposure_us = o.referenceExposureUs * g;
  f.gain_db = 0.0;
  const std::size_t pixels = static_cast<std::size_t>(f.width) * f.height;
  const std::size_t values = pixels * static_cast<std::size_t>(channels);
  if (scene.width != o.fineWidth || scene.height != o.fineHeight ||
      scene.rgb.size() != 3 * scene.cellCount()) {
    f.data.assign(values * 2, 0);
    return;  // not the camera's scene: a black frame
  }
  f.data.resize(values * 2);
  const Noise noise{streamKey(o.seed, t + 1), static_cast<float>(o.noiseSigmaCodes),
                    static_cast<float>(slope_ * std::log(g)),
                    static_cast<float>(std::ldexp(1.0, o.bits) - 1.0)};
  if (reference) {
    std::vector<float> signal;
    signalCodes(scene, true, nullptr, signal);
    quantise(signal, noise, f.data.data());
    return;
  }
  // The signal cache: the noise-free codes of the last scene rendered; a frame whose scene
  // equals it only adds noise and quantises. Busy (another thread): render without it.
  std::unique_lock<std::mutex> lock(cache_->mutex, std::try_to_lock);
  if (!lock.owns_lock()) {
    std::vector<float> signal;
    signalCodes(scene, false, nullptr, signal);
    quantise(signal, noise, f.data.data());
    return;
  }
  const std::vector<float>& last = cache_->scratch.rgb;  // the last scene + its black cell
  if (!(cache_->valid && last.size() == scene.rgb.size() + 3 &&
        std::equal(scene.rgb.begin(), scene.rgb.end(), last.begin()))) {
    cache_->valid = false;
    signalCodes(scene, false, cache_.get(), cache_->signal);
    cache_->valid = true;
  }
  quantise(cache_->signal, noise, f.data.data());
  return;
}

Status writeSynthSequence(const SynthCamera& camera, std::uint64_t frames,
                          const std::filesystem::path& dir,
                          const std::function<void(std::uint64_t, std::uint64_t)>& progress) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    return Error{dir.string() + ": cannot create the folder" + (ec ? ": " + ec.message() : "")};
  }
  if (Status s = writeLens(dir / "lens.yaml", camera.lens()); !s) return s;
  if (Status s = writeResponse(dir / "response.yaml", camera.response()); !s) return s;
  // frames.csv: what a PNG cannot carry (the exposure of every frame, its capture time).
  std::FILE* csv = std::fopen((dir / "frames.csv").string().c_str(), "w");
  if (!csv) return Error{(dir / "frames.csv").string() + ": cannot write"};
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> csvCloser(csv, &std::fclose);
  std::fprintf(csv, "frame,capture_time_ns,exposure_us,gain_db,radiance_scale\n");
  char name[64];
  for (std::uint64_t t = 0; t < frames; ++t) {
    const PolarMap scene = camera.scene(t);
    RawFrame f = camera.render(scene, t);
    const bool color = f.format == PixelFormat::Rgb16;
    cv::Mat img(f.height, f.width, color ? CV_16UC3 : CV_16UC1, f.data.data());
    if (color) cv::cvtColor(img, img, cv::COLOR_RGB2BGR);  // OpenCV writes BGR
    std::snprintf(name, sizeof name, "frame_%05llu.png", static_cast<unsigned long long>(t));
    bool written = false;
    try {
      written = cv::imwrite((dir / name).string(), img);
    } catch (const cv::Exception& e) {
      return Error{(dir / name).string() + ": " + e.what()};
    }
    if (!written) return Error{(dir / name).string() + ": cannot write the PNG"};
    std::fprintf(csv, "%llu,%llu,%.17g,%.17g,%.17g\n", static_cast<unsigned long long>(t),
                 static_cast<unsigned long long>(f.capture_time_ns), f.exposure_us, f.gain_db,
                 camera.radianceScale(f));

    const PolarMap truth = std::move(
        downsamplePolar(scene, camera.options().truthWidth, camera.options().truthHeight)
            .value());
    Image ti{truth.width, truth.height, truth.rgb};
    std::snprintf(name, sizeof name, "truth_%05llu.exr", static_cast<unsigned long long>(t));
    if (Status s = writeImage(dir / name, ti); !s) return s;
    if (progress) progress(t + 1, frames);
  }
  return {};
}

SynthSource::SynthSource(SynthCamera camera, std::string map, bool hostClock)
    : camera_(std::move(camera)), map_(std::move(map)), hostClock_(hostClock) {}

// The moment the frame exists, on the capture host's monotonic clock, as a camera's driver
// stamps it on arrival (the rendering took the place of the exposure and readout).
void SynthSource::stamp(RawFrame& f) const {
  if (!hostClock_) return;
  f.capture_time_ns = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::steady_clock::now().time_since_epoch())
          .count());
}

Result<Delivery> SynthSource::nextInto(RawFrame& out) {
  camera_.frameInto(next_++, out);
  stamp(out);
  ++stats_.completed;
  ++stats_.delivered;
  return Delivery::Frame;
}

Result<std::optional<RawFrame>> SynthSource::next() {
  RawFrame f = camera_.frame(next_++);
  stamp(f);
  ++stats_.completed;
  ++stats_.delivered;
  return std::optional<RawFrame>(std::move(f));
}

std::string SynthSource::describe() const {
  const SynthCameraOptions& o = camera_.options();
  char buf[160];
  std::snprintf(buf, sizeof buf, " (%dx%d %s, %d-bit log response over %.0f decades, exposure %.3g, %s)",
                o.lens.width, o.lens.height, o.color ? "RGB16" : "Mono16", o.bits, o.decades,
                camera_.exposure(), std::string(animationName(o.animation.kind)).c_str());
  return "synth:" + map_ + buf;
}

Result<SynthCameraOptions> synthOptionsFrom(const SourceOptions& options) {
  SynthCameraOptions o;
  o.fps = options.fps > 0.0 ? options.fps : 21.0;
  o.seed = options.seed;
  o.animation.seed = options.seed;
  if (!options.animation.empty()) {
    const std::optional<AnimationKind> k = parseAnimation(options.animation);
    if (!k) {
      return Error{"unknown animation '" + options.animation +
                   "' (static, rotate, flicker, noise, blink, seam-sun, occluder)"};
    }
    o.animation.kind = *k;
  }
  return o;
}

}  // namespace ls::capture
