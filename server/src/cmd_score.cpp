// lightstream-server score: the Figure-6 errors of light lists against the map they came from
// (diffuse irradiance RMSE over normals, shadowed irradiance on the plane under a sphere, both
// against exact quadrature of the map at --reference-polar), so a list from any path (sample,
// listen --json, export, a node's own) is compared with the same numbers the bench reports.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/core/reference.h"
#include "ls/io/image_io.h"
#include "ls/lightjson/light_json.h"
#include "processing_cli.h"

namespace ls::cli {
namespace {

struct ScoreOptions {
  std::string lights;  // a light list or sequence JSON
  std::string map;
  PolarSize referencePolar{1440, 360};  // finer than the maps: sources smaller than a cell
  bool lastOnly = false;
};

void runScore(const ScoreOptions& o) {
  std::vector<LightFrame> frames;
  if (Result<std::vector<LightFrame>> seq = readSequenceJson(o.lights)) {
    frames = std::move(seq.value());
  } else if (Result<LightSet> one = readLightsJson(o.lights)) {
    frames.push_back({0, std::move(one.value())});
  } else {
    throw UserError(o.lights + ": " + one.error());
  }
  if (frames.empty()) throw UserError(o.lights + ": no frames");
  const PolarSize size = o.referencePolar;
  Result<LoadedMap> loaded = loadEnvironmentMap(o.map, size.width, size.height);
  if (!loaded) throw UserError(loaded.error());
  const IrradianceReference ref(loaded->map);
  const ShadowScene scene;
  const std::vector<glm::dvec3> shadowRef = shadowReference(loaded->map, scene);
  const std::vector<glm::dvec3> normals = referenceNormals();
  std::printf("| frame | lights | diffuse | shadow |\n|---:|---:|---:|---:|\n");
  const std::size_t first = o.lastOnly ? frames.size() - 1 : 0;
  for (std::size_t k = first; k < frames.size(); ++k) {
    const LightSet& l = frames[k].lights;
    std::printf("| %llu | %zu | %.5f | %.5f |\n",
                static_cast<unsigned long long>(frames[k].index), l.size(),
                diffuseError(l, ref, normals), relativeRmse(shadowEstimate(l, scene), shadowRef));
  }
}

}  // namespace

void addScoreCommand(CLI::App& app) {
  auto o = std::make_shared<ScoreOptions>();
  CLI::App* cmd = app.add_subcommand(
      "score", "Diffuse and shadow error of light lists against exact quadrature of a map");
  cmd->add_option("lights", o->lights, "Light list or sequence JSON (sample, listen, export)")
      ->required();
  cmd->add_option("map", o->map, "The environment map the lights estimate")->required();
  addPolarOption(*cmd, o->referencePolar, "--reference-polar",
                 "Map size WxH of the exact quadrature");
  cmd->add_flag("--last", o->lastOnly, "Only the last frame of a sequence");
  cmd->callback([o] { runScore(*o); });
}

}  // namespace ls::cli
