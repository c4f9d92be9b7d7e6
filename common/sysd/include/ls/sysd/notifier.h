#pragma once
// Notifier: tells the service manager (systemd, Type=notify units in deploy/systemd) what a
// long-running command is doing: READY=1 once it serves, STATUS= lines for `systemctl status`,
// WATCHDOG=1 keep-alives from its loop and STOPPING=1 when it shuts down.
//
// Every call is a no-op when the process was not started by a notify-aware manager (the
// environment has no NOTIFY_SOCKET), or when the build had no libsystemd. The watchdog is armed
// only when the manager asked for it (WatchdogSec= sets WATCHDOG_USEC, and WATCHDOG_PID if set
// names this process); notifyWatchdog() may be called every loop iteration: it sends at most
// once per half of WATCHDOG_USEC, as sd_watchdog_enabled(3) recommends.
//
// Use from one thread (the loop that the watchdog guards). Construct once per process run:
//   ls::sysd::Notifier sd;                 // reads the environment
//   ...bind / open...
//   sd.notifyReady("serving tcp://...");   // READY=1 + STATUS=
//   while (running) { ...; sd.notifyWatchdog(); }
//   sd.notifyStopping();
#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

namespace ls::sysd {

/// What was sent (for logs and tests).
struct NotifierCounters {
  std::uint64_t sent = 0;       ///< datagrams the manager accepted
  std::uint64_t watchdogs = 0;  ///< of which WATCHDOG=1
  std::uint64_t failed = 0;     ///< sd_notify errors (socket gone): logged once, never fatal
};

class Notifier {
 public:
  using Clock = std::chrono::steady_clock;

  /// Reads NOTIFY_SOCKET and the watchdog settings of the environment (left in place, so a
  /// child started with the same environment would notify too; the commands start none).
  Notifier();

  /// True when a manager listens (NOTIFY_SOCKET set and libsystemd built in).
  bool enabled() const { return enabled_; }
  /// True when NOTIFY_SOCKET is set but the build has no libsystemd: a Type=notify unit would
  /// wait for READY=1 in vain (the caller should log describe() as a warning).
  bool unsupported() const { return unsupported_; }
  /// One line for the start-up log: "systemd: notifying /run/systemd/notify, watchdog 10 s",
  /// "systemd: no NOTIFY_SOCKET (not a notify service)", or the unsupported warning.
  std::string describe() const;
  /// The first sd_notify error ("" when none).
  const std::string& firstError() const { return firstError_; }
  /// The manager's watchdog timeout (WATCHDOG_USEC); zero when no watchdog is armed.
  std::chrono::microseconds watchdogTimeout() const { return watchdog_; }

  /// READY=1, with STATUS=`status` when it is not empty. Later calls send only the status.
  /// Afterwards ready() is true (also when no manager listens, so a loop asks only once).
  void notifyReady(std::string_view status = {});
  bool ready() const { return ready_; }
  /// STATUS=`text` (one line; newlines are replaced by spaces).
  void notifyStatus(std::string_view text);
  /// WATCHDOG=1, at most once per watchdogTimeout()/2; a no-op when no watchdog is armed.
  void notifyWatchdog() { notifyWatchdog(Clock::now()); }
  /// The same at a given time (tests step the clock).
  void notifyWatchdog(Clock::time_point now);
  /// STOPPING=1, with STATUS=`status` when it is not empty.
  void notifyStopping(std::string_view status = {});

  const NotifierCounters& counters() const { return counters_; }

 private:
  bool send(const std::string& state);

  bool enabled_ = false;
  bool unsupported_ = false;
  std::string socket_;
  std::string firstError_;
  bool ready_ = false;
  std::chrono::microseconds watchdog_{0};
  Clock::time_point lastWatchdog_{};
  bool watchdogSent_ = false;
  NotifierCounters counters_;
};

}  // namespace ls::sysd
