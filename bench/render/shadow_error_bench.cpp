// Shadow error (issue 19, part 2): the built-in scene (bunny, glossy sphere, ground) lit by a
// bundled map's cell-weighted levels of 24, 72 and 216 lights, against the level of 1944 lights
// with every light hard-shadowed by its own map (rendered in batches of 216 lights, their linear
// images summed: the renderer is linear in the lights). Each level is rendered
//   hard     every light its own map, a point light (softShadows = false);
//   extent   every light its own map, the penumbra sized by its cell's angular extent (PCSS);
//   default  RenderSettings defaults (16 maps, the lights beyond clustered onto them, extents).
// Errors on the luminance of the linear image over covered pixels: rmse = RMS of the per-pixel
// difference / mean of the reference; mean = mean |difference| / that mean. The maps split into
// the tuning half (apartment, park, studio) and the checking half (forest, night, sunset).
//
// Run: build/bench/shadow_error_bench [--maps park,forest] [--counts 24,72,216] [--size 320x240]
//        [--map-size 512] [--out DIR]  > table.csv
// --out DIR writes each render as DIR/<map>-<lights>-<mode>.png (Reinhard at the reference's
// log-average) for looking at. One CSV row per map x N x mode on stdout; progress on stderr.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "ls/core/cell_weights.h"
#include "ls/core/lights.h"
#include "ls/io/image_io.h"
#include "ls/render/context.h"
#include "ls/render/image_out.h"
#include "ls/render/renderer.h"
#include "ls/render/scene.h"
#include "image_compare.h"
#include "ls/render/tonemap.h"

namespace {

using ls::render::RenderSettings;

// Reinhard of a linear image at a fixed log-average (so that every picture of a map compares).
void writePicture(const std::filesystem::path& path, int w, int h, const std::vector<float>& rgb,
                  double logAverage) {
  const double scale = ls::render::reinhardScale(logAverage, std::nullopt);
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(w) * h * 4);
  const auto srgb = [](double c) {
    c = std::clamp(c, 0.0, 1.0);
    c = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
    return static_cast<std::uint8_t>(std::lround(255.0 * c));
  };
  for (std::size_t i = 0; i < static_cast<std::size_t>(w) * h; ++i) {
    const double y = ls::bench::luminance(&rgb[3 * i]), ys = y * scale;
    const double k = y > 0 ? (ys / (1.0 + ys)) / y : 0.0;
    for (int c = 0; c < 3; ++c) rgba[4 * i + c] = srgb(rgb[3 * i + c] * k);
    rgba[4 * i + 3] = 255;
  }
  if (!ls::render::writePng(path, w, h, rgba)) std::fprintf(stderr, "cannot write %s\n", path.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> maps = {"apartment", "park", "studio", "forest", "night", "sunset"};
  std::vector<std::size_t> counts = {24, 72, 216};
  int width = 320, height = 240, mapSize = 512;
  std::filesystem::path out;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--maps") {
      maps = ls::bench::splitList(v);
    } else if (k == "--counts") {
      counts.clear();
      for (const std::string& c : ls::bench::splitList(v)) counts.push_back(std::stoul(c));
    } else if (k == "--size") {
      std::sscanf(v.c_str(), "%dx%d", &width, &height);
    } else if (k == "--map-size") {
      mapSize = std::stoi(v);
    } else if (k == "--out") {
      out = v;
      std::filesystem::create_directories(out);
    } else {
      std::fprintf(stderr, "shadow_error_bench: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  ls::bench::HeadlessRenderer gl = ls::bench::makeHeadlessRenderer("shadow_error_bench", width, height, mapSize);
  if (!gl.renderer) return 1;
  ls::render::Renderer& r = *gl.renderer;
  std::printf("map,half,lights,mode,maps,rmse,mean\n");
  constexpr std::size_t kReference = 1944, kBatch = 216;
  std::vector<float> reference, img;
  for (const std::string& name : maps) {
    const auto loaded =
        ls::loadEnvironmentMap(std::filesystem::path(LS_DATA_DIR) / "hdri" / (name + ".exr"));
    if (!loaded.ok()) {
      std::fprintf(stderr, "shadow_error_bench: %s\n", loaded.error().c_str());
      return 1;
    }
    const char* half =
        (name == "apartment" || name == "park" || name == "studio") ? "tuning" : "checking";
    const ls::PolarMap& map = loaded.value().map;
    ls::SampleOptions so;
    so.count = kReference;
    const ls::LightSet all = ls::sampleLights(map, so).lights;
    ls::CellWeighter weighter(map.width, map.height);
    const auto level = [&](std::size_t n, std::vector<float>& extents) {
      ls::LightSet l = weighter.weight(map, std::span<const glm::vec3>(all.direction.data(), n));
      const std::span<const float> e = weighter.extents();
      extents.assign(e.begin(), e.end());
      return l;
    };
    RenderSettings base;
    base.toneMap = ls::render::ToneMap::None;
    base.shadowMapSize = mapSize;
    base.shadowUpdateBudget = 0;  // every image exact for its list
    base.glossySets = false;
    base.clusterUnshadowed = false;
    // The reference: 1944 lights, each its own hard map, in batches.
    std::vector<float> ext;
    const ls::LightSet ref = level(kReference, ext);
    reference.clear();
    for (std::size_t first = 0; first < ref.size(); first += kBatch) {
      ls::LightSet batch;
      for (std::size_t i = first; i < std::min(ref.size(), first + kBatch); ++i) {
        batch.push(ref.direction[i], ref.rgb[i]);
      }
      RenderSettings s = base;
      s.shadowMaps = batch.size();
      s.softShadows = false;
      r.setLights(batch);
      r.render(s);
      r.readLinear(img);
      if (reference.empty()) reference.assign(img.size(), 0.0f);
      for (std::size_t k = 0; k < img.size(); ++k) reference[k] += img[k];
    }
    double logSum = 0;
    std::size_t covered = 0;
    for (std::size_t k = 0; k + 2 < reference.size(); k += 3) {
      const double y = ls::bench::luminance(&reference[k]);
      if (y > 0) {
        logSum += std::log(ls::render::kLogAverageDelta + y);
        ++covered;
      }
    }
    const double logAverage = covered ? logSum / static_cast<double>(covered) : 0.0;
    if (!out.empty()) writePicture(out / (name + "-1944-reference.png"), width, height, reference, logAverage);
    for (std::size_t n : counts) {
      const ls::LightSet lights = level(n, ext);
      for (const char* mode : {"hard", "extent", "default"}) {
        RenderSettings s = base;
        const std::string m = mode;
        s.shadowMaps = n;
        s.softShadows = m != "hard";
        if (m == "default") {
          s = RenderSettings{};
          s.toneMap = ls::render::ToneMap::None;
          s.shadowMapSize = mapSize;
          s.shadowUpdateBudget = 0;
        }
        r.setLights(lights, ext);
        r.render(s);
        r.readLinear(img);
        const ls::bench::ImageError e = ls::bench::imageError(img, reference);
        std::printf("%s,%s,%zu,%s,%zu,%.5f,%.5f\n", name.c_str(), half, n, mode,
                    r.lastFrame().shadowMaps, e.rmse, e.mean);
        std::fflush(stdout);
        if (!out.empty()) {
          writePicture(out / (name + "-" + std::to_string(n) + "-" + mode + ".png"), width, height,
                       img, logAverage);
        }
      }
    }
    std::fprintf(stderr, "%s done\n", name.c_str());
    if (gl.context->glErrors() != 0) {
      std::fprintf(stderr, "shadow_error_bench: GL errors\n");
      return 1;
    }
  }
  return 0;
}
