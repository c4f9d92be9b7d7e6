#include "ls/net/endpoint.h"

#include <charconv>
#include <string_view>

namespace ls::net {
namespace {

constexpr const char* kExpected = "tcp://HOST:PORT, ipc://PATH or inproc://NAME";

Error bad(const std::string& endpoint, const std::string& why) {
  return makeError(ErrorCode::kInvalidArgument, "endpoint '" + endpoint + "': " + why);
}

bool validHostChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '-' || c == '_' || c == '*' || c == ';';  // ';' : epgm-style "iface;addr" sources
}

}  // namespace

Result<std::string> normaliseEndpoint(const std::string& endpoint, EndpointUse use) {
  const std::string_view e = endpoint;
  for (std::string_view scheme : {"ipc://", "inproc://"}) {
    if (e.starts_with(scheme)) {
      if (e.size() == scheme.size()) return bad(endpoint, "empty path or name");
      return endpoint;
    }
  }
  if (e.starts_with("pgm://") || e.starts_with("epgm://")) return endpoint;
  if (!e.starts_with("tcp://")) {
    const auto sep = e.find("://");
    if (sep == std::string_view::npos) return bad(endpoint, std::string("no scheme (expected ") + kExpected + ")");
    return bad(endpoint, "unknown scheme '" + std::string(e.substr(0, sep)) + "' (expected " +
                             kExpected + ")");
  }
  std::string_view rest = e.substr(6);
  std::string_view host, port;
  if (rest.starts_with("[")) {
    const auto close = rest.find(']');
    if (close == std::string_view::npos) return bad(endpoint, "unclosed '[' in the IPv6 address");
    host = rest.substr(0, close + 1);
    rest = rest.substr(close + 1);
    if (!rest.starts_with(":")) return bad(endpoint, "no port (expected tcp://[ADDRESS]:PORT)");
    port = rest.substr(1);
  } else {
    const auto colon = rest.rfind(':');
    if (colon == std::string_view::npos) return bad(endpoint, "no port (expected tcp://HOST:PORT)");
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
    for (char c : host)
      if (!validHostChar(c)) return bad(endpoint, "'" + std::string(host) + "' is not a host name or address");
  }
  if (host.empty()) return bad(endpoint, "no host (expected tcp://HOST:PORT; 127.0.0.1 for this host)");
  if (port == "*") {
    if (use == EndpointUse::kConnect) return bad(endpoint, "a connect needs a port number, not '*'");
  } else {
    int p = 0;
    const auto r = std::from_chars(port.data(), port.data() + port.size(), p);
    const int lowest = use == EndpointUse::kBind ? 0 : 1;  // a bind to port 0: any free port
    if (port.empty() || r.ec != std::errc() || r.ptr != port.data() + port.size() || p < lowest ||
        p > 65535)
      return bad(endpoint, "port '" + std::string(port) + "' is not in " + std::to_string(lowest) +
                               "..65535");
  }
  if (host == "localhost") return "tcp://127.0.0.1:" + std::string(port);
  if (host == "*" && use == EndpointUse::kConnect) return bad(endpoint, "a connect needs a host, not '*'");
  return endpoint;
}

bool isLocalEndpoint(const std::string& endpoint) {
  if (endpoint.starts_with("ipc://") || endpoint.starts_with("inproc://")) return true;
  if (!endpoint.starts_with("tcp://")) return false;
  std::string host = endpoint.substr(6);
  if (host.starts_with("[")) {
    const std::size_t close = host.find(']');
    return close != std::string::npos && host.substr(1, close - 1) == "::1";
  }
  host = host.substr(0, host.rfind(':'));
  return host.starts_with("127.") || host == "localhost";
}

}  // namespace ls::net
