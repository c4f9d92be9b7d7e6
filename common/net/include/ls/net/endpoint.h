#pragma once
// ZeroMQ endpoints as users write them, checked before a socket sees them: one rule for every
// bind and connect of the project (publisher, subscriber, relay, recorder, player, client).
#include <string>

#include "ls/core/result.h"

namespace ls::net {

enum class EndpointUse { kBind, kConnect };

/// Checks `endpoint` and returns the form given to libzmq:
///   tcp://HOST:PORT   PORT in 1..65535 (a bind also takes "*" or 0: any free port); HOST an IPv4
///                     address, [IPv6], a host name (connect) or an interface name (bind), or
///                     "*" (bind: every interface); "localhost" becomes 127.0.0.1, since
///                     libzmq cannot bind a host name;
///   ipc://PATH, inproc://NAME   non-empty;
///   pgm://, epgm://   passed on as they are.
/// Anything else is kInvalidArgument with a line that says what is wrong and what is expected.
Result<std::string> normaliseEndpoint(const std::string& endpoint, EndpointUse use);

/// True for endpoints only this host can reach: tcp:// on 127.0.0.0/8, localhost or [::1],
/// ipc:// and inproc://.
bool isLocalEndpoint(const std::string& endpoint);

}  // namespace ls::net
