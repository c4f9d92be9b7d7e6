#pragma once
// ls::net::Context: one ZeroMQ context, passed explicitly to every Publisher, Subscriber, Relay
// and StreamClient (there is no process-global context).
//
// - It owns the libzmq context (its I/O threads and its inproc:// namespace: an inproc endpoint
//   only connects sockets made from the same Context) and the ZAP handler that enforces the
//   CURVE allowlists of its server sockets (started with the first CURVE server socket).
// - It must outlive every object made from it: destroy (or stop) those first. Its destructor
//   stops the ZAP handler and then terminates the libzmq context, which waits until every
//   socket of the context is closed — an object left alive past its Context blocks there.
// - Thread-safe to share: objects made from one Context may live on different threads.
//
// <zmq.hpp> stays out of the public headers; ls_net's own sources (and tests that need a raw
// socket, through ls/net/internal/zmq_context.h) reach the libzmq context through impl().
#include <memory>

namespace ls::net {

namespace detail {
struct ContextImpl;
}

class Context {
 public:
  /// A new context with `ioThreads` I/O threads (one is plenty below a few Gbit/s).
  explicit Context(int ioThreads = 1);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  detail::ContextImpl& impl() { return *impl_; }

 private:
  std::unique_ptr<detail::ContextImpl> impl_;
};

}  // namespace ls::net
