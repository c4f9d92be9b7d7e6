// The sd_notify(3) protocol through libsystemd; no-ops without it or without NOTIFY_SOCKET.
#include "ls/sysd/notifier.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#ifdef LS_HAVE_LIBSYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace ls::sysd {
namespace {

// STATUS= is one line: the protocol separates assignments by newlines.
std::string oneLine(std::string_view text) {
  std::string s(text);
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

}  // namespace

Notifier::Notifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  if (socket == nullptr || *socket == '\0') return;
  socket_ = socket;
#ifdef LS_HAVE_LIBSYSTEMD
  enabled_ = true;
  std::uint64_t usec = 0;
  // > 0: armed for this process (WATCHDOG_PID unset or ours); 0: none; < 0: a malformed
  // WATCHDOG_USEC / WATCHDOG_PID, treated as none.
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
    watchdog_ = std::chrono::microseconds(static_cast<std::int64_t>(usec));
  }
#else
  unsupported_ = true;
#endif
}

std::string Notifier::describe() const {
  if (unsupported_) {
    return "systemd: NOTIFY_SOCKET is set but this build has no libsystemd: READY=1 is never "
           "sent (use Type=simple, or rebuild with libsystemd-dev)";
  }
  if (!enabled_) return "systemd: no NOTIFY_SOCKET (not started as a notify service)";
  std::string s = "systemd: notifying " + socket_;
  if (watchdog_.count() > 0) {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%g", static_cast<double>(watchdog_.count()) * 1e-6);
    s += std::string(", watchdog ") + seconds + " s (keep-alive every half)";
  } else {
    s += ", no watchdog";
  }
  return s;
}

bool Notifier::send(const std::string& state) {
  if (!enabled_) return false;
#ifdef LS_HAVE_LIBSYSTEMD
  const int r = sd_notify(0, state.c_str());
  if (r > 0) {
    ++counters_.sent;
    return true;
  }
  ++counters_.failed;
  if (firstError_.empty()) {
    firstError_ = r < 0 ? "sd_notify to " + socket_ + ": " + std::strerror(-r)
                        : "sd_notify: NOTIFY_SOCKET vanished";
  }
#endif
  return false;
}

void Notifier::notifyReady(std::string_view status) {
  if (!enabled_) {
    ready_ = true;
    return;
  }
  std::string state;
  if (!ready_) state = "READY=1";
  if (!status.empty()) {
    if (!state.empty()) state += '\n';
    state += "STATUS=" + oneLine(status);
  }
  if (state.empty()) return;
  send(state);
  ready_ = true;  // a failed READY is counted, not retried (the manager is gone)
}

void Notifier::notifyStatus(std::string_view text) { send("STATUS=" + oneLine(text)); }

void Notifier::notifyWatchdog(Clock::time_point now) {
  if (!enabled_ || watchdog_.count() <= 0) return;
  if (watchdogSent_ && now - lastWatchdog_ < watchdog_ / 2) return;
  // The time is taken even when the send fails: a gone socket is not retried every iteration.
  lastWatchdog_ = now;
  watchdogSent_ = true;
  if (send("WATCHDOG=1")) ++counters_.watchdogs;
}

void Notifier::notifyStopping(std::string_view status) {
  std::string state = "STOPPING=1";
  if (!status.empty()) state += "\nSTATUS=" + oneLine(status);
  send(state);
}

}  // namespace ls::sysd
