#pragma once
// The command-line contract of every lightstream program (docs/usage.md, "The contract"):
//   - bad input: one line "PROGRAM: what and why" on stderr, exit status 1;
//   - --help / --version: the text on stdout, exit status 0;
//   - an unexpected failure (a bug, not the input): one line "PROGRAM: unexpected error: ...",
//     exit status 2;
//   - unknown keys in a --config file are refused with the key's name;
//   - options renamed in this release still work for one release, with a warning.
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

namespace ls::cli {

/// A user error: printed as one line "PROGRAM: <message>", exit status 1.
struct UserError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Exit statuses of the contract.
inline constexpr int kExitOk = 0;
inline constexpr int kExitUserError = 1;
inline constexpr int kExitInternal = 2;

/// A renamed option: `old` (e.g. "--rate") given to `command` (a subcommand's name, or "" for a
/// program without subcommands) is replaced by `replacement` (one or more tokens, e.g.
/// {"--speed"} or {"--format", "json"}) and warned about once.
struct Renamed {
  std::string command;
  std::string old;
  std::vector<std::string> replacement;
};

/// The command line of one program.
class CommandLine {
 public:
  /// `program` is the name every error line starts with ("lightstream-server").
  explicit CommandLine(std::string program) : program_(std::move(program)) {}

  void addRenamed(Renamed r) { renamed_.push_back(std::move(r)); }

  /// argv with the renamed options replaced (warning once per name on stderr). "--old=value"
  /// becomes "--new=value" when the replacement is one token.
  std::vector<std::string> rewrite(int argc, const char* const* argv) const;

  /// Parses `app` (whose callbacks run the command) under the contract and returns the exit
  /// status. Call `prepare(app)` before adding subcommands so that they inherit its settings.
  int run(CLI::App& app, int argc, const char* const* argv) const;

  /// Settings every app of the contract takes before its subcommands are added: unknown config
  /// keys are errors.
  static void prepare(CLI::App& app);

  /// The one line a parse error becomes (without the program name), e.g.
  /// "sample: --lights: Value abc not in range 1 to 1048576 (see: lightstream-server sample --help)".
  std::string describe(const CLI::App& app, const CLI::ParseError& e) const;

  const std::string& program() const { return program_; }

 private:
  std::string program_;
  std::vector<Renamed> renamed_;
};

}  // namespace ls::cli
