#pragma once
// The synthetic HDR fisheye camera: what a logarithmic HDR camera with a Kannala-Brandt fisheye,
// on a tripod looking straight up, would see of an environment map. It is the demo source
// ("synth:MAP") and the test oracle: every frame comes with its ground truth PolarMap.
//
// The scene. The map is resampled area-weighted (polarFromEquirect) into a FINE PolarMap
// (default 1440 x 360, 0.25 degree cells), taken as piecewise constant over its cells: that is
// the radiance the camera sees. Animations (ls::Animator, animation.h) act on the fine map;
// frame 0 is always the base map as given (the Animator's frame 0 of flicker, noise, seam-sun
// and occluder differs from it), frame t >= 1 is Animator::frame(t). The ground truth of a
// frame is the fine map downsampled area-weighted to the truth size (default 360 x 90): exact
// solid-angle-weighted means of 4 x 4 fine cells.
//
// The sensor, per pixel and channel (RGB16, or Mono16 = the luminance Y of the rgb):
//   E   = mean of the fine-map radiance over the pixel's footprint: s x s sub-samples (default
//         2 x 2) unprojected through the lens, nearest fine cell each; pixels whose samples
//         disagree within their 3 x 3 neighbourhood (min < max / 2) and reach bright radiance
//         (>= refineFraction of the frame's maximum) are re-rendered with refineSupersample^2
//         samples (default 16 x 16), so a sun a few pixels wide is integrated, not aliased
//         (a 1 degree sun on a 512 px sensor: power within 0.03%). Samples outside the image
//         circle or below the horizon see black; a rim pixel reads the mean over its whole
//         area, black included, so integrating a frame back it counts with its whole solid
//         angle (the lens continued past the rim); counting only its part inside the circle
//         loses the horizon ring's outer half (-0.47% of a uniform sky at 512 px, ~-0.25% at
//         1024 px).
//   X   = exposure * g(t) * V(rho) * E          sensor signal, window X in [1, 10^decades]
//   c   = round(a ln X + lowCode + n + f)       a = (highCode - lowCode) / ln(10^decades)
//         clamped to [0, 2^bits - 1]; n ~ N(0, noiseSigmaCodes^2) new per frame, pixel and
//         channel (seeded by (seed, t); counter-based: a hash of (seed, t, value index) picks
//         one of 4096 equiprobable normal quantiles, variance exactly 1, tails cut at 3.67
//         sigma); f ~ N(0, fixedPatternSigmaCodes^2) fixed per pixel.
// Speed: the noise-free codes (a ln(exposure V E) + lowCode + f) of the last scene rendered
// are cached, so a static scene costs only noise and rounding per frame; ln is a fast
// float polynomial (error < 1e-3 code, mostly float rounding). Cost per frame (one core,
// park.exr, Google Benchmark medians): 1024 x 1024 static 5.8 ms RGB16 / 2.2 ms Mono16,
// rotate or seam-sun (Animator + render) 38 ms / 21 ms; 512 x 512 static 1.7 / 0.9 ms,
// animated 11 / 8.5 ms (was 113-126 ms RGB16, 73-78 ms Mono16 at 1024). Building the camera
// (its sample table, 4 M unprojections) 0.58 s; its render cache holds ~46 MB at 1024 x 1024.
// Clipping: X below exp(-lowCode / a) (0.79 with the defaults) gives code 0, X above
// 10^decades exp((2^bits - 1 - highCode) / a) (1.8e8) gives the top code. Black (E = 0) is
// code 0 (plus noise), which the log response reads as its floor exp(-lowCode / a) / exposure,
// not 0: a map far darker than its brightest cell / 1e8 gains that floor's power.
// Defaults: 12 bits, codes [50, 4045] for eight decades: a = 216.9 codes per e-fold (one code
// is a 0.46% step of radiance).
//
// Exposure. `exposure` (0 = automatic) scales radiance into the window: automatic puts the
// fine map's positive range [Lmin, Lmax] at the log centre of the window, moved down if needed
// so that the brightest radiance the animation can reach (Lmax, or the lamp/sun disc it adds,
// times 2) stays below the top, moved back up (top first) if that would clip Lmin; a range
// wider than the window clips at the bottom, never at the top. Exposure steps change g(t)
// at given frames: the codes change, the calibrated radiance must not. RawFrame::exposure_us
// is referenceExposureUs * g(t).
//
// Calibration. response() maps a code to radiance in the MAP's units at the reference exposure:
// Response::logarithmic(a, lowCode + a ln(exposure), bits), with referenceExposureUs() =
// referenceExposureUs. A frame's radiance is
//   L = response().radiance(code) * referenceExposureUs / frame.exposure_us
// (radianceScale(frame)); the pipeline applies this for every source from the frame's
// exposure_us and the response's reference. Given "synth:MAP" without --lens / --response, it
// takes lens() and response() through SynthSource::ownLens() / ownResponse().
//
// Vignetting V(rho) = 1 / (1 + v rho^2)^2 (cos^4 of the angle atan(sqrt(v) rho)), rho = radius /
// image-circle radius, v = `vignetting` (default 0: off). Neither the response nor the unwarp
// undoes it: with v > 0 divide the radiance by vignettingGain(pixel) (a flat field) first.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ls/capture/frame_source.h"
#include "ls/capture/lens.h"
#include "ls/capture/response.h"
#include "ls/core/animation.h"
#include "ls/core/image.h"
#include "ls/core/polar_map.h"
#include "ls/core/result.h"

