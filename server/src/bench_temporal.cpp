// Flicker against error against latency: every filter, light count and method on sequences that
// exercise what a live sky does (rotation, power flicker, sensor noise, a fluorescent lamp, a
// sun crossing the seam, an occluder). Flicker alone would reward freezing the lights, so each
// row also gives the error against the reference aligned by the filter's delay.
#include "bench_temporal.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/core/animation.h"
#include "ls/core/cluster.h"
#include "ls/core/flicker.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/core/reference.h"
#include "ls/core/temporal_filter.h"
#include "ls/io/image_io.h"

namespace ls::cli {
namespace {

struct Row {
  std::string map, sequence, method, filter, weights;
  std::size_t n = 0;
  std::size_t q = 0;  // cluster budget, 0 = not clustered
  double flicker = 0, referenceFlicker = 0, error = 0, latencyMs = 0;
};

}  // namespace

void runTemporalBench(const TemporalBenchOptions& o) {
  const Size2 polar = parseSize(o.polar);
  std::vector<AnimationKind> kinds;
  for (const std::string& s : o.sequences) {
    const auto k = parseAnimation(s);
    if (!k || *k == AnimationKind::Static) throw UserError("unknown sequence '" + s + "'");
    kinds.push_back(*k);
  }
  std::vector<Method> methods;
  for (const std::string& m : o.methods) {
    const Method method = methodFromName(m);
    if (method == Method::MedianCut) {
      throw UserError("temporal bench method must be havran or standard, not '" + m + "'");
    }
    methods.push_back(method);
  }
  for (const std::string& f : o.filters) filterFromName(f, o.fps);  // fail before the work
  std::vector<Weighting> weightings;
  for (const std::string& w : o.weights) {
    const Result<Weighting> r = weightingFromName(w);
    if (!r) throw UserError("--temporal-weights: " + r.error());
    weightings.push_back(r.value());
  }
  const std::size_t maxN = *std::max_element(o.counts.begin(), o.counts.end());
  const ShadowScene scene;
  std::vector<Row> rows;

  for (const std::string& path : o.maps) {
    Result<LoadedMap> loaded = loadEnvironmentMap(path, polar.width, polar.height);
    if (!loaded) throw UserError(loaded.error());
    const std::string mapName = std::filesystem::path(path).stem().string();
    for (AnimationKind kind : kinds) {
      AnimationOptions ao;
      ao.kind = kind;
      ao.fps = o.fps;
      const Animator animator(loaded->map, ao);
      // The exact reference of every frame: what the scene itself does.
      std::vector<PolarMap> maps;
      std::vector<FrameValues> reference;
      for (std::size_t t = 0; t < o.frames; ++t) {
        maps.push_back(animator.frame(t));
        reference.push_back(shadowReference(maps.back(), scene));
      }
      const double refFlicker = flicker(reference, reference);
      spdlog::info("temporal bench: {} {} ({} frames, reference flicker {:.4f})", mapName,
                   animationName(kind), o.frames, refFlicker);

      for (Method method : methods) {
        for (std::size_t n : o.counts) {
          for (const std::string& filterName : o.filters) {
            for (Weighting weighting : weightings) {
              // The same per-frame path as sample and serve (FrameProcessor); with cell weights
              // the list of N is the cell-integrated level, filtered on its own.
              FrameProcessorOptions po;
              po.sample.count = n;
              po.sample.method = method;
              po.filter.fps = o.fps;
              po.filter.kind = filterFromName(filterName, o.fps);
              po.weighting = weighting;
              po.cells = o.cells;
              po = singleListOptions(po);
              const bool clusterToo = o.clusterBudget > 0 && n == maxN;
              for (int clustered = 0; clustered <= (clusterToo ? 1 : 0); ++clustered) {
                FrameProcessor processor(po);
                const TemporalFilter& filter = processor.filter();
                std::vector<FrameValues> estimate;
                for (std::size_t t = 0; t < maps.size(); ++t) {
                  const auto time = static_cast<std::uint64_t>(
                      std::llround(static_cast<double>(t) * 1e9 / o.fps));
                  const LightSet& filtered =
                      singleList(processor.process(maps[t], time), weighting);
                  if (clustered) {
                    ClusterOptions co;
                    co.budget = o.clusterBudget;
                    estimate.push_back(
                        shadowEstimate(clusterLights(filtered, co).lights, scene));
                  } else {
                    estimate.push_back(shadowEstimate(filtered, scene));
                  }
                }
                const auto delay = static_cast<std::size_t>(std::lround(filter.delayFrames()));
                Row r;
                r.map = mapName;
                r.sequence = std::string(animationName(kind));
                r.method = std::string(methodName(method));
                r.filter = filterName;
                r.weights = std::string(weightingName(weighting));
                r.n = n;
                r.q = clustered ? o.clusterBudget : 0;
                r.flicker = flicker(estimate, reference);
                r.referenceFlicker = refFlicker;
                r.error = delayAlignedError(estimate, reference, delay);
                r.latencyMs = filter.delayMs(o.fps);
                rows.push_back(r);
              }
            }
          }
        }
      }
    }
  }

  std::printf("Temporal bench at %g fps, %zu frames per sequence, shadow scene %dx%d points.\n"
              "F = flicker of the estimate, F_ref = flicker of the exact reference (what the "
              "scene does),\nerror = relative RMSE against the reference aligned by the filter's "
              "delay, latency = that delay.\n\n",
              o.fps, o.frames, scene.gridSize, scene.gridSize);
  std::printf("| map | sequence | method | N | filter | weights | F | F_ref | error "
              "| latency (ms) |\n"
              "|---|---|---|---:|---|---|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    const std::string n = r.q ? std::to_string(r.n) + "->Q" + std::to_string(r.q)
                              : std::to_string(r.n);
    std::printf("| %s | %s | %s | %s | %s | %s | %.4f | %.4f | %.4f | %.1f |\n", r.map.c_str(),
                r.sequence.c_str(), r.method.c_str(), n.c_str(), r.filter.c_str(),
                r.weights.c_str(), r.flicker,
                r.referenceFlicker, r.error, r.latencyMs);
  }
}

}  // namespace ls::cli
