#include "ls/net/curve.h"

#include <cstring>
#include <fstream>
#include <sstream>
#include <zmq.h>

#include "context_impl.h"
#include "zap.h"

namespace ls::net {

namespace {

constexpr std::size_t kZ85KeyLength = 40;

bool decodeKey(const std::string& z85, detail::RawKey& raw) {
  if (z85.size() != kZ85KeyLength) return false;
  return zmq_z85_decode(raw.data(), z85.c_str()) != nullptr;
}

}  // namespace

bool curveAvailable() { return zmq_has("curve") != 0; }

bool isValidKey(const std::string& key) {
  detail::RawKey raw{};
  return decodeKey(key, raw);
}

Result<KeyPair> generateKeyPair() {
  // Z85 of 32 bytes is 40 characters plus the terminating NUL.
  char pub[kZ85KeyLength + 1] = {};
  char sec[kZ85KeyLength + 1] = {};
  if (zmq_curve_keypair(pub, sec) != 0)
    return Error{std::string("generateKeyPair: ") + zmq_strerror(zmq_errno())};
  return KeyPair{std::string(pub), std::string(sec)};
}

Result<std::string> publicKeyOf(const std::string& secretKey) {
  if (!isValidKey(secretKey)) return Error{"publicKeyOf: not a 40-character Z85 key"};
  char pub[kZ85KeyLength + 1] = {};
  if (zmq_curve_public(pub, secretKey.c_str()) != 0)
    return Error{std::string("publicKeyOf: ") + zmq_strerror(zmq_errno())};
  return std::string(pub);
}

Status writeKeyFile(const std::filesystem::path& path, const KeyPair& keys) {
  if (!isValidKey(keys.publicKey)) return Error{path.string() + ": invalid public key"};
  if (!keys.secretKey.empty() && !isValidKey(keys.secretKey))
    return Error{path.string() + ": invalid secret key"};
  std::ofstream out(path, std::ios::trunc);
  if (!out) return Error{path.string() + ": cannot write"};
  out << "# lightstream CURVE key (Z85)\n";
  out << "public " << keys.publicKey << "\n";
  if (!keys.secretKey.empty()) out << "secret " << keys.secretKey << "\n";
  out.close();
  if (!out) return Error{path.string() + ": write failed"};
  if (!keys.secretKey.empty()) {
    std::error_code ec;
    std::filesystem::permissions(path,
                                 std::filesystem::perms::owner_read |
                                     std::filesystem::perms::owner_write,
                                 std::filesystem::perm_options::replace, ec);
    if (ec) return Error{path.string() + ": cannot restrict permissions: " + ec.message()};
  }
  return {};
}

Result<KeyPair> readKeyFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    return makeError(ErrorCode::kNotFound, path.string() + ": no such key file");
  std::ifstream in(path);
  if (!in) return makeError(ErrorCode::kIoError, path.string() + ": cannot read key file");
  const auto corrupt = [](std::string m) { return makeError(ErrorCode::kCorrupt, std::move(m)); };
  KeyPair keys;
  std::string line;
  int lineNumber = 0;
  while (std::getline(in, line)) {
    ++lineNumber;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string name, value, extra;
    fields >> name >> value;
    const std::string where = path.string() + ":" + std::to_string(lineNumber);
    if (fields >> extra) return corrupt(where + ": trailing text");
    if (!isValidKey(value)) return corrupt(where + ": not a 40-character Z85 key");
    if (name == "public") {
      keys.publicKey = value;
    } else if (name == "secret") {
      keys.secretKey = value;
    } else {
      return corrupt(where + ": expected 'public' or 'secret', got '" + name + "'");
    }
  }
  if (keys.publicKey.empty()) return corrupt(path.string() + ": no public key line");
  if (!keys.secretKey.empty()) {
    Result<std::string> derived = publicKeyOf(keys.secretKey);
    if (!derived) return corrupt(path.string() + ": " + derived.error());
    if (derived.value() != keys.publicKey)
      return corrupt(path.string() + ": public key does not belong to the secret key");
  }
  return keys;
}

