// lightstream-server synth: an equirect map seen by the synthetic HDR fisheye camera, written as
// 16-bit PNG frames with their lens, response and ground-truth files (synth_camera.h).
#include <cstdio>
#include <memory>
#include <string>

#include <spdlog/spdlog.h>

#include "capture_cli.h"
#include "cli_common.h"
#include "ls/cli/options.h"
#include "ls/core/animation.h"
#include "ls/capture/synth_camera.h"

namespace ls::cli {
namespace {

struct SynthCommandOptions {
  std::string map;
  std::uint64_t frames = 1;
  std::string out;
  std::string animation = "static";
  double fps = 21.0;
  std::string size = "1024x1024";
  std::uint64_t seed = 1;
  bool mono = false;
  double noise = 1.5;
  double fixedPattern = 0.0;
  double vignetting = 0.0;
  int supersample = 2;
  std::string exposureSteps;
  double exposure = 0.0;
};

void runSynth(const SynthCommandOptions& c) {
  capture::SourceOptions so;
  so.fps = c.fps;
  so.seed = c.seed;
  so.animation = c.animation == "static" ? std::string() : c.animation;
  Result<capture::SynthCameraOptions> opt = capture::synthOptionsFrom(so);
  if (!opt) throw UserError(opt.error());
  capture::SynthCameraOptions& o = opt.value();
  const Size2 size = parseSize(c.size);
  o.lens = capture::defaultSynthLens(size.width, size.height);
  o.color = !c.mono;
  o.noiseSigmaCodes = c.noise;
  o.fixedPatternSigmaCodes = c.fixedPattern;
  o.vignetting = c.vignetting;
  o.supersample = c.supersample;
  o.exposure = c.exposure;
  if (!c.exposureSteps.empty()) {
    Result<std::vector<capture::ExposureStep>> steps = capture::parseExposureSteps(c.exposureSteps);
    if (!steps) throw UserError(steps.error());
    o.exposureSteps = std::move(steps.value());
  }
  Result<capture::SynthCamera> cam = capture::SynthCamera::open(c.map, o);
  if (!cam) throw UserError(cam.error());
  spdlog::info("synth {}: {}x{} {}, exposure {:.4g}, animation {}, {} frames -> {}", c.map,
               size.width, size.height, o.color ? "RGB16" : "Mono16", cam->exposure(),
               c.animation, c.frames, c.out);
  const double t0 = nowSeconds();
  Status s = capture::writeSynthSequence(
      cam.value(), c.frames, c.out, [t0](std::uint64_t k, std::uint64_t n) {
        const double dt = nowSeconds() - t0;
        std::fprintf(stderr, "\rframe %llu/%llu  %.1f s  (%.2f frames/s)%s",
                     static_cast<unsigned long long>(k), static_cast<unsigned long long>(n), dt,
                     dt > 0.0 ? static_cast<double>(k) / dt : 0.0, k == n ? "\n" : "");
        std::fflush(stderr);
      });
  if (!s) throw UserError(s.error());
}

}  // namespace

// Declared here until cli_common.h lists it with the other subcommands.
void addSynthCommand(CLI::App& app);

void addSynthCommand(CLI::App& app) {
  auto o = std::make_shared<SynthCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Render an equirect map through the synthetic HDR fisheye camera: frame_%05d.png "
               "(16-bit, 12-bit log codes), truth_%05d.exr (true 360x90 PolarMap), lens.yaml, "
               "response.yaml");
  cmd->add_option("map", o->map, "Environment map (EXR, HDR, PFM, PNG), equirectangular")
      ->required();
  cmd->add_option("--frames", o->frames, "Number of frames")->capture_default_str()
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1000000}));
  cmd->add_option("--out", o->out, "Output folder (created if needed)")->required();
  cmd->add_option("--animation", o->animation, kAnimationChoices)
      ->capture_default_str()
      ->check(nameCheck([](const std::string& n) { return parseAnimation(n).has_value(); },
                        kAnimationChoices));
  cmd->add_option("--fps", o->fps, "Frame rate, Hz")->capture_default_str()
      ->check(CLI::Range(0.001, 1e6));
  cmd->add_option("--size", o->size, "Sensor size WxH")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Noise seed")->capture_default_str();
  cmd->add_flag("--mono", o->mono, "Mono16 luminance frames (default: RGB16)");
  cmd->add_option("--noise", o->noise, "Temporal noise sigma, codes")->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--fixed-pattern", o->fixedPattern, "Fixed-pattern noise sigma, codes")
      ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--vignetting", o->vignetting,
                  "v of V = 1/(1 + v rho^2)^2 (0: off; not undone by the calibration)")
      ->capture_default_str()->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--supersample", o->supersample, "s x s samples per pixel")
      ->capture_default_str()->check(CLI::Range(1, 16));
  cmd->add_option("--sensor-exposure", o->exposure, "Sensor signal per unit radiance (0: automatic)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e30));
  cmd->add_option("--exposure-steps", o->exposureSteps,
                  "FRAME:FACTOR,... exposure times the reference from FRAME on");
  cmd->callback([o] { runSynth(*o); });
}

}  // namespace ls::cli
