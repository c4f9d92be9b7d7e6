// The render approximations against the full computation (issue 17, part 5): the built-in
// scene (bunny, glossy sphere, ground) lit by the lights of a bundled map, equal-power prefixes
// and cell-weighted levels at 8 / 24 / 72 / 216 / 648 / 1944 lights, every light with its own
// shadow map (S = N), headless EGL.
//
// Full computation: every light, its own shadow map, no region culling, no glossy set (the lobe
// over every light). Against it, each with region culling on (RenderSettings default):
//   off       glossySets = false: the lobe over every light, summed in the diffuse loop (exact
//             up to the culling);
//   all       H = every light: the same sums in a loop of their own (the renderer before the
//             lobe joined the diffuse loop), for the frame time;
//   on        the paper's H: the first n_H = min(64, max(8, N/4)) lights rescaled by N/n_H
//             (glossyPrefix; the renderer's default before the rule);
//   fold      H of the same n_H by foldLights (every light's power into its nearest kept one);
//   fold27/9/3  folded H of N/27, N/9, N/3 lights (the rule's candidates), each with its
//             estimated lobe error, for tuning the rule;
//   gated     the rule with its pay gate open (glossyMinLights = 0): its accuracy gate alone;
//   adaptive  RenderSettings defaults (the rule) with S = N.
// Errors are on the luminance of the linear HDR image over covered pixels: rmse = RMS of the
// per-pixel difference / mean of the full image; max = the largest per-pixel |difference| /
// that mean. Frame ms: render() + glFinish of the frame measured (the first with that mode, so
// it includes choosing H, as a changed light list does), or with --reps k > 0 the median of k
// more frames.
//
// Run: build/bench/glossy_sets_bench [--maps apartment,park] [--counts 8,24] [--size 160x120]
//        [--map-size 256] [--reps 3] [--modes off,adaptive] [--shadows S] > table.csv
// --shadows S: S maps for every N (0: none; S < N clustered, the RenderSettings default), in
// the full computation too, so the rows isolate the glossy sets at a budget that does not cover
// the lights.
// One CSV row per map x weighting x N x mode on stdout; progress on stderr.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "ls/core/cell_weights.h"
#include "ls/core/lights.h"
#include "ls/io/image_io.h"
#include "ls/render/context.h"
#include "ls/render/renderer.h"
#include "ls/render/scene.h"
#include "image_compare.h"

namespace {

using ls::render::RenderSettings;

std::size_t oldHigh(std::size_t n) {
  return std::min<std::size_t>(n, std::min<std::size_t>(64, std::max<std::size_t>(8, n / 4)));
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> maps = {"apartment", "park", "studio", "forest", "night", "sunset"};
  std::vector<std::size_t> counts = {8, 24, 72, 216, 648, 1944};
  int width = 160, height = 120, mapSize = 256, reps = 3;
  std::optional<std::size_t> shadows;  // none: S = N
  std::vector<std::string> modes = {"off", "on", "fold", "fold27", "fold9", "fold3", "adaptive"};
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
    } else if (k == "--shadows") {
      shadows = std::stoul(v);
    } else if (k == "--reps") {
      reps = std::stoi(v);
    } else if (k == "--modes") {
      modes = ls::bench::splitList(v);
    } else {
      std::fprintf(stderr, "glossy_sets_bench: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  ls::bench::HeadlessRenderer gl = ls::bench::makeHeadlessRenderer("glossy_sets_bench", width, height, mapSize);
  if (!gl.renderer) return 1;
  ls::render::Renderer& r = *gl.renderer;
  std::printf("map,weights,lights,mode,n_h,estimate,rmse,max,ms\n");
  const std::size_t maxCount = *std::max_element(counts.begin(), counts.end());
  std::vector<float> full, img;
  for (const std::string& name : maps) {
    const auto loaded =
        ls::loadEnvironmentMap(std::filesystem::path(LS_DATA_DIR) / "hdri" / (name + ".exr"));
    if (!loaded.ok()) {
      std::fprintf(stderr, "glossy_sets_bench: %s\n", loaded.error().c_str());
      return 1;
    }
    const ls::PolarMap& map = loaded.value().map;
    ls::SampleOptions so;
    so.count = maxCount;
    const ls::LightSet all = ls::sampleLights(map, so).lights;
    ls::CellWeighter weighter(map.width, map.height);
    for (const char* weights : {"equal", "cells"}) {
      for (std::size_t n : counts) {
        const ls::LightSet lights =
            std::string(weights) == "equal"
                ? all.prefix(n)
                : weighter.weight(map, std::span<const glm::vec3>(all.direction.data(), n));
        r.setLights(lights);
        RenderSettings base;
        base.toneMap = ls::render::ToneMap::None;
        base.shadowMaps = shadows.value_or(n);
        base.shadowMapSize = mapSize;
        base.shadowUpdateBudget = 0;  // every image exact for its list
        RenderSettings ref = base;
        ref.regionCulling = false;
        ref.glossySets = false;
        r.render(ref);
        r.readLinear(full);
        for (const std::string& mode : modes) {
          RenderSettings s = base;
          if (mode == "gated") {
            s.glossyMinLights = 0;  // the rule's accuracy gate alone
          } else if (mode == "off") {
            s.glossySets = false;
          } else if (mode == "all") {
            s.glossyHigh = n;  // H = every light: the lobe in its own loop, as before the fusion
          } else if (mode == "on") {
            s.glossyPrefix = true;
            s.glossyHigh = oldHigh(n);
          } else if (mode == "fold") {
            s.glossyHigh = oldHigh(n);
          } else if (mode.rfind("fold", 0) == 0) {
            const std::size_t div = std::stoul(mode.substr(4));
            if (n / div < 8) continue;
            s.glossyHigh = n / div;
          }
          r.finish();
          const auto first = std::chrono::steady_clock::now();
          r.render(s);
          r.finish();
          const double firstMs = std::chrono::duration<double, std::milli>(
                                     std::chrono::steady_clock::now() - first).count();
          r.readLinear(img);
          const ls::bench::ImageError e = ls::bench::imageError(img, full);
          const ls::render::FrameInfo info = r.lastFrame();
          std::vector<double> ms;
          for (int k = 0; k < reps; ++k) {
            r.finish();
            const auto t0 = std::chrono::steady_clock::now();
            r.render(s);
            r.finish();
            ms.push_back(std::chrono::duration<double, std::milli>(
                             std::chrono::steady_clock::now() - t0).count());
          }
          std::sort(ms.begin(), ms.end());
          const double med = ms.empty() ? firstMs : ms[ms.size() / 2];
          std::printf("%s,%s,%zu,%s,%zu,%.5f,%.5f,%.5f,%.2f\n", name.c_str(), weights, n,
                      mode.c_str(), info.glossyLights, info.glossyError, e.rmse, e.max, med);
          std::fflush(stdout);
        }
        std::fprintf(stderr, "%s %s %zu done\n", name.c_str(), weights, n);
        if (gl.context->glErrors() != 0) {
          std::fprintf(stderr, "glossy_sets_bench: GL errors\n");
          return 1;
        }
      }
    }
  }
  return 0;
}
