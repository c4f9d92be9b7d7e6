#include "ls/bench/bench.h"

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace ls::bench {

NameTable<Suite> suiteNames() {
  static constexpr NamedValue<Suite> kNames[] = {
      {"core", Suite::Core}, {"temporal", Suite::Temporal}, {"all", Suite::All}};
  return kNames;
}

void runBench(BenchOptions o) {
  if (!o.report.dir.empty()) {
    ReportSuites suites;
    suites.core = [&o](const CoreRun& r) {
      CoreBenchOptions c = o.core;
      c.patterns = {r.pattern};
      c.csvPath = r.csv.string();
      if (!r.maps.empty()) c.maps = r.maps;
      if (!r.counts.empty()) c.counts = r.counts;
      if (r.repeats > 0) c.repeats = r.repeats;
      runCoreBench(std::move(c));
    };
    suites.temporal = o.temporal;
    suites.maps = o.core.maps;
    suites.polar = o.core.polar;
    runReport(o.report, std::move(suites));
    return;
  }
  if (o.report.quick) throw BenchError("--quick is a preset of --report DIR");
  o.temporal.cells = o.core.cells;
  if (o.suite != Suite::Temporal) runCoreBench(o.core);
  if (o.suite != Suite::Core) {
    if (o.suite == Suite::All) std::printf("\n");
    o.temporal.polar = o.core.polar;
    if (o.temporal.maps.empty()) {
      o.temporal.maps = o.core.maps.empty()
                            ? std::vector<std::string>{std::string(LS_DATA_DIR) + "/hdri/park.exr"}
                            : o.core.maps;
    }
    runTemporalBench(o.temporal);
  }
}

}  // namespace ls::bench
