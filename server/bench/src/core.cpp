// The core bench (ls/bench/core.h): error next to time, for every method and light count, on
// real maps.
#include "ls/bench/core.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

#include "clock.h"
#include "ls/bench/error.h"
#include "ls/core/animation.h"
#include "ls/core/flicker.h"
#include "ls/core/frame_processor.h"
#include "ls/core/light_count.h"
#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/median_cut.h"
#include "ls/core/procedural_maps.h"
#include "ls/core/reference.h"
#include "ls/core/sh.h"
#include "ls/core/stats.h"
#include "ls/io/image_io.h"

namespace ls::bench {

namespace fs = std::filesystem;

namespace {

// One map of the core bench and the half it belongs to.
struct BenchMap {
  std::string name;
  PolarMap map;
  PolarMap reference;  // the same map at the references' size
  bool tuning = true;  // tuning half (defaults are chosen on it) or checking half
};

// One configuration: method x pattern x weighting (median cut has no pattern).
struct Config {
  Method method = Method::Havran;
  Pattern pattern = Pattern::Halton;
  Weighting weighting = Weighting::Equal;
  std::string name() const {
    const std::string p = method == Method::MedianCut ? "-" : std::string(patternName(pattern));
    return std::string(methodName(method)) + " " + p + " " + std::string(weightingName(weighting));
  }
};

struct CoreRow {
  std::string map;
  bool tuning = true;
  Config config;
  std::size_t n = 0, produced = 0;
  double buildUs = 0, frameUs = 0, diffuse = 0, shadow = 0, flicker = 0;
};

// Median wall time of fn over `repeats` runs, in microseconds (at least one warm-up run).
template <class Fn>
double medianMicros(int repeats, Fn&& fn) {
  fn();
  std::vector<double> t;
  t.reserve(repeats);
  for (int r = 0; r < repeats; ++r) {
    const double t0 = nowSeconds();
    fn();
    t.push_back(1e6 * (nowSeconds() - t0));
  }
  return median(std::move(t));
}

// The halves (issue 11): each holds an indoor map, a sun and small bright sources, bundled
// and procedural alike, so a default chosen on the tuning half is tried on unlike maps.
bool inTuningHalf(const std::string& name, std::size_t index) {
  static const std::vector<std::string> tuning = {"apartment", "park",     "studio",
                                                  "horizon-sun", "softboxes", "window"};
  static const std::vector<std::string> checking = {"forest", "night", "sunset",
                                                    "high-sun", "lamps", "overcast"};
  if (std::find(tuning.begin(), tuning.end(), name) != tuning.end()) return true;
  if (std::find(checking.begin(), checking.end(), name) != checking.end()) return false;
  return index % 2 == 0;  // other maps alternate in the order given
}

std::vector<BenchMap> loadBenchMaps(CoreBenchOptions& o, PolarSize polar) {
  const bool bundled = o.maps.empty();
  if (bundled) o.maps = bundledMaps();
  const PolarSize ref = o.referencePolar.value_or(polar);
  const auto wanted = [&o](const std::string& name) {
    return o.only.empty() || std::find(o.only.begin(), o.only.end(), name) != o.only.end();
  };
  std::vector<BenchMap> maps;
  for (std::size_t k = 0; k < o.maps.size(); ++k) {
    const std::string name = fs::path(o.maps[k]).stem().string();
    if (!wanted(name)) continue;
    Result<LoadedMap> loaded = loadEnvironmentMap(o.maps[k], polar.width, polar.height);
    if (!loaded) throw BenchError(loaded.error());
    Result<LoadedMap> fine = loadEnvironmentMap(o.maps[k], ref.width, ref.height);
    if (!fine) throw BenchError(fine.error());
    maps.push_back({name, std::move(loaded->map), std::move(fine->map), inTuningHalf(name, k)});
  }
  if (o.procedural && bundled) {
    for (std::string_view name : proceduralMapNames()) {
      if (!wanted(std::string(name))) continue;
      maps.push_back({std::string(name), *proceduralMap(name, polar.width, polar.height),
                      *proceduralMap(name, ref.width, ref.height),
                      inTuningHalf(std::string(name), maps.size())});
    }
  }
  if (maps.empty()) throw BenchError("--only: no map of that name");
  if (!o.meanDirections) {
    for (BenchMap& m : maps) m.map.meanDirection.clear();
  }
  return maps;
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

// Geometric mean over rows of diffuse x shadow error: the score a default is chosen by.
double score(const std::vector<const CoreRow*>& rows) {
  if (rows.empty()) return std::numeric_limits<double>::infinity();
  double s = 0.0;
  for (const CoreRow* r : rows) {
    s += std::log(std::max(r->diffuse, 1e-12)) + std::log(std::max(r->shadow, 1e-12));
  }
  return std::exp(s / static_cast<double>(rows.size()));
}

}  // namespace

void runCoreBench(CoreBenchOptions o) {
  const PolarSize polar = o.polar;
  if (o.cells.subdivision < 1 || o.cells.subdivision > 8) {
    throw BenchError("--cell-subdivision must be in [1, 8]");
  }
  if (o.repeats < 1) throw BenchError("--repeats must be at least 1");
  const CellWeightOptions cells = o.cells;
  std::vector<Config> configs;
  const std::vector<Weighting>& weights = o.weights;
  for (Method method : o.methods) {
    for (Pattern pattern : o.patterns) {
      for (Weighting w : weights) configs.push_back({method, pattern, w});
      if (method == Method::MedianCut) break;  // one pattern: it has none
    }
  }
  const std::vector<BenchMap> maps = loadBenchMaps(o, polar);

  std::vector<CoreRow> rows;
  struct ShRow {
    std::string map;
    bool tuning;
    double diffuse;
  };
  std::vector<ShRow> shRows;
  const ShadowScene scene;
  const std::vector<glm::dvec3> normals = referenceNormals();
  for (const BenchMap& bm : maps) {
    const PolarMap& map = bm.map;
    spdlog::info("bench: {} ({} half, references)", bm.name, bm.tuning ? "tuning" : "checking");
    const IrradianceReference ref(bm.reference);
    const std::vector<glm::dvec3> shadowRef = shadowReference(bm.reference, scene);
    // Flicker: the map turning 0.5 degrees per frame, F of the shadow plane (flicker.h).
    std::vector<PolarMap> turning;
    for (std::size_t t = 0; t < o.flickerFrames; ++t) {
      turning.push_back(rotateAboutZenith(map, 0.5 * kPi / 180.0 * static_cast<double>(t)));
    }
    const std::vector<FrameValues> flickerRef = {shadowRef};  // its mean is F's denominator
    {
      const ShCoefficients sh = projectSh(map);
      std::vector<glm::dvec3> e, r;
      for (const glm::dvec3& n : normals) {
        e.push_back(shIrradiance(sh, n));
        r.push_back(ref.irradiance(n));
      }
      shRows.push_back({bm.name, bm.tuning, relativeRmse(e, r)});
    }

    for (const Config& c : configs) {
      spdlog::info("bench: {} {}", bm.name, c.name());
      // The CDF (or summed-area table) is built once per frame, whatever N.
      double buildUs = 0.0;
      switch (c.method) {
        // The per-frame path keeps one warp and rebuilds it (no allocation); median cut has
        // no rebuild, so its time includes allocating the summed-area tables.
        case Method::Havran: {
          HavranWarp w(map);
          buildUs = medianMicros(o.repeats, [&] { w.rebuild(map); });
          break;
        }
        case Method::Standard: {
          StandardWarp w(map);
          buildUs = medianMicros(o.repeats, [&] { w.rebuild(map); });
          break;
        }
        case Method::MedianCut:
          buildUs = medianMicros(o.repeats, [&] { MedianCut m(map); });
          break;
      }
      for (std::size_t n : o.counts) {
        // The lights come from the per-frame path that sample and serve run (FrameProcessor,
        // no temporal filter), as `sample --weights` writes them: one code path for all.
        ProcessingOptions choice;
        choice.lights = n;
        choice.method = c.method;
        choice.pattern = c.pattern;
        choice.weighting = c.weighting;
        choice.filter = FilterChoice::None;
        FrameProcessorOptions po = frameProcessorOptions(choice);
        po.cells = cells;
        po.cellSampleExponent = o.cellExponent;
        po = singleListOptions(po);
        FrameProcessor processor(po);
        CoreRow row;
        row.map = bm.name;
        row.tuning = bm.tuning;
        row.config = c;
        row.n = n;
        row.buildUs = buildUs;
        row.frameUs = medianMicros(o.repeats, [&] { processor.process(map, 0); });
        const LightSet& lights = singleList(processor.last(), c.weighting);
        row.produced = lights.size();
        row.diffuse = diffuseError(lights, ref, normals);
        row.shadow = relativeRmse(shadowEstimate(lights, scene), shadowRef);
        if (turning.size() >= 3) {
          FrameProcessor moving(po);
          std::vector<FrameValues> estimate;
          for (const PolarMap& m : turning) {
            const LightSet& l = singleList(moving.process(m, 0), c.weighting);
            estimate.push_back(shadowEstimate(l, scene));
          }
          row.flicker = flicker(estimate, flickerRef);
        }
        rows.push_back(row);
      }
    }
  }

  std::printf("| map | half | method | pattern | weights | N | CDF build (us) | whole frame (us) "
              "| diffuse err | shadow err | flicker F |\n"
              "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|\n");
  for (const CoreRow& r : rows) {
    std::printf("| %s | %s | %s | %s | %s | %zu%s | %.1f | %.1f | %.4f | %.4f | %.4f |\n",
                r.map.c_str(), r.tuning ? "tuning" : "checking",
                std::string(methodName(r.config.method)).c_str(),
                r.config.method == Method::MedianCut
                    ? "-"
                    : std::string(patternName(r.config.pattern)).c_str(),
                std::string(weightingName(r.config.weighting)).c_str(), r.n,
                r.produced == r.n ? "" : "*", r.buildUs, r.frameUs, r.diffuse, r.shadow, r.flicker);
  }
  if (std::any_of(rows.begin(), rows.end(), [](const CoreRow& r) { return r.produced != r.n; })) {
    std::printf("\n* fewer lights than asked (median cut stops at single cells or zero power)\n");
  }

  // Per half: mean over its maps at each N, as the tables give them.
  for (int half = 1; half >= 0; --half) {
    std::vector<std::string> names;
    for (const BenchMap& m : maps)
      if (m.tuning == (half == 1)) names.push_back(m.name);
    if (names.empty()) continue;
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
    std::printf("\n%s half (%s): mean diffuse / mean shadow error; mean flicker F, median whole "
                "frame (us)\n\n| configuration |", half ? "Tuning" : "Checking", list.c_str());
    for (std::size_t n : o.counts) std::printf(" N=%zu |", n);
    std::printf("\n|---|");
    for (std::size_t k = 0; k < o.counts.size(); ++k) std::printf("---|");
    std::printf("\n");
    for (const Config& c : configs) {
      std::printf("| %s |", c.name().c_str());
      for (std::size_t n : o.counts) {
        std::vector<double> d, s, f, t;
        for (const CoreRow& r : rows) {
          if (r.tuning != (half == 1) || r.n != n || r.config.name() != c.name()) continue;
          d.push_back(r.diffuse);
          s.push_back(r.shadow);
          f.push_back(r.flicker);
          t.push_back(r.frameUs);
        }
        std::printf(" %.4f / %.4f; %.4f, %.0f |", mean(d), mean(s), mean(f), median(t));
      }
      std::printf("\n");
    }
    std::vector<double> sh;
    for (const ShRow& r : shRows)
      if (r.tuning == (half == 1)) sh.push_back(r.diffuse);
    std::printf("| SH L2 probe (9 rgb coefficients, no shadows) | diffuse %.4f (every N) |\n",
                mean(sh));
  }

  // The default: the progressive configuration of least geometric-mean diffuse x shadow error
  // over the tuning half's maps and counts; its rank on the checking half is the check.
  std::vector<std::pair<double, std::string>> tuningScores, checkingScores;
  for (const Config& c : configs) {
    if (c.method == Method::MedianCut) continue;  // not progressive, no light identity
    std::vector<const CoreRow*> tune, check;
    for (const CoreRow& r : rows) {
      if (r.config.name() != c.name()) continue;
      (r.tuning ? tune : check).push_back(&r);
    }
    tuningScores.push_back({score(tune), c.name()});
    checkingScores.push_back({score(check), c.name()});
  }
  std::sort(tuningScores.begin(), tuningScores.end());
  std::sort(checkingScores.begin(), checkingScores.end());
  if (!tuningScores.empty()) {
    // A half without maps (e.g. --maps of one checking map) has no score: said, not ranked.
    const bool haveTuning = std::isfinite(tuningScores.front().first);
    const bool haveChecking = std::isfinite(checkingScores.front().first);
    std::printf("\nScore = geometric mean over maps and N of diffuse x shadow error (lower is "
                "better), progressive configurations:\n\n| rank | tuning half | score | "
                "checking half | score |\n|---:|---|---:|---|---:|\n");
    for (std::size_t k = 0; k < tuningScores.size(); ++k) {
      const std::string t = haveTuning ? tuningScores[k].second : "(no tuning map)";
      const std::string c = haveChecking ? checkingScores[k].second : "(no checking map)";
      const auto fmtScore = [](bool have, double v) {
        return have ? fmt::format("{:.3g}", v) : std::string("-");
      };
      std::printf("| %zu | %s | %s | %s | %s |\n", k + 1, t.c_str(),
                  fmtScore(haveTuning, tuningScores[k].first).c_str(), c.c_str(),
                  fmtScore(haveChecking, checkingScores[k].first).c_str());
    }
    if (!haveTuning || !haveChecking) {
      std::printf("\nNo default chosen: the %s half has no maps in this run (the bundled maps "
                  "and --procedural give both).\n", haveTuning ? "checking" : "tuning");
    }
  }
  if (!tuningScores.empty() && std::isfinite(tuningScores.front().first) &&
      std::isfinite(checkingScores.front().first)) {
    const auto at = std::find_if(checkingScores.begin(), checkingScores.end(), [&](const auto& p) {
      return p.second == tuningScores.front().second;
    });
    std::printf("\nChosen on the tuning half: %s; on the checking half it ranks %zu of %zu.\n",
                tuningScores.front().second.c_str(),
                static_cast<std::size_t>(at - checkingScores.begin()) + 1, checkingScores.size());
  }

  // --target-error: the light count each weighting needs per map (diffuse metric), with the
  // default method and pattern (SampleOptions{}).
  std::erase_if(o.targetErrors, [](double e) { return !(e > 0.0) || !std::isfinite(e); });
  if (!o.targetErrors.empty()) {
    std::printf("\n--target-error light counts (diffuse error against the quadrature, %s %s, "
                "N up to %zu; '>' not reached):\n\n| map | half |",
                std::string(methodName(SampleOptions{}.method)).c_str(),
                std::string(patternName(SampleOptions{}.pattern)).c_str(), o.maxLights);
    for (double e : o.targetErrors) std::printf(" E=%g equal | E=%g cells |", e, e);
    std::printf("\n|---|---|");
    for (std::size_t k = 0; k < o.targetErrors.size(); ++k) std::printf("---:|---:|");
    std::printf("\n");
    for (const BenchMap& bm : maps) {
      spdlog::info("bench: {} (target errors)", bm.name);
      std::printf("| %s | %s |", bm.name.c_str(), bm.tuning ? "tuning" : "checking");
      for (double e : o.targetErrors) {
        for (Weighting w : {Weighting::Equal, Weighting::Cells}) {
          ProcessingOptions choice;
          choice.weighting = w;
          const FrameProcessorOptions po = frameProcessorOptions(choice);
          const LightCountChoice c =
              chooseLightCount(bm.map, po, ErrorMetric::Diffuse, e, o.maxLights);
          std::printf(" %s%zu |", c.reached ? "" : ">", c.count);
        }
      }
      std::printf("\n");
    }
  }

  if (!o.csvPath.empty()) {
    std::ofstream csv(o.csvPath);
    if (!csv) throw BenchError(o.csvPath + ": cannot open for writing");
    csv << "map,half,method,pattern,weights,n,lights,build_us,frame_us,diffuse_error,"
           "shadow_error,flicker\n";
    for (const CoreRow& r : rows) {
      csv << r.map << ',' << (r.tuning ? "tuning" : "checking") << ','
          << methodName(r.config.method) << ','
          << (r.config.method == Method::MedianCut ? "-" : patternName(r.config.pattern)) << ','
          << weightingName(r.config.weighting) << ',' << r.n << ',' << r.produced << ','
          << r.buildUs << ',' << r.frameUs << ',' << r.diffuse << ',' << r.shadow << ','
          << r.flicker << '\n';
    }
  }
}

std::vector<std::string> bundledMaps() {
  std::vector<std::string> maps;
  const fs::path dir = fs::path(LS_DATA_DIR) / "hdri";
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".exr" || e.path().extension() == ".hdr") {
      maps.push_back(e.path().string());
    }
  }
  std::sort(maps.begin(), maps.end());
  if (maps.empty()) throw BenchError(dir.string() + ": no bundled maps found; pass --maps");
  return maps;
}

}  // namespace ls::bench
