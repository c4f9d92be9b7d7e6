#pragma once
// Player: publishes a take again with its original timing (`lightstream-server play`), paced by
// the one scheduler of the project (ls/core/pacer.h, StreamServer's too): each message is due
// at its log time since --start, divided by the speed. The take's StreamInfo goes out first (so
// clients start at once); pauses longer than maxGapS are shortened to it. Empty results are
// errors (kEmpty): a take without messages, a start past its end, nothing between start and end.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "ls/core/pacer.h"
#include "ls/core/result.h"
#include "ls/record/mcap.h"
#include "ls/wire/sink.h"

namespace ls::record {

struct PlayerOptions {
  double speed = 1.0;     ///< 1, 2, 0.5, ...; 0: as fast as possible ("max")
  bool loop = false;      ///< start again at the end (clients see a new segment)
  double startS = 0.0;    ///< seconds from the take's start
  double endS = 0.0;      ///< 0: to the end
  double maxGapS = 10.0;  ///< a longer pause of the take is played as this
};

/// "1", "2", "0.5" or "max" (0), in (0, 1000]; kInvalidArgument with the reason otherwise.
Result<double> parseSpeed(const std::string& text, const std::string& option = "--speed");

struct PlayReport {
  std::uint64_t published = 0, passes = 0;
  bool paced = false;                 ///< lateness measured (not "max")
  double latenessP50Us = 0.0, latenessP99Us = 0.0;
};

class Player {
 public:
  /// Opens the take and checks the options against it (start/end in range, messages there).
  static Result<std::unique_ptr<Player>> open(const std::filesystem::path& path,
                                              PlayerOptions options);
  const std::string& stream() const { return stream_; }  ///< the take's stream id
  double takeDurationS() const { return durationS_; }

  /// Plays into `out` (a Publisher), calling idle(wait) while waiting (the Publisher serves
  /// subscriptions there). kEmpty when nothing was played and `stop` was not set.
  Result<PlayReport> play(wire::MessageSink& out, const Pacer::Idle& idle,
                          const std::atomic<bool>& stop);

 private:
  Player() = default;
  std::filesystem::path path_;
  PlayerOptions options_;
  std::unique_ptr<McapReader> reader_;
  std::string stream_ = "default", infoTopic_, infoPayload_;
  std::uint64_t firstLog_ = 0, lastLog_ = 0;
  double durationS_ = 0.0;
};

}  // namespace ls::record
