#pragma once
// Private: what a Context holds (the libzmq context and its ZAP handler).
#include <memory>
#include <mutex>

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

}  // namespace ls::net::detail
