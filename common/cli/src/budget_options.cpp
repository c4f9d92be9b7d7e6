#include "ls/cli/budget_options.h"

#include <string>

namespace ls::cli {

void addBudgetOptions(CLI::App& app, wire::BudgetRequest& r) {
  app.add_option("--lights,-n", r.lights,
                 "Keep exactly the first N lights, N >= 1 (omit for all): on layers the fewest "
                 "layers that cover N, rescaled by N_total / N; on levels the largest level of "
                 "at most N lights")
      ->type_name("N");
  app.add_option("--layers", r.layers,
                 "Take the equal-power layers 0..K, K >= 0 (default: all; implies --weights "
                 "equal)")
      ->type_name("K");
  app.add_option("--level", r.level,
                 "Take light level K of a stream with levels, 0 <= K < its levels (implies "
                 "--weights cells); a K the stream does not have is refused (exit 1, naming the "
                 "levels it has), never replaced by another")
      ->type_name("K");
  app.add_option("--rate", r.bytesPerSecond,
                 "Byte-rate budget B, bytes/s (0: off): the largest level (the most layers) "
                 "whose bytes/s fit B, first from the server's estimate, then moved at run time "
                 "by the measured rate")
      ->type_name("BYTES/S");
  app.add_option("--target-error", r.targetError,
                 "Take the smallest level (the fewest layers) whose estimated diffuse error is "
                 "at most E (the server's estimate; 0: off)")
      ->type_name("E");
  app.add_option_function<std::string>(
         "--weights",
         [&r](const std::string& w) {
           r.weights = w == "equal" ? wire::StreamWeights::Equal : wire::StreamWeights::Cells;
         },
         "cells (default): one complete cell-weighted level, the largest the budget allows "
         "(the equal layers, said once, when the stream has no levels); equal: a prefix of "
         "the progressive equal-power layers")
      ->check(CLI::IsMember({"equal", "cells"}))
      ->type_name("equal|cells");
  // One of the three counts (budgetFromRequest says so too, with the values)
  CLI::Option* lights = app.get_option("--lights");
  CLI::Option* layers = app.get_option("--layers");
  CLI::Option* level = app.get_option("--level");
  lights->excludes(layers)->excludes(level);
  layers->excludes(level);
}

}  // namespace ls::cli
