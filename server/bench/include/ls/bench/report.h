#pragma once
// `bench --report DIR`: runs the bench suites, writes their rows into DIR (CSV, and the suites'
// own Markdown tables), then tools/report/make_report.py (Debian's python3-matplotlib under
// /usr/bin/python3, Agg backend) turns them into DIR/report.html and DIR/report.md with PNG plots
// beside them. One progress line per suite on stderr.
//
// Files in DIR: core.csv (every pattern's core rows, a `pattern` column added when the suite
// has none, `frame_us` from the suite's table when its CSV has none), core-<pattern>.md,
// temporal.csv (the temporal suite's table), temporal.md, wire.csv, extremes.csv,
// extremes/*.exr (the case maps), render.csv (when there is a render benchmark), report.json
// (what ran, with which presets, and how long each suite took).
#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "ls/bench/extremes.h"
#include "ls/bench/temporal.h"
#include "ls/bench/wire.h"
#include "ls/core/processing_options.h"

namespace ls::bench {

struct ReportOptions {
  std::filesystem::path dir;  ///< output folder (created)
  /// A small preset for tests and a first look: two maps, N 8 / 72 / 256, 3 repeats, a short
  /// temporal run, no render benchmark run (a --render-csv file is still used).
  bool quick = false;
  /// Google Benchmark CSV of bench/render/render_bench (--benchmark_format=csv; context lines
  /// before the header are skipped). Empty: run render_bench when it is built beside this
  /// executable (not with quick); none: the render plot is left out with a note.
  std::filesystem::path renderCsv;
  /// Patterns of the core suite, one run each (median cut does not use one).
  std::vector<Pattern> patterns{Pattern::Halton, Pattern::HaltonRelaxed, Pattern::Sobol};
  /// The report generator; empty: the source tree's tools/report/make_report.py, else
  /// <exe>/../share/lightstream/make_report.py.
  std::filesystem::path script;
  std::string python = "/usr/bin/python3";
};

/// One run of the core suite as the bench command runs it: its rows for `pattern` as CSV at
/// `csv` and its table on stdout. Empty or zero overrides keep the command's own options.
struct CoreRun {
  Pattern pattern = kDefaultPattern;
  std::filesystem::path csv;
  std::vector<std::string> maps;
  std::vector<std::size_t> counts;
  int repeats = 0;
};

struct ReportSuites {
  std::function<void(const CoreRun&)> core;  ///< required
  TemporalBenchOptions temporal;             ///< maps empty: park.exr (or --maps' first)
  WireBenchOptions wire;
  ExtremesOptions extremes;                  ///< workDir is set to DIR/extremes
  std::vector<std::string> maps;             ///< the command's --maps (empty: bundled)
  PolarSize polar = kDefaultPolar;
};

/// Runs everything and writes the report. BenchError on a folder that cannot be written, a
/// suite's error, or a report generator that fails (its last line of stderr is in the message;
/// the CSV files stay in DIR).
void runReport(const ReportOptions& options, ReportSuites suites);

/// A Markdown pipe table from text (the first one; none: empty header): header cells turned
/// into column names (lower case, runs of other characters as '_': "latency (ms)" ->
/// "latency_ms", "N" -> "n").
struct TextTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
};
std::vector<TextTable> markdownTables(const std::string& text);
/// CSV (RFC 4180 quoting where needed).
void writeCsv(const TextTable& table, const std::filesystem::path& path);
TextTable readCsv(const std::filesystem::path& path);

}  // namespace ls::bench
