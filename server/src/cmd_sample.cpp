// lightstream-server sample: environment map(s) -> ordered light list JSON (+ preview).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/core/lights.h"
#include "ls/core/reference.h"
#include "ls/io/image_io.h"
#include "ls/io/light_json.h"
#include "ls/io/preview.h"

namespace ls::cli {
namespace {

enum class Metric { Diffuse, Shadow };

struct SampleCommandOptions {
  std::vector<std::string> inputs;
  SampleOptions sample;  // count, method, pattern
  std::string method = "havran";
  std::string pattern = "halton-relaxed";
  std::string polar = "360x90";
  std::string jsonPath;     // empty: stdout
  std::string previewPath;  // empty: none
  double targetError = 0.0; // 0: off
  std::string metric = "diffuse";
  std::size_t maxLights = 16384;
};

// The error of a light list against the exact quadrature of its map, for one metric. The
// references are computed once and reused for every candidate count.
class ErrorMeter {
 public:
  ErrorMeter(const PolarMap& map, Metric metric) : metric_(metric) {
    if (metric_ == Metric::Diffuse) {
      normals_ = referenceNormals();
      ref_ = std::make_unique<IrradianceReference>(map);
    } else {
      shadowRef_ = shadowReference(map, scene_);
    }
  }
  double operator()(const LightSet& lights) const {
    if (metric_ == Metric::Diffuse) return diffuseError(lights, *ref_, normals_);
    const std::vector<glm::dvec3> e = shadowEstimate(lights, scene_);
    return relativeRmse(e, shadowRef_);
  }

 private:
  Metric metric_;
  std::vector<glm::dvec3> normals_;
  std::unique_ptr<IrradianceReference> ref_;
  ShadowScene scene_;
  std::vector<glm::dvec3> shadowRef_;
};

void writeText(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    std::fflush(stdout);
    return;
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) throw UserError(path + ": cannot open for writing");
  out << text;
  if (!out.flush()) throw UserError(path + ": write failed");
}

void runSample(SampleCommandOptions& o) {
  const Size2 polar = parseSize(o.polar);
  if (auto m = parseMethod(o.method)) {
    o.sample.method = *m;
  } else {
    throw UserError("unknown --method '" + o.method + "' (havran, standard, median-cut)");
  }
  if (auto p = parsePattern(o.pattern)) {
    o.sample.pattern = *p;
  } else {
    throw UserError("unknown --pattern '" + o.pattern + "' (halton, halton-relaxed, sobol)");
  }
  if (o.metric != "diffuse" && o.metric != "shadow") {
    throw UserError("unknown --metric '" + o.metric + "' (diffuse, shadow)");
  }
  if (o.targetError < 0.0 || !std::isfinite(o.targetError)) {
    throw UserError("--target-error must be a positive relative error, e.g. 0.05");
  }
  if (o.inputs.size() != 1) throw UserError("sample takes exactly one map");

  const std::string& input = o.inputs.front();
  Result<LoadedMap> loaded = loadEnvironmentMap(input, polar.width, polar.height);
  if (!loaded) throw UserError(loaded.error());
  const PolarMap& map = loaded->map;
  const SanitizeReport& s = loaded->sanitized;
  if (s.total() > 0) {
    spdlog::warn("{}: sanitised {} pixel values to 0 ({} NaN, {} infinite, {} negative)", input,
                 s.total(), s.nan, s.infinite, s.negative);
  }

  // Model only what the scene requires: the smallest Halton-friendly N below the target.
  if (o.targetError > 0.0) {
    const Metric metric = o.metric == "shadow" ? Metric::Shadow : Metric::Diffuse;
    const ErrorMeter meter(map, metric);
    double best = INFINITY;
    std::size_t bestN = 0;
    bool reached = false;
    for (std::size_t n : haltonFriendlyCounts(1, o.maxLights)) {
      SampleOptions so = o.sample;
      so.count = n;
      const double err = meter(sampleLights(map, so).lights);
      if (err < best) {
        best = err;
        bestN = n;
      }
      if (err <= o.targetError) {
        reached = true;
        bestN = n;
        best = err;
        break;
      }
    }
    if (reached) {
      spdlog::info("{}: target {} error {:.4g} reached with N = {} (error {:.4g})", input,
                   o.metric, o.targetError, bestN, best);
    } else {
      spdlog::warn("{}: target {} error {:.4g} not reached up to N = {}; using N = {} (error "
                   "{:.4g})", input, o.metric, o.targetError, o.maxLights, bestN, best);
    }
    o.sample.count = bestN;
  }

  const double t0 = nowSeconds();
  const SampleResult result = sampleLights(map, o.sample);
  const double ms = 1e3 * (nowSeconds() - t0);

  Result<std::string> json = lightsToJson(result.lights);
  if (!json) throw UserError(json.error());
  writeText(o.jsonPath, json.value());

  const IrradianceReference ref(map);
  const double diffuse = diffuseError(result.lights, ref, referenceNormals());
  spdlog::info("{}: {} lights ({}, {}, {}x{}{}), power rgb ({:.6g}, {:.6g}, {:.6g}) Y {:.6g}, "
               "diffuse error {:.4g}, {:.3f} ms",
               input, result.lights.size(), methodName(o.sample.method),
               patternName(o.sample.pattern), map.width, map.height,
               loaded->wasPolar ? ", read as polar map" : "", result.totalRgb.x,
               result.totalRgb.y, result.totalRgb.z, result.totalLuminance, diffuse, ms);

  if (!o.previewPath.empty()) {
    if (Status st = writePreview(o.previewPath, map, result.lights); !st) {
      throw UserError(st.error());
    }
    spdlog::info("preview written to {}", o.previewPath);
  }
}

}  // namespace

void addSampleCommand(CLI::App& app) {
  auto o = std::make_shared<SampleCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "sample", "Sample an HDR environment map into an ordered list of directional lights");
  cmd->add_option("map", o->inputs,
                  "Environment map (.exr/.hdr): a full-sphere equirect map, or a map of exactly "
                  "the --polar size read as a PolarMap")
      ->required();
  cmd->add_option("-n,--lights", o->sample.count, "Number of lights N")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 20));
  cmd->add_option("--method", o->method, "havran | standard | median-cut")->capture_default_str();
  cmd->add_option("--pattern", o->pattern, "halton | halton-relaxed | sobol")
      ->capture_default_str();
  cmd->add_option("--polar", o->polar, "PolarMap size WxH (phi x theta)")->capture_default_str();
  cmd->add_option("--json", o->jsonPath, "Write the light list JSON here (default: stdout)");
  cmd->add_option("--preview", o->previewPath,
                  "Write a PNG: the map in angular fisheye projection with the lights");
  cmd->add_option("--target-error", o->targetError,
                  "Pick the smallest Halton-friendly N whose relative error against the exact "
                  "quadrature is at most E (overrides --lights)");
  cmd->add_option("--metric", o->metric, "Error for --target-error: diffuse | shadow")
      ->capture_default_str();
  cmd->add_option("--max-lights", o->maxLights, "Largest N --target-error may pick")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  cmd->callback([o] { runSample(*o); });
}

}  // namespace ls::cli
