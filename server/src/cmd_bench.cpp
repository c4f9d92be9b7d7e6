// lightstream-server bench: error next to time, for every method and light count, on real maps.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "bench_report.h"
#include "bench_temporal.h"
#include "cli_common.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/core/median_cut.h"
#include "ls/core/reference.h"
#include "ls/io/image_io.h"

namespace ls::cli {
namespace {

namespace fs = std::filesystem;

struct BenchOptions {
  std::vector<std::string> maps;
  std::vector<std::size_t> counts{4, 8, 16, 32, 64, 72, 128, 216, 256, 1024};
  std::vector<std::string> methods{"havran", "standard", "median-cut"};
  std::string pattern = "halton-relaxed";
  std::string polar = "360x90";
  int repeats = 15;
  std::string csvPath;
  std::string suite = "core";
  TemporalBenchOptions temporal;
  ReportOptions report;  // --report DIR (bench_report.h)
};

struct Row {
  std::string map, method;
  std::size_t n = 0, produced = 0;
  double buildUs = 0, sampleUs = 0, frameUs = 0, diffuse = 0, shadow = 0;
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
  if (maps.empty()) throw UserError(dir.string() + ": no bundled maps found; pass --maps");
  return maps;
}

void runCoreBench(BenchOptions& o) {
  const Size2 polar = parseSize(o.polar);
  const Pattern pattern = patternFromName(o.pattern);
  std::vector<Method> methods;
  for (const std::string& m : o.methods) {
    methods.push_back(methodFromName(m));
  }
  if (o.maps.empty()) o.maps = bundledMaps();

  std::vector<Row> rows;
  const ShadowScene scene;
  const std::vector<glm::dvec3> normals = referenceNormals();
  for (const std::string& path : o.maps) {
    Result<LoadedMap> loaded = loadEnvironmentMap(path, polar.width, polar.height);
    if (!loaded) throw UserError(loaded.error());
    const PolarMap& map = loaded->map;
    const std::string name = fs::path(path).stem().string();
    spdlog::info("bench: {} (references)", name);
    const IrradianceReference ref(map);
    const std::vector<glm::dvec3> shadowRef = shadowReference(map, scene);
    const glm::dvec3 total = totalPower(map);

    for (Method method : methods) {
      spdlog::info("bench: {} {}", name, methodName(method));
      // The CDF (or summed-area table) is built once per frame, whatever N.
      double buildUs = 0.0;
      switch (method) {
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
      const HavranWarp havran(map);
      const StandardWarp standard(map);
      const MedianCut medianCut(map);
      for (std::size_t n : o.counts) {
        // The pattern of exactly n points (a relaxed pattern depends on its count).
        const std::vector<glm::dvec2> pts = generatePattern(pattern, n);
        LightSet timed;
        auto run = [&] {
          switch (method) {
            case Method::Havran: sampleLights(havran, pts, total, timed); break;
            case Method::Standard: sampleLights(standard, pts, total, timed); break;
            case Method::MedianCut: timed = medianCut.cut(n); break;
          }
        };
        // The lights whose error is reported come from the per-frame path that sample and
        // serve run (FrameProcessor, no temporal filter): one code path for all commands.
        FrameProcessorOptions po;
        po.sample = {n, method, pattern};
        po.filter.kind = FilterKind::None;
        FrameProcessor processor(po);
        Row row;
        row.map = name;
        row.method = std::string(methodName(method));
        row.n = n;
        row.buildUs = buildUs;
        row.sampleUs = medianMicros(o.repeats, run);
        row.frameUs = medianMicros(o.repeats, [&] { processor.process(map, 0); });
        const LightSet& lights = processor.last().lights;
        row.produced = lights.size();
        row.diffuse = diffuseError(lights, ref, normals);
        row.shadow = relativeRmse(shadowEstimate(lights, scene), shadowRef);
        rows.push_back(row);
      }
    }
  }

  std::printf("| map | method | N | CDF build (us) | sampling (us) | samples/ms | whole frame (us) "
              "| diffuse err | shadow err |\n|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    const double perMs = r.sampleUs > 0 ? 1e3 * static_cast<double>(r.n) / r.sampleUs : 0.0;
    std::printf("| %s | %s | %zu%s | %.1f | %.1f | %.0f | %.1f | %.4f | %.4f |\n", r.map.c_str(),
                r.method.c_str(), r.n, r.produced == r.n ? "" : "*", r.buildUs, r.sampleUs, perMs,
                r.frameUs, r.diffuse, r.shadow);
  }
  // The same trade in one line per method: median over maps at each N.
  std::printf("\nMedian over maps (diffuse / shadow error, samples/ms):\n\n| method |");
  for (std::size_t n : o.counts) std::printf(" N=%zu |", n);
  std::printf("\n|---|");
  for (std::size_t k = 0; k < o.counts.size(); ++k) std::printf("---|");
  std::printf("\n");
  for (Method method : methods) {
    std::printf("| %s |", std::string(methodName(method)).c_str());
    for (std::size_t n : o.counts) {
      std::vector<double> d, s, rate;
      for (const Row& r : rows) {
        if (r.method != methodName(method) || r.n != n) continue;
        d.push_back(r.diffuse);
        s.push_back(r.shadow);
        rate.push_back(r.sampleUs > 0 ? 1e3 * static_cast<double>(n) / r.sampleUs : 0.0);
      }
      std::printf(" %.4f / %.4f, %.0f |", median(d), median(s), median(rate));
    }
    std::printf("\n");
  }
  if (std::any_of(rows.begin(), rows.end(), [](const Row& r) { return r.produced != r.n; })) {
    std::printf("\n* fewer lights than asked (median cut stops at single cells or zero power)\n");
  }

  if (!o.csvPath.empty()) {
    std::ofstream csv(o.csvPath);
    if (!csv) throw UserError(o.csvPath + ": cannot open for writing");
    csv << "map,method,n,lights,build_us,sample_us,diffuse_error,shadow_error\n";
    for (const Row& r : rows) {
      csv << r.map << ',' << r.method << ',' << r.n << ',' << r.produced << ',' << r.buildUs << ','
          << r.sampleUs << ',' << r.diffuse << ',' << r.shadow << '\n';
    }
  }
}

void runBench(BenchOptions& o) {
  if (!o.report.dir.empty()) {
    ReportSuites suites;
    suites.core = [&o](const CoreRun& r) {
      BenchOptions c = o;
      c.pattern = r.pattern;
      c.csvPath = r.csv.string();
      if (!r.maps.empty()) c.maps = r.maps;
      if (!r.counts.empty()) c.counts = r.counts;
      if (r.repeats > 0) c.repeats = r.repeats;
      runCoreBench(c);
    };
    suites.temporal = o.temporal;
    suites.maps = o.maps;
    suites.polar = o.polar;
    runReport(o.report, std::move(suites));
    return;
  }
  if (o.report.quick) throw UserError("--quick is a preset of --report DIR");
  if (o.suite != "core" && o.suite != "temporal" && o.suite != "all") {
    throw UserError("unknown --suite '" + o.suite + "' (core, temporal, all)");
  }
  if (o.suite != "temporal") runCoreBench(o);
  if (o.suite != "core") {
    if (o.suite == "all") std::printf("\n");
    o.temporal.polar = o.polar;
    if (o.temporal.maps.empty()) {
      o.temporal.maps = o.maps.empty() ? std::vector<std::string>{std::string(LS_DATA_DIR) +
                                                                  "/hdri/park.exr"}
                                       : o.maps;
    }
    runTemporalBench(o.temporal);
  }
}

}  // namespace

void addBenchCommand(CLI::App& app) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "bench", "Time and error of every method at every light count on environment maps");
  cmd->add_option("--maps", o->maps, "Maps to measure (default: the bundled data/hdri maps)");
  cmd->add_option("--lights", o->counts, "Light counts N")->capture_default_str();
  cmd->add_option("--methods", o->methods, "Methods to compare")->capture_default_str();
  cmd->add_option("--pattern", o->pattern, "Sample pattern of the inverse transforms")
      ->capture_default_str();
  cmd->add_option("--polar", o->polar, "PolarMap size WxH")->capture_default_str();
  cmd->add_option("--repeats", o->repeats, "Timed runs per measurement (median reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--csv", o->csvPath, "Also write the rows as CSV");
  cmd->add_option("--suite", o->suite,
                  "core: methods x N on each map; temporal: flicker, error and latency of the "
                  "filters on animated sequences; all: both")
      ->capture_default_str();
  cmd->add_option("--frames", o->temporal.frames, "Temporal: frames per sequence")
      ->capture_default_str()
      ->check(CLI::Range(3, 100000));
  cmd->add_option("--sequences", o->temporal.sequences,
                  "Temporal: rotate, flicker, noise, blink, seam-sun, occluder")
      ->capture_default_str();
  cmd->add_option("--temporal-lights", o->temporal.counts, "Temporal: light counts N")
      ->capture_default_str();
  cmd->add_option("--cluster", o->temporal.clusterBudget,
                  "Temporal: also cluster the largest N to this budget Q (0: off)")
      ->capture_default_str();
  cmd->add_option("--report", o->report.dir,
                  "Run every suite (core per pattern, temporal, wire, extremes, render) and write "
                  "CSV, PNG plots, DIR/report.html and DIR/report.md into DIR");
  cmd->add_flag("--quick", o->report.quick,
                "Report: a small preset (2 maps, N 8/72/256, 3 repeats, short temporal run)");
  cmd->add_option("--render-csv", o->report.renderCsv,
                  "Report: render_bench's --benchmark_format=csv output (default: run "
                  "render_bench when it is built beside this executable)");
  cmd->callback([o] { runBench(*o); });
}

}  // namespace ls::cli
