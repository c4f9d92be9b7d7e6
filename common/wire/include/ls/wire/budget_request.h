#pragma once
// What a user asks of a stream (listen, record and lightstream-client's --lights, --layers,
// --level, --rate, --target-error, --weights) and the one mapping from it to the
// FrameReceiver's budget. The options are registered once too (ls::cli::addBudgetOptions).
//
// Counts arrive signed, as typed, so that a negative one is refused here with a reason instead
// of wrapping: --lights N >= 1 (omit it for all the lights), --layers K >= 0 (layers 0..K),
// --level K >= 0; at most one of the three; --rate and --target-error finite and >= 0 (0: off).
// --level takes exactly that level of a stream with levels; a stream without it is refused by
// the receiver (FrameReceiver::refusal()), never quietly given another.
#include <cstdint>
#include <optional>

#include "ls/core/result.h"
#include "ls/wire/frame_receiver.h"

namespace ls::wire {

struct BudgetRequest {
  std::optional<std::int64_t> lights;  ///< --lights N: exactly the first N lights (rescaled)
  std::optional<std::int64_t> layers;  ///< --layers K: the equal-power layers 0..K
  std::optional<std::int64_t> level;   ///< --level K: light level K
  double bytesPerSecond = 0.0;         ///< --rate B (0: off)
  double targetError = 0.0;            ///< --target-error E (0: off)
  /// --weights; unset: cells (levels), or the layers when --layers is given. --layers with
  /// cells, or --level with equal, is refused (the two contradict each other).
  std::optional<StreamWeights> weights;
};

/// Largest --layers / --level K accepted (a stream has far fewer; K + 1 must fit an int).
inline constexpr std::int64_t kMaxLayerOrLevel = 65535;

/// The budget for a request, or kInvalidArgument naming the option and the rule it breaks
/// ("--lights -5: N must be >= 1 (omit --lights for all the lights)"). adaptLevel stays true:
/// a caller with its own level controller (lightstream-client --frame-ms) turns it off.
Result<ReceiverBudget> budgetFromRequest(const BudgetRequest& request);

}  // namespace ls::wire
