#pragma once
// ls_bench_suite's entry point: `lightstream-server bench` fills a BenchOptions and calls
// runBench. The suites (core.h, temporal.h, wire.h, extremes.h) and the report (report.h) are
// a product feature and live here, over ls_core, ls_io, ls_capture and ls_wire (never GL).
#include "ls/bench/core.h"
#include "ls/bench/error.h"
#include "ls/bench/report.h"
#include "ls/bench/temporal.h"
#include "ls/core/names.h"

namespace ls::bench {

/// Which suites a plain run (no report) runs.
enum class Suite {
  Core,      ///< methods x N on each map (core.h)
  Temporal,  ///< the filters on animated sequences (temporal.h)
  All,       ///< both, core first
};
/// core, temporal, all (names.h).
NameTable<Suite> suiteNames();

struct BenchOptions {
  Suite suite = Suite::Core;
  CoreBenchOptions core;          ///< its polar and cells are the temporal suite's too
  TemporalBenchOptions temporal;  ///< maps empty: --maps, else the bundled park.exr
  ReportOptions report;           ///< dir set: every suite, and the report (report.h)
};

/// Runs what the options ask: with report.dir the report (every suite), else `suite`.
/// BenchError on any failure (one line).
void runBench(BenchOptions options);

}  // namespace ls::bench
