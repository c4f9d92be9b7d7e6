#pragma once
// The process-wide ZeroMQ context shared by every ls_net object (inproc:// endpoints only
// connect within one context). It is created on first use and never terminated, so objects
// may be destroyed in any order, also during static destruction.
#include <zmq.hpp>

namespace ls::net {

zmq::context_t& context();

}  // namespace ls::net
