#pragma once
// Helpers shared by the ls_net tests: sequence-stamped payloads and bounded waits.
#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "ls/net/context.h"
#include "ls/net/publisher.h"

namespace ls::net::test {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

/// A payload of `size` bytes (at least 8) whose first 8 bytes are `seq` and the rest a
/// pattern derived from seq, so corruption anywhere is detected.
inline std::vector<std::uint8_t> makePayload(std::uint64_t seq, std::size_t size) {
  std::vector<std::uint8_t> p(std::max<std::size_t>(size, 8));
  std::memcpy(p.data(), &seq, 8);
  for (std::size_t i = 8; i < p.size(); ++i)
    p[i] = static_cast<std::uint8_t>((seq * 131 + i * 7) & 0xFF);
  return p;
}

inline std::uint64_t payloadSeq(const std::vector<std::uint8_t>& p) {
  std::uint64_t seq = 0;
  if (p.size() >= 8) std::memcpy(&seq, p.data(), 8);
  return seq;
}

inline bool payloadIntact(const std::vector<std::uint8_t>& p, std::size_t size) {
  return p.size() == std::max<std::size_t>(size, 8) && p == makePayload(payloadSeq(p), size);
}

/// The Context of this test executable's sockets (inproc:// endpoints need one shared context).
/// Never destroyed, so a test that fails with sockets still open cannot hang the exit.
inline Context& testContext() {
  static auto* context = new Context();
  return *context;
}

/// The object of a successful Result, or null after recording the error as a test failure.
template <class T>
std::unique_ptr<T> take(Result<std::unique_ptr<T>> r) {
  if (!r.ok()) {
    ADD_FAILURE() << r.error();
    return nullptr;
  }
  return std::move(r.value());
}

/// Pumps the publisher until `done()` or the timeout; true if done.
inline bool pumpUntil(Publisher& pub, const std::function<bool()>& done,
                      milliseconds timeout = milliseconds(3000)) {
  const auto deadline = Clock::now() + timeout;
  while (!done()) {
    if (Clock::now() > deadline) return false;
    pub.pump(milliseconds(5));
  }
  return true;
}

}  // namespace ls::net::test
