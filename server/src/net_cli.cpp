#include "net_cli.h"

#include <sys/resource.h>

#include <algorithm>
#include <filesystem>
#include <system_error>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/net/endpoint.h"

namespace ls::cli {

std::optional<net::CurveServerOptions> serverCurve(const std::string& keyFile,
                                                   const std::vector<std::string>& allow) {
  if (keyFile.empty()) {
    if (!allow.empty()) throw UserError("--allow needs --curve-key (the server's key file)");
    return std::nullopt;
  }
  Result<net::KeyPair> key = net::readKeyFile(keyFile);
  if (!key) throw UserError(key.error());
  if (key->secretKey.empty()) throw UserError(keyFile + ": no secret key (give the .key file)");
  net::CurveServerOptions c;
  c.secretKey = key->secretKey;
  // A folder stands for every *.pub file in it (sorted), so a studio adds a render node by
  // dropping its public key into /etc/lightstream/allow and restarting the service.
  std::vector<std::filesystem::path> files;
  for (const std::string& path : allow) {
    std::error_code ec;
    if (!std::filesystem::is_directory(path, ec)) {
      files.emplace_back(path);
      continue;
    }
    std::vector<std::filesystem::path> inFolder;
    for (const auto& e : std::filesystem::directory_iterator(path, ec)) {
      if (e.path().extension() == ".pub") inFolder.push_back(e.path());
    }
    if (ec) throw UserError("--allow " + path + ": " + ec.message());
    if (inFolder.empty()) spdlog::warn("--allow {}: no .pub files in this folder", path);
    std::sort(inFolder.begin(), inFolder.end());
    files.insert(files.end(), inFolder.begin(), inFolder.end());
  }
  for (const std::filesystem::path& path : files) {
    Result<net::KeyPair> client = net::readKeyFile(path);
    if (!client) throw UserError(client.error());
    c.allowedClientKeys.push_back(client->publicKey);
  }
  if (c.allowedClientKeys.empty()) {
    spdlog::warn("--curve-key without --allow: no client will be admitted");
  }
  return c;
}

std::optional<net::CurveClientOptions> clientCurve(const std::string& clientKey,
                                                   const std::string& serverKey) {
  Result<std::optional<net::CurveClientOptions>> curve = net::loadClientCurve(clientKey, serverKey);
  if (!curve) throw UserError(curve.error());
  return std::move(curve.value());
}

std::optional<net::CurveServerOptions> SecureBindOptions::curve() const {
  std::optional<net::CurveServerOptions> c = serverCurve(curveKey, allow);
  requireSecureBind("--bind", bind, c.has_value(), insecure);
  return c;
}

void addSecureBindOptions(CLI::App& cmd, SecureBindOptions& o, const std::string& peers) {
  cmd.add_option("--bind", o.bind,
                 "ZeroMQ endpoint to bind for " + peers +
                     " (loopback by default; another interface needs CURVE or --insecure)")
      ->capture_default_str();
  cmd.add_flag("--insecure", o.insecure,
               "Allow --bind on an address other hosts can reach without CURVE");
  cmd.add_option("--curve-key", o.curveKey,
                 "CURVE: this side's key file (keygen .key); " + peers + " must be in --allow");
  cmd.add_option("--allow", o.allow,
                 "CURVE: the public key files (.pub) of the " + peers +
                     " admitted, or folders of them");
}

bool isLocalEndpoint(const std::string& endpoint) { return net::isLocalEndpoint(endpoint); }

void requireSecureBind(const std::string& option, const std::string& endpoint, bool curve,
                       bool insecure) {
  // A malformed endpoint is said as such, not as a security lecture.
  if (Result<std::string> e = net::normaliseEndpoint(endpoint, net::EndpointUse::kBind); !e)
    throw UserError(option + ": " + e.error());
  if (curve || isLocalEndpoint(endpoint)) return;
  if (!insecure) {
    throw UserError(option + " " + endpoint +
                    " is reachable from other hosts and has no CURVE security: give "
                    "--curve-key and --allow, or --insecure to publish in the clear");
  }
  spdlog::warn("{} {}: reachable from other hosts without CURVE (--insecure)", option, endpoint);
}

void logFdLimit(const char* who) {
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) != 0) return;
  if (lim.rlim_cur < lim.rlim_max) {
    rlimit raised = lim;
    raised.rlim_cur = lim.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) lim = raised;
  }
  const FdUse use = fdUse();
  if (lim.rlim_cur < 4096) {
    spdlog::warn("{}: open-file limit {} ({} in use): at most about {} peers; raise it "
                 "(ulimit -n, LimitNOFILE=) for more", who, lim.rlim_cur, use.open,
                 lim.rlim_cur > use.open ? lim.rlim_cur - use.open : 0);
  } else {
    spdlog::info("{}: open-file limit {} ({} in use)", who, lim.rlim_cur, use.open);
  }
}

FdUse fdUse() {
  FdUse u;
  rlimit lim{};
  if (getrlimit(RLIMIT_NOFILE, &lim) == 0) u.limit = lim.rlim_cur;
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator("/proc/self/fd", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec))
    ++u.open;
  return u;
}

void NetWatch::check(std::uint64_t authRefused) {
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < interval_) return;
  last_ = now;
  if (authRefused > reportedRefused_) {
    spdlog::warn("{}: {} CURVE clients refused (not in the allowlist), {} in all", who_,
                 authRefused - reportedRefused_, authRefused);
    reportedRefused_ = authRefused;
  }
  const FdUse u = fdUse();
  const bool high = u.limit > 0 && u.open * 10 > u.limit * 8;
  if (high && !fdWarned_) {
    spdlog::warn("{}: {} of {} file descriptors in use: new peers will soon be refused", who_,
                 u.open, u.limit);
  }
  fdWarned_ = high;
}

}  // namespace ls::cli
