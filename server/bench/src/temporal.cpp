// Flicker against error against latency: every filter, light count and method on sequences that
// exercise what a live sky does (rotation, power flicker, sensor noise, a fluorescent lamp, a
// sun crossing the seam, an occluder). Flicker alone would reward freezing the lights, so each
// row also gives the error against the reference aligned by the filter's delay.
#include "ls/bench/temporal.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <tuple>

#include <glm/geometric.hpp>
#include <spdlog/spdlog.h>

#include "ls/bench/error.h"
#include "ls/core/animation.h"
#include "ls/core/cluster.h"
#include "ls/core/flicker.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/core/reference.h"
#include "ls/core/temporal_filter.h"
#include "ls/io/image_io.h"

namespace ls::bench {
namespace {

struct TemporalRow {
  std::string map, sequence, method, filter, weights;
  std::size_t n = 0;
  std::size_t q = 0;  // cluster budget, 0 = not clustered
  double flicker = 0, referenceFlicker = 0, error = 0, latencyMs = 0;
  std::size_t delay = 0, bestDelay = 0;  // reported (rounded) and error-minimising delay
  // Of the list the node draws (index i is one light from frame to frame): the angle between a
  // light's directions in consecutive frames over all lights and frames (p99, max) [deg], and
  // the relative frame-to-frame change of the lights' luminous power,
  // sqrt(Sum (Y_i[t] - Y_i[t-1])^2 / Sum Y_i[t]^2).
  double motionP99 = 0, motionMax = 0, powerChange = 0;
};

// Light motion and power change of a sequence of light lists, frame to frame.
class MotionMeter {
 public:
  void add(const LightSet& s) {
    if (started_) {
      const std::size_t n = std::min(s.size(), prev_.size());
      for (std::size_t i = 0; i < n; ++i) {
        const double c = std::clamp(
            static_cast<double>(glm::dot(s.direction[i], prev_.direction[i])), -1.0, 1.0);
        angles_.push_back(std::acos(c) * 180.0 / 3.141592653589793);
        const glm::vec3 a = s.rgb[i], b = prev_.rgb[i];
        const double ya = luminance(a.x, a.y, a.z), yb = luminance(b.x, b.y, b.z);
        dy2_ += (ya - yb) * (ya - yb);
        y2_ += ya * ya;
      }
    }
    prev_ = s;
    started_ = true;
  }
  void finish(TemporalRow& r) {
    if (angles_.empty()) return;
    const auto k = static_cast<std::ptrdiff_t>(
        std::min(angles_.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(angles_.size()))));
    std::nth_element(angles_.begin(), angles_.begin() + k, angles_.end());
    r.motionP99 = angles_[static_cast<std::size_t>(k)];
    r.motionMax = *std::max_element(angles_.begin(), angles_.end());
    r.powerChange = y2_ > 0 ? std::sqrt(dy2_ / y2_) : 0.0;
  }

 private:
  LightSet prev_;
  bool started_ = false;
  std::vector<double> angles_;
  double dy2_ = 0, y2_ = 0;
};

double geoMean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += std::log(std::max(x, 1e-300));
  return v.empty() ? 0.0 : std::exp(s / static_cast<double>(v.size()));
}

}  // namespace

