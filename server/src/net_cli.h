#pragma once
// Shared by serve, relay and listen: CURVE options from key files, the secure-bind rule, the
// process's fd limit, rate-limited logging of refused CURVE clients.
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "ls/net/curve.h"

namespace ls::cli {

/// Server side (serve, relay downstream): --curve-key FILE --allow PUB... (none: no CURVE).
std::optional<net::CurveServerOptions> serverCurve(const std::string& keyFile,
                                                   const std::vector<std::string>& allow);
/// Client side (listen, relay upstream): --client-key FILE --server-key PUB (none: no CURVE),
/// net::loadClientCurve's checks, its refusal a UserError.
std::optional<net::CurveClientOptions> clientCurve(const std::string& clientKey,
                                                   const std::string& serverKey);

/// The bound side of serve, play and relay, registered once: --bind, --insecure, --curve-key,
/// --allow.
struct SecureBindOptions {
  std::string bind{};
  bool insecure = false;
  std::string curveKey{};          ///< this side's key file (keygen .key); empty: no CURVE
  std::vector<std::string> allow{};  ///< the peers' .pub files (or folders of them) admitted
  /// The CURVE options (none without --curve-key), after the secure-bind rule: a bind other
  /// hosts can reach needs CURVE or --insecure (UserError otherwise).
  std::optional<net::CurveServerOptions> curve() const;
};
/// Registers the four options; `peers` names who connects ("clients", "nodes").
void addSecureBindOptions(CLI::App& cmd, SecureBindOptions& o, const std::string& peers);

/// True for endpoints only this host can reach: tcp:// on 127.0.0.0/8, localhost or [::1],
/// ipc:// and inproc://.
bool isLocalEndpoint(const std::string& endpoint);
/// Refuses (UserError) a bind that other hosts can reach without CURVE, unless `insecure`
/// (then warns once).
void requireSecureBind(const std::string& option, const std::string& endpoint, bool curve,
                       bool insecure);

/// Reads the open-file limit (raising the soft limit to the hard one) and logs it; each peer
/// connection costs one descriptor.
void logFdLimit(const char* who);
/// Open descriptors now, and the soft limit.
struct FdUse {
  std::uint64_t open = 0;
  std::uint64_t limit = 0;
};
FdUse fdUse();

/// Called often (every frame or idle wait); logs at most every `interval`: newly refused CURVE
/// clients (with the running count) and descriptors above 80 % of the limit.
class NetWatch {
 public:
  explicit NetWatch(std::string who, std::chrono::seconds interval = std::chrono::seconds(5))
      : who_(std::move(who)), interval_(interval) {}
  void check(std::uint64_t authRefused);

 private:
  std::string who_;
  std::chrono::seconds interval_;
  std::chrono::steady_clock::time_point last_{};
  std::uint64_t reportedRefused_ = 0;
  bool fdWarned_ = false;
};

}  // namespace ls::cli
