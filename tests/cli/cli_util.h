#pragma once
// Runs the built executables as a user would and captures what they print.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>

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

}  // namespace ls::test
