#pragma once
// Renderer: draws a Scene lit by directional lights (DESIGN.md: a light's rgb is the irradiance
// it delivers at normal incidence, E(n) = Sum rgb_i max(0, n.d_i); Lambert radiance is
// albedo / pi * E) into a linear float HDR target, then tone-maps it into an 8-bit sRGB target
// and, for a window, onto the screen.
//
// A frame is a chain of passes, each a function of its own with its time in FrameInfo:
//  prepare (only when the light list or the settings that shape it changed: shadow directions,
//    clustering, the GPU order, glossy set, region lists, the SSBO uploads) -> geometry (only
//    when the framebuffer changed: world position, normal and material per pixel, a G-buffer;
//    the scene and its camera are fixed) -> shadow update (ShadowCache: only the maps whose light
//    moved more than the angle that shifts the map by half a texel, or that were never drawn; at
//    most shadowUpdateBudget moved maps per frame, most moved first; all layers of one update in
//    one instanced draw per caster mesh, gl_Layer from the vertex shader with
//    ARB_shader_viewport_layer_array, else from a pass-through geometry shader; each an
//    orthographic projection fitted to the casters' bounds seen from the light, its depth range
//    to the whole scene's) -> visibility (a compute pass: each pixel's visibility of the layers
//    just redrawn, cached as 8 bits per layer: hard 3x3 PCF for a point light, PCSS sized by the
//    light's angular extent for a cell light) -> shading (deferred, one fragment per pixel:
//    every light from one SSBO, no cap on the count, one cached visibility texel per 4 maps) ->
//    backdrop (the environment image, setBackdrop, at the far plane where no geometry is; alpha 0,
//    outside the log-average) -> tone map (log-average luminance by a compute reduction read back to the CPU;
//    Reinhard or none) -> output (the light inset, the window).
// The cached visibility costs width x height x S bytes (640 x 480 x 72: 22 MB; 1920 x 1080 x 256:
// 530 MB); S is clamped so that it stays within kMaxVisibilityBytes.
//
// The accelerations (each has a switch in RenderSettings):
//  - regionCulling (paper 4.1): ls_core's AngularRegions (K = 200) and per-region light lists
//    (buildRegionLights); a fragment loops only over the lights of its normal's region. Exact
//    for the diffuse term up to the table's texel rounding (see angular_regions.h).
//  - glossySets (paper 4.2): the diffuse term uses every light (L = all N), the glossy lobe a
//    smaller set H where the rule admits one (it must stay within the bound and pay for itself;
//    measured, it never pays, so by default none: see kGlossyMinLights), else every light.
//    Without H the lobe is summed in the diffuse loop (same region list, one light fetch and
//    one shadow lookup per run for both): exact, since a light the region list leaves out has
//    n.d <= 0 and adds nothing to the lobe either.
//  - clusterUnshadowed (paper 4.3): with S < N shadow maps, either lights beyond S are lit
//    without shadow (false), or the N lights are clustered to at most S clusters (ls_core
//    clusterLights) whose directions get the shadow maps and every light takes its cluster's
//    map (true). Each light keeps its own direction and rgb for shading in both cases.
// The GPU light list is ordered in runs of one shadow layer (unshadowed last) and the lighting
// pass looks a map up once per run, so a fragment costs N cosines plus S (not N) map lookups.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "ls/core/light_set.h"
#include "ls/core/result.h"
#include "ls/render/context.h"
#include "ls/render/scene.h"