namespace ls::capture {

/// The default synthetic lens for a sensor: centred, Kannala-Brandt with k1 = -0.01 (slightly
/// compressed towards the rim), 180 degree field of view, image circle radius 500/1024 of the
/// smaller side (500 px on the default 1024 x 1024 sensor, f = 326.4 px).
FisheyeLens defaultSynthLens(int width = 1024, int height = 1024);

/// From frame `frame` on, the exposure is `factor` times the reference (not cumulative).
struct ExposureStep {
  std::uint64_t frame = 0;
  double factor = 1.0;
};

/// Parses "FRAME:FACTOR,FRAME:FACTOR,..." (e.g. "30:4,60:0.25"); factors > 0.
Result<std::vector<ExposureStep>> parseExposureSteps(const std::string& text);

struct SynthCameraOptions {
  FisheyeLens lens = defaultSynthLens();
  bool color = true;                 ///< Rgb16; false: Mono16 of the luminance
  int bits = 12;                     ///< code range [0, 2^bits - 1] in a 16-bit container
  double decades = 8.0;              ///< orders of magnitude of the log window
  double lowCode = 50.0;             ///< code of X = 1 (bottom of the window)
  double highCode = 4045.0;          ///< code of X = 10^decades (top of the window)
  double exposure = 0.0;             ///< X per unit radiance at the reference; 0 = automatic
  double referenceExposureUs = 1000.0;  ///< exposure_us of the reference exposure
  std::vector<ExposureStep> exposureSteps;  ///< sorted by frame
  double noiseSigmaCodes = 1.5;      ///< temporal Gaussian noise, codes
  double fixedPatternSigmaCodes = 0.0;  ///< fixed-pattern offset per pixel, codes
  double vignetting = 0.0;           ///< v of V(rho) = 1 / (1 + v rho^2)^2; 0 = off
  int supersample = 2;               ///< s: s x s samples per pixel
  int refineSupersample = 16;        ///< samples per side for bright, high-contrast pixels
  double refineFraction = 0.01;      ///< "bright": >= this fraction of the map's maximum
  std::uint64_t seed = 1;            ///< noise streams
  double fps = 21.0;                 ///< frame(t).capture_time_ns = t 1e9 / fps (SynthSource: see there)
  AnimationOptions animation;        ///< kind Static by default; fps and seed taken from here
  int fineWidth = 1440;              ///< the scene's fine PolarMap
  int fineHeight = 360;
  int truthWidth = 360;              ///< ground truth size; must divide the fine size
  int truthHeight = 90;
};

/// Area-weighted downsampling of a PolarMap by whole blocks: out cell = solid-angle-weighted
/// mean of the (W/w) x (H/h) fine cells it covers, so totalPower is preserved. Error unless
/// w, h divide the fine size.
Result<PolarMap> downsamplePolar(const PolarMap& fine, int width, int height);

class SynthCamera {
 public:
  /// From a map file (loadEnvironmentMap at the fine size: EXR, HDR, PFM, PNG ...). Errors
  /// name the file.
  static Result<SynthCamera> open(const std::filesystem::path& map,
                                  const SynthCameraOptions& options);
  /// From a full-sphere equirectangular image (sanitised on the way in).
  static Result<SynthCamera> fromEquirect(const Image& equirect,
                                          const SynthCameraOptions& options);
  /// From a fine PolarMap of exactly fineWidth x fineHeight (sanitised).
  static Result<SynthCamera> fromFineMap(PolarMap fine, const SynthCameraOptions& options);

  const SynthCameraOptions& options() const { return options_; }
  const FisheyeLens& lens() const { return options_.lens; }
  /// Code -> radiance in map units at the reference exposure (see the header comment).
  const Response& response() const { return response_; }
  /// X per unit radiance at the reference exposure (automatic or given).
  double exposure() const { return exposure_; }
  /// g(t): the exposure factor of frame t.
  double exposureFactor(std::uint64_t t) const;
  /// referenceExposureUs / frame.exposure_us (1 when exposure_us is 0).
  double radianceScale(const RawFrame& frame) const;
  /// V at a pixel position (1 without vignetting); divide radiance by it to undo it.
  double vignettingGain(double x, double y) const;

