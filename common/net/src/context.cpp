#include "ls/net/context.h"

namespace ls::net {

zmq::context_t& context() {
  // Never terminated (zmq_ctx_term would wait for sockets closed during static destruction).
  static auto* ctx = new zmq::context_t(1);
  return *ctx;
}

}  // namespace ls::net