Result<std::optional<CurveClientOptions>> loadClientCurve(
    const std::filesystem::path& clientKeyFile, const std::filesystem::path& serverKeyFile) {
  if (clientKeyFile.empty() && serverKeyFile.empty()) return std::optional<CurveClientOptions>{};
  if (clientKeyFile.empty() || serverKeyFile.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     std::string("CURVE needs both --client-key (keygen .key) and --server-key "
                                 "(the server's .pub): only ") +
                         (clientKeyFile.empty() ? "--server-key" : "--client-key") + " given");
  }
  if (!curveAvailable())
    return makeError(ErrorCode::kUnsupported, "CURVE: this libzmq was built without it");
  Result<KeyPair> client = readKeyFile(clientKeyFile);
  if (!client) return Error{"--client-key " + client.error(), client.code()};
  if (client->secretKey.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "--client-key " + clientKeyFile.string() +
                         ": no secret key (give this client's .key file, not its .pub)");
  }
  Result<KeyPair> server = readKeyFile(serverKeyFile);
  if (!server) return Error{"--server-key " + server.error(), server.code()};
  return std::optional<CurveClientOptions>(
      CurveClientOptions{std::move(client.value()), server->publicKey});
}

Result<KeyPair> keygen(const std::filesystem::path& base) {
  Result<KeyPair> keys = generateKeyPair();
  if (!keys) return keys;
  std::filesystem::path secretPath = base;
  secretPath += ".key";
  std::filesystem::path publicPath = base;
  publicPath += ".pub";
  if (Status s = writeKeyFile(secretPath, keys.value()); !s) return Error{s.error()};
  if (Status s = writeKeyFile(publicPath, KeyPair{keys->publicKey, {}}); !s)
    return Error{s.error()};
  return keys;
}

