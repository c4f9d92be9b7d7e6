#pragma once
// CURVE security (RFC 26) with ZAP authentication (RFC 27) against an allowlist.
//
// CURVE alone encrypts but admits ANY client key; the allowlist is enforced by a ZAP handler
// (a REP socket on inproc://zeromq.zap.01 of the ls::net::Context, one thread per context,
// shared by every CURVE server socket made from it: each server socket gets its own ZAP domain
// and allowlist). Unlisted keys are refused (status 400) and counted; NULL and PLAIN clients
// fail the mechanism handshake against a CURVE server and receive nothing either.
// Security is off by default: options hold std::optional<Curve*Options>.
//
// Key file format (text, one key per line, Z85 = 40 characters for 32 bytes):
//   # comment lines start with '#'
//   public <Z85 public key>
//   secret <Z85 secret key>      (only in the secret file; keep it mode 0600)
// keygen(base) writes base.key (public + secret, mode 0600) and base.pub (public only);
// a server's allowlist is the public lines of its clients' .pub files.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ls/core/result.h"

namespace ls::net {

/// A CURVE key pair as Z85 text (40 characters each). secretKey may be empty (a .pub file).
struct KeyPair {
  std::string publicKey;
  std::string secretKey;
};

/// A fresh key pair (zmq_curve_keypair); an error if libzmq was built without CURVE.
Result<KeyPair> generateKeyPair();
/// The public key of a Z85 secret key (zmq_curve_public).
Result<std::string> publicKeyOf(const std::string& secretKey);
/// True if `key` is 40 characters of valid Z85 that decode to 32 bytes.
bool isValidKey(const std::string& key);
/// True if this libzmq supports CURVE.
bool curveAvailable();

/// Writes the key file (see the format above); the secret line only if secretKey is set.
Status writeKeyFile(const std::filesystem::path& path, const KeyPair& keys);
/// Reads a key file: the public line is required, the secret line optional; both checked.
/// Errors: kNotFound (no such file), kIoError (unreadable), kCorrupt (its content).
Result<KeyPair> readKeyFile(const std::filesystem::path& path);
/// `lightstream-server keygen`: generates a pair, writes base.key (0600) and base.pub.
Result<KeyPair> keygen(const std::filesystem::path& base);

/// Server side: the server's secret key and the client public keys it admits.
struct CurveServerOptions {
  std::string secretKey;                       ///< Z85
  std::vector<std::string> allowedClientKeys;  ///< Z85 public keys; empty admits nobody
};

/// Client side: the client's own pair and the pinned server public key.
struct CurveClientOptions {
  KeyPair client;
  std::string serverPublicKey;  ///< Z85
};

/// The client side from its two key files, the one loader of listen, the relay's upstream and
/// lightstream-client (--client-key FILE --server-key FILE). Neither given: nullopt (no CURVE).
/// Errors, one line naming the option and the file, with a code:
/// - kInvalidArgument: only one of the two given, or a client key file without its secret
///   line (a .pub given where the .key belongs);
/// - kNotFound / kIoError: a file that does not exist / cannot be read;
/// - kCorrupt: a malformed key file (readKeyFile's rules);
/// - kUnsupported: this libzmq has no CURVE.
Result<std::optional<CurveClientOptions>> loadClientCurve(
    const std::filesystem::path& clientKeyFile, const std::filesystem::path& serverKeyFile);

}  // namespace ls::net
