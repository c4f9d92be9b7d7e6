#pragma once
// Private: the process's ZAP handler (RFC 27) shared by every CURVE server socket.
#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "ls/core/result.h"
#include "ls/net/curve.h"

namespace ls::net::detail {

using RawKey = std::array<std::uint8_t, 32>;

/// One server socket's allowlist and counters; the domain names it in ZAP requests.
struct ZapDomain {
  std::string name;
  std::vector<RawKey> allowed;
  std::atomic<std::uint64_t> admitted{0};
  std::atomic<std::uint64_t> refused{0};
};

class ZapHandler {
 public:
  /// A running handler bound to inproc://zeromq.zap.01 of `context` (one per context: its
  /// ContextImpl starts it on first use and owns it).
  static Result<std::shared_ptr<ZapHandler>> start(zmq::context_t& context);
  ~ZapHandler();

  /// A new domain admitting `allowedZ85`; error on an invalid key.
  Result<std::shared_ptr<ZapDomain>> addDomain(const std::vector<std::string>& allowedZ85);
  void removeDomain(const std::string& name);

 private:
  ZapHandler() = default;
  void run();
  void answer(std::vector<zmq::message_t>& request);

  zmq::socket_t socket_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<ZapDomain>> domains_;
  std::uint64_t nextDomain_ = 0;
};

/// A CURVE server socket's setup: options set, domain registered; keeps the handler alive.
struct CurveServerBinding {
  std::shared_ptr<ZapHandler> handler;
  std::shared_ptr<ZapDomain> domain;
  ~CurveServerBinding() {
    if (handler && domain) handler->removeDomain(domain->name);
  }
};

struct ContextImpl;
/// Sets CURVE server options on `socket` (made from `context`) and registers its allowlist
/// with that context's ZAP handler (before bind).
Result<std::unique_ptr<CurveServerBinding>> configureCurveServer(ContextImpl& context,
                                                                 zmq::socket_t& socket,
                                                                 const CurveServerOptions& o);
/// Sets CURVE client options on `socket` (before connect).
Status configureCurveClient(zmq::socket_t& socket, const CurveClientOptions& o);

}  // namespace ls::net::detail