namespace detail {

namespace {
constexpr const char* kZapEndpoint = "inproc://zeromq.zap.01";
}  // namespace

Result<std::shared_ptr<ZapHandler>> ZapHandler::start(zmq::context_t& context) {
  std::shared_ptr<ZapHandler> handler(new ZapHandler());
  try {
    handler->socket_ = zmq::socket_t(context, zmq::socket_type::rep);
    handler->socket_.set(zmq::sockopt::linger, 0);
    handler->socket_.bind(kZapEndpoint);
  } catch (const zmq::error_t& e) {
    return Error{std::string("ZAP handler: cannot bind ") + kZapEndpoint + ": " + e.what()};
  }
  // The socket moves to the handler thread (thread creation is a full memory barrier).
  handler->thread_ = std::thread([raw = handler.get()] { raw->run(); });
  return handler;
}

ZapHandler::~ZapHandler() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

Result<std::shared_ptr<ZapDomain>> ZapHandler::addDomain(
    const std::vector<std::string>& allowedZ85) {
  auto domain = std::make_shared<ZapDomain>();
  for (const std::string& key : allowedZ85) {
    RawKey raw{};
    if (!decodeKey(key, raw)) return Error{"allowlist: invalid client key '" + key + "'"};
    domain->allowed.push_back(raw);
  }
  std::lock_guard lock(mutex_);
  domain->name = "ls-" + std::to_string(nextDomain_++);
  domains_[domain->name] = domain;
  return domain;
}

void ZapHandler::removeDomain(const std::string& name) {
  std::lock_guard lock(mutex_);
  domains_.erase(name);
}

void ZapHandler::run() {
  // Poll with a short timeout so the destructor's stop flag is seen promptly.
  while (!stop_) {
    try {
      zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
      if (zmq::poll(&item, 1, std::chrono::milliseconds(50)) <= 0) continue;
      std::vector<zmq::message_t> request;
      if (!zmq::recv_multipart(socket_, std::back_inserter(request), zmq::recv_flags::dontwait))
        continue;
      answer(request);
    } catch (const zmq::error_t&) {
      if (zmq_errno() == ETERM) break;
    }
  }
  socket_.close();
}

void ZapHandler::answer(std::vector<zmq::message_t>& request) {
  // Request: version, request id, domain, address, routing id, mechanism, credentials...
  // Reply:   version, request id, status code, status text, user id, metadata.
  std::string status = "400";
  std::string text = "refused";
  std::string user;
  const std::string requestId = request.size() > 1 ? request[1].to_string() : std::string();
  if (request.size() >= 6 && request[0].to_string_view() == "1.0") {
    const std::string domainName = request[2].to_string();
    const std::string mechanism = request[5].to_string();
    std::shared_ptr<ZapDomain> domain;
    {
      std::lock_guard lock(mutex_);
      auto it = domains_.find(domainName);
      if (it != domains_.end()) domain = it->second;
    }
    if (domain && mechanism == "CURVE" && request.size() == 7 && request[6].size() == 32) {
      RawKey key{};
      std::memcpy(key.data(), request[6].data(), key.size());
      bool listed = false;
      for (const RawKey& allowed : domain->allowed) listed = listed || allowed == key;
      if (listed) {
        status = "200";
        text = "OK";
        char z85[kZ85KeyLength + 1] = {};
        zmq_z85_encode(z85, key.data(), key.size());
        user = z85;
        ++domain->admitted;
      } else {
        ++domain->refused;
      }
    } else if (domain) {
      ++domain->refused;
    }
  }
  const std::string_view reply[] = {"1.0", requestId, status, text, user, ""};
  std::vector<zmq::const_buffer> frames;
  for (std::string_view f : reply) frames.emplace_back(f.data(), f.size());
  zmq::send_multipart(socket_, frames);
}

Result<std::unique_ptr<CurveServerBinding>> configureCurveServer(ContextImpl& context,
                                                                 zmq::socket_t& socket,
                                                                 const CurveServerOptions& o) {
  if (!curveAvailable()) return Error{"CURVE: this libzmq was built without CURVE"};
  if (!isValidKey(o.secretKey)) return Error{"CURVE server: invalid secret key"};
  Result<std::shared_ptr<ZapHandler>> handler = context.zapHandler();
  if (!handler) return Error{handler.error()};
  Result<std::shared_ptr<ZapDomain>> domain = handler.value()->addDomain(o.allowedClientKeys);
  if (!domain) return Error{domain.error()};
  auto binding = std::make_unique<CurveServerBinding>();
  binding->handler = handler.value();
  binding->domain = domain.value();
  try {
    socket.set(zmq::sockopt::curve_server, 1);
    socket.set(zmq::sockopt::curve_secretkey, o.secretKey);
    socket.set(zmq::sockopt::zap_domain, binding->domain->name);
  } catch (const zmq::error_t& e) {
    return Error{std::string("CURVE server: ") + e.what()};
  }
  return binding;
}

Status configureCurveClient(zmq::socket_t& socket, const CurveClientOptions& o) {
  if (!curveAvailable()) return Error{"CURVE: this libzmq was built without CURVE"};
  if (!isValidKey(o.serverPublicKey)) return Error{"CURVE client: invalid server key"};
  if (!isValidKey(o.client.publicKey) || !isValidKey(o.client.secretKey))
    return Error{"CURVE client: invalid client key pair"};
  try {
    socket.set(zmq::sockopt::curve_serverkey, o.serverPublicKey);
    socket.set(zmq::sockopt::curve_publickey, o.client.publicKey);
    socket.set(zmq::sockopt::curve_secretkey, o.client.secretKey);
  } catch (const zmq::error_t& e) {
    return Error{std::string("CURVE client: ") + e.what()};
  }
  return {};
}

}  // namespace detail
}  // namespace ls::net
