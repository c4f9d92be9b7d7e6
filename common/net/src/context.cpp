#include "ls/net/context.h"

#include "context_impl.h"
#include "ls/net/internal/zmq_context.h"
#include "zap.h"

namespace ls::net {

Context::Context(int ioThreads) : impl_(std::make_unique<detail::ContextImpl>(ioThreads)) {}
Context::~Context() = default;

namespace detail {

ContextImpl::~ContextImpl() {
  // The ZAP handler's socket first; then zmq's destructor terminates the context, which
  // waits for the sockets of objects made from it (they must be gone: see context.h).
  std::lock_guard lock(zapMutex);
  zap.reset();
}

Result<std::shared_ptr<ZapHandler>> ContextImpl::zapHandler() {
  std::lock_guard lock(zapMutex);
  if (zap) return zap;
  Result<std::shared_ptr<ZapHandler>> started = ZapHandler::start(zmq);
  if (!started) return Error{started.error()};
  zap = started.value();
  return zap;
}

}  // namespace detail

namespace internal {
zmq::context_t& zmqContext(Context& context) { return context.impl().zmq; }
}  // namespace internal

}  // namespace ls::net
