#include "ls/wire/budget_request.h"

#include <cmath>
#include <cstdio>
#include <string>

namespace ls::wire {

namespace {

Error refused(std::string message) {
  return makeError(ErrorCode::kInvalidArgument, std::move(message));
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

Result<ReceiverBudget> budgetFromRequest(const BudgetRequest& r) {
  if (r.lights && *r.lights < 1)
    return refused("--lights " + std::to_string(*r.lights) +
                   ": N must be >= 1 (omit --lights for all the lights)");
  if (r.layers && (*r.layers < 0 || *r.layers > kMaxLayerOrLevel))
    return refused("--layers " + std::to_string(*r.layers) + ": K must be in 0.." +
                   std::to_string(kMaxLayerOrLevel) +
                   " (layers 0..K; omit --layers for every layer)");
  if (r.level && (*r.level < 0 || *r.level > kMaxLayerOrLevel))
    return refused("--level " + std::to_string(*r.level) + ": K must be in 0.." +
                   std::to_string(kMaxLayerOrLevel) + " (a level the stream has)");
  const int given = (r.lights ? 1 : 0) + (r.layers ? 1 : 0) + (r.level ? 1 : 0);
  if (given > 1) return refused("give one of --lights, --layers and --level, not " +
                                std::to_string(given));
  if (!std::isfinite(r.bytesPerSecond) || r.bytesPerSecond < 0.0)
    return refused("--rate " + number(r.bytesPerSecond) +
                   ": bytes/s must be a finite number >= 0 (0: no byte-rate budget)");
  if (!std::isfinite(r.targetError) || r.targetError < 0.0)
    return refused("--target-error " + number(r.targetError) +
                   ": must be a finite number >= 0 (0: no target)");
  if (r.layers && r.weights == StreamWeights::Cells)
    return refused("--layers takes the equal-power layers: not with --weights cells "
                   "(use --level or --lights for the cell-weighted levels)");
  if (r.level && r.weights == StreamWeights::Equal)
    return refused("--level takes a cell-weighted level: not with --weights equal "
                   "(use --layers for the equal-power layers)");

  ReceiverBudget b;
  if (r.lights) b.lights = static_cast<std::size_t>(*r.lights);
  if (r.layers) b.layers = static_cast<int>(*r.layers) + 1;
  if (r.level) b.level = static_cast<int>(*r.level);
  b.bytesPerSecond = r.bytesPerSecond;
  b.targetError = r.targetError;
  b.weights = r.layers ? StreamWeights::Equal
                       : (r.level ? StreamWeights::Cells : r.weights.value_or(StreamWeights::Cells));
  return b;
}

}  // namespace ls::wire