namespace ls::render {

enum class ToneMap { Reinhard, None };

/// The environment drawn behind the scene (the stream's environment image, wire/environment.h):
/// linear RGB radiance, width x height x 3 floats, row 0 at the zenith, rows uniform in zenith
/// angle down to the horizon, column j the azimuth [2 pi j / width, 2 pi (j + 1) / width) from
/// +x towards +y (the PolarMap's layout; the scene's +z is the zenith). Below the horizon, which
/// it does not cover, the backdrop is a dim ground: the horizon row at the same azimuth times
/// kBackdropGroundFactor (a grey ground lit by the horizon; not a measurement).
inline constexpr float kBackdropGroundFactor = 0.25f;
struct EnvImage {
  int width = 0, height = 0;
  std::vector<float> rgb;
};

/// The glossy-set rule's constants (RenderSettings::glossySets), measured with
/// bench/render/glossy_sets_bench.cpp (160 x 120, S = N shadow maps of 256^2, llvmpipe) against
/// the full computation (every light, its own shadow map, no culling, no set), tuned on
/// apartment, park and studio, checked on forest, night and sunset (equal prefixes and cell
/// levels, 8..1944 lights; bench/render/glossy_sets_table.py prints the table).
///  - Pay gate: the lobe over every light summed in the diffuse loop is 25-40 % faster than in
///    a loop of its own (park, 648 / 1944 lights, S = 0 / 16), and no H (N/9, N/27 lights) made
///    a frame measurably faster than it at any N of 8..1944, with S = N (each H light adds its
///    own map lookup; the shadow pass is most of the frame), S = 16 or S = 0 (differences within
///    the run-to-run noise of a shared 2-core box; bench/render/glossy_sets_*_llvmpipe.csv), so
///    the gate is closed: kGlossyMinLights = max, and the default image is the full computation
///    up to region culling (measured 0.00 %). A device where H pays can open it.
///  - Accuracy gate: image RMSE / glossyLobeError of the folds was at most 0.81 on the tuning
///    half where the estimate is >= 0.003 (below, a floor of <= 0.05 % RMSE from folded lights
///    taking their kept light's shadow map), so a tolerance of 0.01 keeps a set's image within
///    about 0.8 % of the full one.
inline constexpr std::size_t kGlossyMinLights = std::numeric_limits<std::size_t>::max();
inline constexpr double kGlossyTolerance = 0.01;
/// The most GPU memory the cached visibility may take (width x height x shadow maps bytes).
inline constexpr std::size_t kMaxVisibilityBytes = std::size_t{1} << 30;

struct RenderSettings {
  std::size_t shadowMaps = 16;     ///< S: shadow maps for the first S lights (clamped to lights)
  int shadowMapSize = 512;         ///< texels per side of each shadow map
  /// Keep shadow maps from frame to frame (ShadowCache); false: redraw every map every frame
  /// and prepare the lights every frame (the renderer before the cache, for comparisons).
  bool cacheShadows = true;
  /// At most this many maps whose light moved are redrawn per frame, most moved first (0: no
  /// limit); maps never drawn are drawn whatever the budget. FrameInfo says how stale the
  /// oldest waiting map is.
  std::size_t shadowUpdateBudget = 8;
  /// Penumbrae from each light's angular extent (PCSS); false: every light hard (3x3 PCF).
  bool softShadows = true;
  /// With S < N: the N lights clustered onto <= S maps (true), or lights beyond S unshadowed.
  /// Measured against every light shadowed (tests/render/acceleration_test.cpp, 144 lights,
  /// S = 16 / 48): mean image error 1.5 / 0.6 % clustered vs 7.5 / 5.6 % unshadowed under a
  /// sun, 2.0 / 0.7 % vs 5.6 / 3.9 % without; hence the default.
  bool clusterUnshadowed = true;
  bool regionCulling = true;       ///< paper 4.1
  std::size_t regionCount = 200;   ///< K regions for the culling
  /// Glossy L/H sets (paper 4.2) only where they stay in the bound and pay for themselves: with
  /// glossyHigh = 0 the rule, which with N >= glossyMinLights (the pay gate) takes the smallest
  /// n_H of N/27, N/9, N/3 (>= 8) whose H (ls_core foldLights: the first n_H lights, every other
  /// light's power folded into its nearest kept light, so the total and the power's place are
  /// kept for lights of any power, equal prefixes or cell levels) has an estimated lobe error
  /// (ls_core glossyLobeError at the scene's sharpest glossy exponent) <= glossyTolerance (the
  /// accuracy gate); otherwise the lobe uses every light. The choice is made once per light list
  /// (setLights) and settings. false: every light, always.
  bool glossySets = true;
  /// n_H > 0: H of min(n_H, N) lights, always (no rule; for comparisons).
  std::size_t glossyHigh = 0;
  /// H = the first n_H lights rescaled by N/n_H (makeLightSets, the paper's prefix) instead of
  /// the fold: right in expectation for equal-power prefixes only, biased for cell levels.
  bool glossyPrefix = false;
  double glossyTolerance = kGlossyTolerance;  ///< the rule's bound on glossyLobeError
  std::size_t glossyMinLights = kGlossyMinLights;  ///< the rule's pay gate: H only from N lights
  ToneMap toneMap = ToneMap::Reinhard;
  std::optional<double> exposureEv;  ///< fixed exposure (scale 2^EV) instead of the log-average
  double adaptedLogAverage = 0;    ///< natural-log average from ToneAdaptation (Reinhard, no EV)
  /// The environment image (setBackdrop) behind the scene, in the linear target before the
  /// tone map (the sky and the objects tone-mapped alike; alpha 0 there, so the log-average
  /// over the objects is unchanged); drawn when an image is set.
  bool backdrop = true;
  bool lightsInset = false;        ///< backdrop: light dots on an angular fisheye inset
  bool lightsView = false;         ///< --view lights: only the backdrop
  bool present = true;             ///< window: blit the display image to the screen
};

struct FrameTiming {
  double cpuMs = 0;    ///< wall time of render() on the CPU, including the log-average read back
  double gpuMs = -1;   ///< GPU time of an earlier frame's passes (timestamps); -1: not available
};

/// The passes of a frame, in order (renderer.h's header comment).
enum class Pass { Prepare, Geometry, ShadowUpdate, Visibility, Shading, Backdrop, ToneMap, Output };
inline constexpr std::size_t kPassCount = 8;
/// "prepare", "geometry", "shadow_update", "visibility", "shading", "backdrop", "tone_map",
/// "output".
const char* passName(Pass pass);

/// What the last render() used.
struct FrameInfo {
  std::size_t lights = 0;       ///< lights shaded
  std::size_t shadowMaps = 0;   ///< shadow-map layers in use (drawn now or cached)
  std::size_t shadowRedrawn = 0;     ///< maps drawn by this frame's shadow update
  std::size_t shadowStale = 0;       ///< maps over the threshold left for later (budget)
  std::size_t visibilityUpdated = 0;  ///< layers whose cached visibility this frame recomputed
  bool geometryDrawn = false;   ///< the geometry pass ran (first frame, resize)
  std::uint64_t shadowStaleFrames = 0;  ///< frames the oldest of those has waited
  bool prepared = false;        ///< the prepare pass ran (the list or its settings changed)
  /// Per pass: CPU time of this frame (ms), and the GPU time of the latest frame whose
  /// timestamps are available (-1: none yet).
  double passCpuMs[kPassCount] = {};
  double passGpuMs[kPassCount] = {-1, -1, -1, -1, -1, -1, -1, -1};
  std::size_t glossyLights = 0; ///< lights of the glossy lobe (n_H, or all)
  double glossyError = -1;      ///< glossyLobeError of the last H tried (-1: none estimated)
  std::size_t meanRegionLights = 0;  ///< with culling: mean list length over regions
};

class Renderer {
 public:
  /// Compiles the shaders and uploads the scene. Errors (shader compile, missing GL 4.5
  /// features) are one line.
  static Result<std::unique_ptr<Renderer>> create(GlContext& context, const Scene& scene);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Any count (no cap: the lights live in an SSBO). Directions are normalised here; a light
  /// with a non-finite or negative rgb component, or a zero/non-finite direction, is dropped
  /// (counted in droppedLights()), so no NaN reaches a pixel.
  ///
  /// `extents` (empty, or one per light): each light's angular radius in radians, the patch of
  /// sky it stands for (the stream's per-light extent, schema 1.5); it sizes the light's
  /// penumbra. Empty, or a non-finite / negative value: a point light (hard shadow).
  /// A list equal to the one held (a steady stream) changes nothing: it is not prepared again.
  void setLights(const LightSet& lights, std::span<const float> extents = {});
  std::size_t droppedLights() const;
  /// The scene moved (or its shadows must be redrawn for another reason): every cached map is
  /// redrawn by the next frame.
  void invalidateShadows();
  /// The environment image drawn behind the scene (RenderSettings::backdrop); an empty one
  /// (width or height 0) removes it. Non-finite and negative values are drawn as 0.
  void setBackdrop(const EnvImage& image);
  /// Draws one frame at the context's current size. Headless: offscreen only.
  FrameTiming render(const RenderSettings& settings);
  const FrameInfo& lastFrame() const;
  /// Natural-log average exp-argument: mean over pixels of ln(kLogAverageDelta + Y), Y the
  /// Rec. 709 luminance of the linear frame (feed ToneAdaptation with it).
  double logAverageLuminance() const;
  /// The last frame's linear radiance, width * height * 3 floats, rows top-down.
  void readLinear(std::vector<float>& rgb) const;
  /// The last frame tone-mapped and sRGB-encoded, width * height * 4 bytes, rows top-down.
  void readDisplay(std::vector<std::uint8_t>& rgba) const;
  int width() const;
  int height() const;
  /// Waits until the GPU has finished every command so far (glFinish): for wall-clock frame
  /// timing in benchmarks and tools.
  void finish() const;

  struct Impl;

 private:
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::render
