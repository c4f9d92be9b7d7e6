#pragma once
// Runs the built executables as a user would and captures what they print.
#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace ls::test {

struct RunResult {
  int status = -1;  ///< exit status (or -1 if killed)
  std::string out, err;
};

/// A fresh temporary folder per test binary run.
inline std::filesystem::path tempDir() {
  static const std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "ls-cli-XXXXXX").string();
    const char* made = ::mkdtemp(tmpl.data());
    return std::filesystem::path(made ? made : "/tmp");
  }();
  return dir;
}

inline std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs `LS_BIN_DIR/<args>` through the shell, stdout and stderr captured separately.
inline RunResult run(const std::string& args) {
  static int counter = 0;
  const std::filesystem::path errPath = tempDir() / ("stderr-" + std::to_string(counter++));
  const std::string cmd = std::string(LS_BIN_DIR) + "/" + args + " 2> " + errPath.string();
  RunResult r;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = readFile(errPath);
  return r;
}

/// Number of lines in a string (a trailing newline does not start a line).
inline int lineCount(const std::string& s) {
  int lines = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\n' || i + 1 == s.size()) ++lines;
  }
  return lines;
}

/// A loopback TCP port that was free a moment ago: the kernel's pick for a socket bound to
/// 127.0.0.1:0, closed again. For a test that needs a port nobody listens on (or a fixed port
/// in a config); a server under test should rather bind tcp://127.0.0.1:* and report its
/// endpoint (waitForEndpoint). 0 if no socket could be bound.
inline int freeTcpPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  ::close(fd);
  return port;
}

/// Waits until the log a background command writes has a line matching `pattern` (an ECMAScript
/// regex whose first group is the endpoint, e.g. "serving .* on (tcp://[0-9.:]+)") and returns
/// that endpoint; nullopt after `timeout`. Servers under test bind tcp://127.0.0.1:* and print
/// the endpoint they got, so no two tests (or test runs) can collide on a port.
inline std::optional<std::string> waitForEndpoint(
    const std::filesystem::path& log, const std::string& pattern,
    std::chrono::milliseconds timeout = std::chrono::milliseconds(20000)) {
  const std::regex re(pattern);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const std::string text = readFile(log);
    std::smatch m;
    if (std::regex_search(text, m, re) && m.size() > 1) return m[1].str();
    if (std::chrono::steady_clock::now() > deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

/// A command of LS_BIN_DIR running in the background, its stdout and stderr in `log`; `prefix`
/// runs before it in the same shell (e.g. "ulimit -f 64; "). Killed (SIGKILL) on destruction.
class Background {
 public:
  Background(const std::string& args, std::filesystem::path log, const std::string& prefix = "")
      : log_(std::move(log)) {
    // `args` starts with the executable's name in LS_BIN_DIR, or its absolute path
    const std::string exe = args.starts_with('/') ? args : std::string(LS_BIN_DIR) + "/" + args;
    const std::string cmd = prefix + "exec " + exe + " > " + log_.string() + " 2>&1";
    pid_ = ::fork();
    if (pid_ == 0) {
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  ~Background() { stop(SIGKILL); }

  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  /// Sends `sig` and waits: the exit status, -1 if it was killed by a signal (or already gone).
  int stop(int sig = SIGTERM) {
    signal(sig);
    return wait();
  }
  /// Waits for the end: the exit status, -1 if killed by a signal.
  int wait() {
    if (pid_ <= 0) return -1;
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  /// Waits up to `seconds` for the process to end by itself, then stops it with SIGTERM.
  int wait(double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (pid_ > 0 && std::chrono::steady_clock::now() < until) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return stop();
  }
  std::string log() const { return readFile(log_); }
  /// True once the log matches `pattern` (within `seconds`).
  bool waitFor(const std::regex& pattern, double seconds) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      if (std::regex_search(log(), pattern)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

 private:
  std::filesystem::path log_;
  pid_t pid_ = -1;
};

}  // namespace ls::test
