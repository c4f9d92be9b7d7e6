#pragma once
// Private: what a Context holds (the libzmq context and its ZAP handler).
#include <memory>
#include <cerrno>
#include <mutex>
#include <string>

#include <zmq.hpp>

#include "ls/core/result.h"
#include "ls/net/context.h"

namespace ls::net::detail {

class ZapHandler;

struct ContextImpl {
  explicit ContextImpl(int ioThreads) : zmq(ioThreads) {}
  ~ContextImpl();

  /// The context's ZAP handler, started on first use (the first CURVE server socket).
  Result<std::shared_ptr<ZapHandler>> zapHandler();

  zmq::context_t zmq;  // declared first: terminated last, after the ZAP handler's socket
  std::mutex zapMutex;
  std::shared_ptr<ZapHandler> zap;
};

/// libzmq's message for a failed bind or connect, with what it means for the user.
inline std::string bindHint(const zmq::error_t& e) {
  std::string what = e.what();
  switch (e.num()) {
    case ENODEV: return what + " (the host is not an address or interface of this machine)";
    case EADDRINUSE: return what + " (another program is bound to this port)";
    case EACCES: return what + " (ports below 1024 need privileges)";
    default: return what;
  }
}

}  // namespace ls::net::detail
