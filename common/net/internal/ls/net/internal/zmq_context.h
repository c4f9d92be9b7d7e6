#pragma once
// Internal (tests, tools): the libzmq context behind an ls::net::Context, for a raw socket that
// must share its inproc:// namespace or its ZAP handler. Not part of ls_net's public headers:
// link ls_net_internal to use it.
#include <zmq.hpp>

#include "ls/net/context.h"

namespace ls::net::internal {

zmq::context_t& zmqContext(Context& context);

}  // namespace ls::net::internal
