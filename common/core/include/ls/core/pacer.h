#pragma once
// Pacer: the one time-keeper of everything that sends at a schedule (StreamServer's frame rate,
// the player's take times). A schedule is a media time per item (frame k: k / fps; a message of
// a take: its log time since the start), mapped to the steady clock as origin + media / speed.
//
// wait(media) blocks until that item is due, calling the idle callback (a Publisher serves
// subscriptions there) in steps of at most options.maxStep; below options.fineWait it sleeps to
// the exact due time. When the caller is far behind (more than options.resyncAfter late, when
// set), the schedule is moved so that the item is due now: no burst to catch up (a file source
// after a stall); unset, a late item goes out at once and the schedule keeps its origin (a take
// whose frames come as bursts of messages with one time).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>

namespace ls {

struct PacerOptions {
  /// Media seconds per wall second (2: twice as fast); <= 0: no pacing (everything is due now).
  double speed = 1.0;
  /// Move the schedule when an item is later than this (unset: never).
  std::optional<std::chrono::nanoseconds> resyncAfter;
  /// The idle callback gets at most this much at a time (a stop flag is checked between).
  std::chrono::milliseconds maxStep{5};
  /// Closer than this to the due time: sleep to it exactly instead of calling idle.
  std::chrono::milliseconds fineWait{0};
};

class Pacer {
 public:
  using Clock = std::chrono::steady_clock;
  using Idle = std::function<void(std::chrono::milliseconds)>;

  explicit Pacer(PacerOptions options = {});
  /// Media time 0 is due at `origin` (default: now).
  void start(Clock::time_point origin = Clock::now());
  /// When the item at `media` is due, after moving the schedule if it is more than
  /// resyncAfter late at `now`.
  Clock::time_point due(std::chrono::nanoseconds media, Clock::time_point now = Clock::now());
  /// Waits until `media` is due (or `stop`): false when stopped. lateness() is then how late
  /// the wait returned against the due time.
  bool wait(std::chrono::nanoseconds media, const std::atomic<bool>& stop, const Idle& idle = {});
  /// How late the last wait() returned (0 when it returned early on stop).
  std::chrono::nanoseconds lateness() const { return lateness_; }
  bool paced() const { return options_.speed > 0.0; }
  const PacerOptions& options() const { return options_; }

 private:
  PacerOptions options_;
  Clock::time_point origin_;
  std::chrono::nanoseconds lateness_{0};
};

}  // namespace ls
