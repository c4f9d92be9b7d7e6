#include "ls/cli/contract.h"

#include <cstdio>
#include <exception>
#include <set>

namespace ls::cli {
namespace {

// The subcommands chosen on this command line, outermost first ("calibrate fisheye").
std::string chosenPath(const CLI::App& app) {
  std::string path;
  const CLI::App* at = &app;
  while (true) {
    const auto subs = at->get_subcommands();
    if (subs.empty()) break;
    at = subs.front();
    if (!path.empty()) path += ' ';
    path += at->get_name();
  }
  return path;
}

bool startsWith(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

}  // namespace

std::vector<std::string> CommandLine::rewrite(int argc, const char* const* argv) const {
  std::vector<std::string> out;
  out.reserve(static_cast<std::size_t>(argc));
  std::set<std::string> warned;
  std::string command;  // the last subcommand name seen
  bool literal = false;  // after "--" nothing is an option
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (i == 0 || literal) {
      out.push_back(a);
      continue;
    }
    if (a == "--") literal = true;
    bool replaced = false;
    for (const Renamed& r : renamed_) {
      if (!r.command.empty() && r.command != command) continue;
      const bool exact = a == r.old;
      const bool withValue = startsWith(a, r.old + "=") && r.replacement.size() == 1;
      if (!exact && !withValue) continue;
      if (warned.insert(r.command + r.old).second) {
        std::string repl;
        for (const std::string& t : r.replacement) repl += (repl.empty() ? "" : " ") + t;
        std::fprintf(stderr, "%s: warning: %s%s%s is deprecated, use %s\n", program_.c_str(),
                     r.command.c_str(), r.command.empty() ? "" : " ", r.old.c_str(), repl.c_str());
      }
      if (exact) {
        out.insert(out.end(), r.replacement.begin(), r.replacement.end());
      } else {
        out.push_back(r.replacement.front() + a.substr(r.old.size()));
      }
      replaced = true;
      break;
    }
    if (!replaced) {
      out.push_back(a);
      if (!a.empty() && a[0] != '-') {
        for (const Renamed& r : renamed_)
          if (r.command == a) command = a;
      }
    }
  }
  return out;
}

void CommandLine::prepare(CLI::App& app) {
  app.allow_config_extras(CLI::config_extras_mode::error);
}

std::string CommandLine::describe(const CLI::App& app, const CLI::ParseError& e) const {
  const std::string path = chosenPath(app);
  std::string what = e.what();
  constexpr std::string_view kIni = "INI was not able to parse ";
  if (startsWith(what, kIni)) {
    what = "--config: unknown key '" + what.substr(kIni.size()) + "'";
  } else if (what == "A subcommand is required") {
    std::string names;
    const CLI::App* at = &app;
    if (!path.empty()) {
      for (const auto* s : app.get_subcommands()) at = s;
    }
    for (const CLI::App* s : at->get_subcommands({})) {
      if (s->get_group().empty()) continue;
      names += (names.empty() ? "" : ", ") + s->get_name();
    }
    std::vector<std::string> left = at->remaining();
    if (left.empty()) left = app.remaining();
    if (!left.empty() && !left.front().empty() && left.front()[0] != '-') {
      what = "unknown command '" + left.front() + "' (" + names + ")";
    } else {
      what = "a command is required (" + names + ")";
    }
  }
  // One line: CLI11 messages may hold newlines (lists of arguments).
  for (char& c : what)
    if (c == '\n' || c == '\r') c = ' ';
  std::string line = path.empty() ? what : path + ": " + what;
  line += " (see: " + program_ + (path.empty() ? "" : " " + path) + " --help)";
  return line;
}

int CommandLine::run(CLI::App& app, int argc, const char* const* argv) const {
  std::vector<std::string> args = rewrite(argc, argv);
  if (app.get_name().empty() && !args.empty()) app.name(args.front());
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  if (!reversed.empty()) reversed.pop_back();  // the program's name
  try {
    app.parse(reversed);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // a success "error" (e.g. Success)
    std::fprintf(stderr, "%s: %s\n", program_.c_str(), describe(app, e).c_str());
    return kExitUserError;
  } catch (const UserError& e) {
    std::fprintf(stderr, "%s: %s\n", program_.c_str(), e.what());
    return kExitUserError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: unexpected error: %s\n", program_.c_str(), e.what());
    return kExitInternal;
  }
  return kExitOk;
}

}  // namespace ls::cli