  /// The fine scene of frame t (t = 0: the base map).
  PolarMap scene(std::uint64_t t) const;
  /// The ground truth of frame t, truthWidth x truthHeight.
  PolarMap truth(std::uint64_t t) const;
  /// Frame t, rendered from scene(t) (a static scene: from the base map, without a copy).
  /// Pure in (map, options, t): any frame alone, in any order, equals the same frame in
  /// sequence.
  RawFrame frame(std::uint64_t t) const;
  /// The same into a caller's frame, reusing its buffer (a stream allocates nothing per frame).
  void frameInto(std::uint64_t t, RawFrame& out) const;
  /// Frame t rendered from a given fine scene (fineWidth x fineHeight; another size gives a
  /// black frame), exposure g(t), noise of t. The noise-free codes of the last scene are
  /// cached (shared by copies, thread-safe): a frame of the same scene only adds noise and
  /// quantises; the refined pixels' sample cells are cached too.
  RawFrame render(const PolarMap& scene, std::uint64_t t) const;
  /// The same frame the straightforward way: no caches, std::log in double instead of the
  /// fast logarithm, the same noise. Within one code of render(), equal but where a value lies
  /// within ~1e-3 code of a rounding edge (~2 in 1e5 values). For tests.
  RawFrame renderUncached(const PolarMap& scene, std::uint64_t t) const;

 private:
  SynthCamera() = default;
  Status init(PolarMap fine, const SynthCameraOptions& options);

  SynthCameraOptions options_;
  PolarMap base_;
  std::shared_ptr<const Animator> animator_;  // shared: SynthCamera is copyable
  Response response_;
  double exposure_ = 1.0;
  double slope_ = 0.0;       // a
  double mapMax_ = 0.0;      // largest channel value of the base map
  // Per pixel: s^2 fine-cell indices of its samples (index fineWidth fineHeight: outside,
  // black), row-major.
  std::shared_ptr<const std::vector<std::uint32_t>> sampleCells_;
  std::shared_ptr<const std::vector<float>> logGain_;   // a ln V + fixed pattern, per pixel
  struct Scratch;
  struct Cache;
  std::shared_ptr<Cache> cache_;  // the render cache (synth_camera.cpp)

  // Noise-free codes a ln E + lowCode + a ln exposure (+ a ln V + pattern) of a scene, per pixel
  // and channel; refined pixels' sample runs taken from / kept in cache when given.
  void signalCodes(const PolarMap& scene, bool exactLog, Cache* cache,
                   std::vector<float>& out) const;
  RawFrame renderWith(const PolarMap& scene, std::uint64_t t, bool reference) const;
  void renderInto(const PolarMap& scene, std::uint64_t t, bool reference, RawFrame& f) const;
};

/// Writes frames [0, frames) of a camera into dir: frame_%05d.png (16-bit PNG, RGB or gray,
/// codes as they are: 12-bit values in 16 bits), truth_%05d.exr (the ground truth PolarMap as a
/// float EXR), lens.yaml, response.yaml (with reference_exposure_us) and frames.csv (frame,
/// capture_time_ns, exposure_us, gain_db, radiance_scale: multiply response radiance by it;
/// a files: source reads exposure_us and gain_db back). progress(k, frames) after every frame.
/// The folder is created if needed.
Status writeSynthSequence(const SynthCamera& camera, std::uint64_t frames,
                          const std::filesystem::path& dir,
                          const std::function<void(std::uint64_t, std::uint64_t)>& progress = {});

/// The "synth:MAP" source: frames 0, 1, 2, ... of a SynthCamera, endless, not paced (the
/// capture clock is synthetic: t 1e9 / fps). The pipeline takes the lens and the response
/// (with its reference exposure) through ownLens() / ownResponse().
class SynthSource : public FrameSource {
 public:
  /// hostClock: capture_time_ns from steady_clock when next() has rendered the frame (as a
  /// camera, SourceOptions::hostClock); false: the camera's t / fps.
  explicit SynthSource(SynthCamera camera, std::string map, bool hostClock = true);
  Result<std::optional<RawFrame>> next() override;
  /// Renders into out's buffer (no 6 MB allocation and zero-fill per 1 Mpx RGB16 frame).
  Result<Delivery> nextInto(RawFrame& out) override;
  std::string describe() const override;
  SourceStats stats() const override { return stats_; }
  double fps() const override { return camera_.options().fps; }
  const SynthCamera& camera() const { return camera_; }
  const FisheyeLens* ownLens() const override { return &camera_.lens(); }
  const Response* ownResponse() const override { return &camera_.response(); }
  /// The ground truth of the last frame next() returned (frame 0 before the first).
  PolarMap truth() const { return camera_.truth(next_ == 0 ? 0 : next_ - 1); }

 private:
  void stamp(RawFrame& frame) const;
  SynthCamera camera_;
  std::string map_;
  std::uint64_t next_ = 0;
  bool hostClock_ = true;
  SourceStats stats_;
};

/// SynthCameraOptions from SourceOptions (fps, animation name, seed); error on an unknown
/// animation name.
Result<SynthCameraOptions> synthOptionsFrom(const SourceOptions& options);

}  // namespace ls::capture
