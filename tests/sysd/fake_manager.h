#pragma once
// A fake service manager for the sd_notify tests: an AF_UNIX datagram socket bound in a fresh
// folder, with NOTIFY_SOCKET pointing at it while the object lives (tests of ls_sysd and of the
// commands that notify: serve, relay, record).
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>

namespace ls::test {

// A bound AF_UNIX datagram socket in a fresh folder; NOTIFY_SOCKET points at it while alive.
class FakeManager {
 public:
  /// `setEnv`: point this process's NOTIFY_SOCKET at it (child commands get path() instead).
  explicit FakeManager(bool setEnv = true) {
    std::string tmpl = (std::filesystem::temp_directory_path() / "ls-sysd-XXXXXX").string();
    const char* made = ::mkdtemp(tmpl.data());
    dir_ = made ? made : "/tmp";
    path_ = dir_ + "/notify";
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path_.c_str());
    bound_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
    if (setEnv) ::setenv("NOTIFY_SOCKET", path_.c_str(), 1);
  }
  ~FakeManager() {
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ::unsetenv("WATCHDOG_PID");
    if (fd_ >= 0) ::close(fd_);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  bool bound() const { return bound_; }
  const std::string& path() const { return path_; }
  /// The next datagram, or nullopt when none is waiting.
  std::optional<std::string> next() {
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (n < 0) return std::nullopt;
    return std::string(buf, static_cast<std::size_t>(n));
  }
  int pending() {
    int n = 0;
    while (next()) ++n;
    return n;
  }
  /// Waits up to `seconds` for a datagram containing `what`; every datagram read is appended
  /// to `seen` (one per line). True when found.
  bool waitFor(const std::string& what, double seconds, std::string* seen = nullptr) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    for (;;) {
      while (std::optional<std::string> m = next()) {
        if (seen) *seen += *m + "\n";
        if (m->find(what) != std::string::npos) return true;
      }
      if (std::chrono::steady_clock::now() > until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  void removeSocket() { std::filesystem::remove(path_); }

 private:
  std::string dir_, path_;
  int fd_ = -1;
  bool bound_ = false;
};

}  // namespace ls::test
