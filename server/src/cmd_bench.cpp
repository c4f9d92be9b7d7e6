// lightstream-server bench: error next to time, for every method and light count, on real maps.
// Option wiring only: the suites and the report are ls_bench_suite (server/bench).
#include <memory>
#include <string>

#include "cli_common.h"
#include "ls/bench/bench.h"
#include "processing_cli.h"

namespace ls::cli {

void addBenchCommand(CLI::App& app) {
  auto o = std::make_shared<bench::BenchOptions>();
  bench::CoreBenchOptions& c = o->core;
  bench::TemporalBenchOptions& t = o->temporal;
  CLI::App* cmd = app.add_subcommand(
      "bench", "Time and error of every method at every light count on environment maps");
  cmd->add_option("--maps", c.maps, "Maps to measure (default: the bundled data/hdri maps)");
  cmd->add_option("--lights", c.counts, "Light counts N (each >= 1)")
      ->capture_default_str()
      ->check(integerIn(1, kMaxLights));
  addEnumListOption(*cmd, "--methods", c.methods, methodNames(), "Methods to compare");
  addEnumListOption(*cmd, "--patterns,--pattern", c.patterns, patternNames(),
                    "Sample patterns of the inverse transforms");
  addEnumListOption(*cmd, "--weights", c.weights, weightingNames(), "Weightings");
  addEnumOption(*cmd, "--cell-direction", c.cells.direction, cellDirectionNames(),
                "Cell weights: centroid (power-weighted mean direction) or sampled");
  cmd->add_option("--cell-subdivision", c.cells.subdivision,
                  "Cell weights: each map cell split into s x s sub-cells (1: whole cells)")
      ->capture_default_str()
      ->check(integerIn(1, 8));
  cmd->add_option("--procedural", c.procedural,
                  "With the bundled maps: add the procedural ones (procedural_maps.h)")
      ->capture_default_str();
  cmd->add_option("--flicker-frames", c.flickerFrames,
                  "Frames of the 0.5 degree/frame rotation for the flicker column (0: off)")
      ->capture_default_str()
      ->check(integerIn(0, kMaxCount));
  cmd->add_option("--target-errors", c.targetErrors,
                  "Diffuse errors for the --target-error light-count table (0: off)")
      ->capture_default_str();
  addPolarOption(*cmd, c.polar);
  cmd->add_option_function<std::string>(
         "--reference-polar",
         [&c](const std::string& text) {
           if (text == "same") {
             c.referencePolar.reset();
             return;
           }
           Result<PolarSize> s = parsePolarSize(text);
           if (!s) throw CLI::ValidationError("--reference-polar", s.error());
           c.referencePolar = s.value();
         },
         "Map size WxH of the exact references (finer than --polar: a source smaller than a "
         "cell is measured where it is); same: --polar")
      ->default_str(polarSizeName(*c.referencePolar));
  cmd->add_flag("--no-mean-directions", [&c](std::int64_t) { c.meanDirections = false; },
                "Drop the maps' per-cell mean directions (cells uniform, as before they were "
                "carried)");
  cmd->add_option("--cell-exponent", c.cellExponent,
                  "Cells: the levels' positions sampled from luminance^E (1: the radiance itself)")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 1.0));
  cmd->add_option("--only", c.only, "Measure only the maps of these names (bundled or procedural)");
  cmd->add_option("--repeats", c.repeats, "Timed runs per measurement (median reported)")
      ->capture_default_str()
      ->check(integerIn(1, 10000));
  cmd->add_option("--csv", c.csvPath, "Also write the rows as CSV");
  addEnumOption(*cmd, "--suite", o->suite, bench::suiteNames(),
                "core: methods x N on each map; temporal: flicker, error and latency of the "
                "filters on animated sequences; all: both");
  cmd->add_option("--frames", t.frames, "Temporal: frames per sequence")
      ->capture_default_str()
      ->check(integerIn(3, 100000));
  addEnumListOption(*cmd, "--sequences", t.sequences, animationNames(),
                    "Temporal: animated sequences (static refused)");
  cmd->add_option("--temporal-lights", t.counts, "Temporal: light counts N (each >= 1)")
      ->capture_default_str()
      ->check(integerIn(1, kMaxLights));
  addEnumListOption(*cmd, "--temporal-methods", t.methods, methodNames(),
                    "Temporal: inverse transforms (median-cut refused)")
      ->default_str("havran,standard");
  addEnumListOption(*cmd, "--temporal-weights", t.weights, weightingNames(),
                    "Temporal: weightings");
  cmd->add_option("--cluster-budget", t.clusterBudget,
                  "Temporal: also cluster the largest N to this budget Q (0: off)")
      ->capture_default_str()
      ->check(integerIn(0, kMaxCount));
  cmd->add_option("--report", o->report.dir,
                  "Run every suite (core per pattern, temporal, wire, extremes, render) and write "
                  "CSV, PNG plots, DIR/report.html and DIR/report.md into DIR");
  cmd->add_flag("--quick", o->report.quick,
                "Report: a small preset (2 maps, N 8/72/256, 3 repeats, short temporal run)");
  cmd->add_option("--render-csv", o->report.renderCsv,
                  "Report: render_bench's --benchmark_format=csv output (default: run "
                  "render_bench when it is built beside this executable)");
  cmd->callback([o] { asUserError<bench::BenchError>([&] { bench::runBench(*o); }); });
}

}  // namespace ls::cli