void runTemporalBench(const TemporalBenchOptions& o) {
  const PolarSize polar = o.polar;
  const std::vector<AnimationKind>& kinds = o.sequences;
  for (AnimationKind k : kinds) {
    if (k == AnimationKind::Static) throw BenchError("temporal bench: 'static' is no sequence");
  }
  const std::vector<Method> methods =
      o.methods.empty() ? std::vector<Method>{Method::Havran, Method::Standard} : o.methods;
  for (Method m : methods) {
    if (m == Method::MedianCut) {
      throw BenchError("temporal bench method must be havran or standard, not 'median-cut'");
    }
  }
  if (o.counts.empty()) throw BenchError("temporal bench: no light counts");
  const std::vector<Weighting>& weightings = o.weights;
  const std::size_t maxN = *std::max_element(o.counts.begin(), o.counts.end());
  const ShadowScene scene;
  std::vector<TemporalRow> rows;

  for (const std::string& path : o.maps) {
    Result<LoadedMap> loaded = loadEnvironmentMap(path, polar.width, polar.height);
    if (!loaded) throw BenchError(loaded.error());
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
          for (FilterChoice filterChoice : o.filters) {
            for (Weighting weighting : weightings) {
              // The same per-frame path as sample and serve (FrameProcessor); with cell weights
              // the list of N is the cell-integrated level, filtered on its own.
              ProcessingOptions choice;
              choice.lights = n;
              choice.method = method;
              choice.fps = o.fps;
              choice.filter = filterChoice;
              choice.weighting = weighting;
              FrameProcessorOptions po = frameProcessorOptions(choice);
              po.cells = o.cells;
              po = singleListOptions(po);
              const bool clusterToo = o.clusterBudget > 0 && n == maxN;
              for (int clustered = 0; clustered <= (clusterToo ? 1 : 0); ++clustered) {
                FrameProcessor processor(po);
                std::vector<FrameValues> estimate;
                MotionMeter motion;
                for (std::size_t t = 0; t < maps.size(); ++t) {
                  const auto time = static_cast<std::uint64_t>(
                      std::llround(static_cast<double>(t) * 1e9 / o.fps));
                  const LightSet& filtered =
                      singleList(processor.process(maps[t], time), weighting);
                  if (!clustered) motion.add(filtered);
                  if (clustered) {
                    ClusterOptions co;
                    co.budget = o.clusterBudget;
                    estimate.push_back(
                        shadowEstimate(clusterLights(filtered, co).lights, scene));
                  } else {
                    estimate.push_back(shadowEstimate(filtered, scene));
                  }
                }
                const auto delay =
                    static_cast<std::size_t>(std::lround(processor.delayFrames()));
                TemporalRow r;
                r.map = mapName;
                r.sequence = std::string(animationName(kind));
                r.method = std::string(methodName(method));
                r.filter = std::string(filterChoiceName(filterChoice));
                r.weights = std::string(weightingName(weighting));
                r.n = n;
                r.q = clustered ? o.clusterBudget : 0;
                r.flicker = flicker(estimate, reference);
                r.referenceFlicker = refFlicker;
                r.error = delayAlignedError(estimate, reference, delay);
                r.latencyMs = processor.delayMs();
                r.delay = delay;
                r.bestDelay = bestDelay(estimate, reference, std::min<std::size_t>(
                                                                 3 * delay + 2, maps.size() / 2));
                motion.finish(r);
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
              "| latency (ms) | delay | best delay | motion p99 (deg) | motion max (deg) "
              "| power change |\n"
              "|---|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const TemporalRow& r : rows) {
    const std::string n = r.q ? std::to_string(r.n) + "->Q" + std::to_string(r.q)
                              : std::to_string(r.n);
    std::printf("| %s | %s | %s | %s | %s | %s | %.4f | %.4f | %.4f | %.1f | %zu | %zu | %.2f "
                "| %.2f | %.4f |\n",
                r.map.c_str(), r.sequence.c_str(), r.method.c_str(), n.c_str(), r.filter.c_str(),
                r.weights.c_str(), r.flicker, r.referenceFlicker, r.error, r.latencyMs, r.delay,
                r.bestDelay, r.motionP99, r.motionMax, r.powerChange);
  }

  // Summary over the maps: each row's flicker and error relative to the unfiltered row of the
  // same map, sequence, method, weighting and N (geometric mean and worst map), and the worst
  // map's motion and power change.
  using Key = std::tuple<std::string, std::string, std::size_t, std::string, std::string>;
  std::map<Key, const TemporalRow*> none;
  for (const TemporalRow& r : rows)
    if (r.filter == "none" && r.q == 0)
      none[{r.map + "/" + r.sequence, r.method, r.n, r.weights, ""}] = &r;
  struct Agg {
    std::vector<double> f, e;
    double p99 = 0, max = 0, power = 0;
  };
  std::map<Key, Agg> agg;
  for (const TemporalRow& r : rows) {
    if (r.q != 0) continue;
    const auto it = none.find({r.map + "/" + r.sequence, r.method, r.n, r.weights, ""});
    if (it == none.end()) continue;
    Agg& a = agg[{r.sequence, r.method, r.n, r.filter, r.weights}];
    a.f.push_back(it->second->flicker > 0 ? r.flicker / it->second->flicker : 0.0);
    a.e.push_back(it->second->error > 0 ? r.error / it->second->error : 0.0);
    a.p99 = std::max(a.p99, r.motionP99);
    a.max = std::max(a.max, r.motionMax);
    a.power = std::max(a.power, r.powerChange);
  }
  if (agg.empty()) return;
  std::printf("\nSummary over %zu maps: F and error relative to no filter (geometric mean / worst "
              "map); motion and power change: worst map.\n\n",
              o.maps.size());
  std::printf("| sequence | method | N | filter | weights | F/F_none | worst | error/none | worst "
              "| motion p99 | motion max | power change |\n"
              "|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& [k, a] : agg) {
    std::printf("| %s | %s | %zu | %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.4f |\n",
                std::get<0>(k).c_str(), std::get<1>(k).c_str(), std::get<2>(k),
                std::get<3>(k).c_str(), std::get<4>(k).c_str(), geoMean(a.f),
                *std::max_element(a.f.begin(), a.f.end()), geoMean(a.e),
                *std::max_element(a.e.begin(), a.e.end()), a.p99, a.max, a.power);
  }
}

}  // namespace ls::bench
