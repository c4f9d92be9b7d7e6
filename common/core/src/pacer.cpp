#include "ls/core/pacer.h"

#include <algorithm>
#include <thread>

namespace ls {

Pacer::Pacer(PacerOptions options) : options_(options), origin_(Clock::now()) {}

void Pacer::start(Clock::time_point origin) {
  origin_ = origin;
  lateness_ = std::chrono::nanoseconds(0);
}

Pacer::Clock::time_point Pacer::due(std::chrono::nanoseconds media, Clock::time_point now) {
  if (!paced()) return now;
  const auto offset = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::nano>(static_cast<double>(media.count()) / options_.speed));
  const Clock::time_point at = origin_ + offset;
  if (options_.resyncAfter && now > at && now - at > *options_.resyncAfter) {
    origin_ += now - at;  // far behind: this item is due now, the next ones after it
    return now;
  }
  return at;
}

bool Pacer::wait(std::chrono::nanoseconds media, const std::atomic<bool>& stop, const Idle& idle) {
  const Clock::time_point at = due(media);
  for (Clock::time_point now = Clock::now(); now < at; now = Clock::now()) {
    if (stop.load()) {
      lateness_ = std::chrono::nanoseconds(0);
      return false;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(at - now);
    if (left < options_.fineWait || left.count() == 0) {
      std::this_thread::sleep_until(at);
      break;
    }
    const auto step = std::min(left - options_.fineWait / 2, options_.maxStep);
    if (idle) {
      idle(step);
    } else {
      std::this_thread::sleep_for(step);
    }
  }
  lateness_ = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - at);
  return !stop.load();
}

}  // namespace ls
