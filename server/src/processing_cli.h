#pragma once
// The processing-options block every command that processes maps shares (sample, bench,
// serve, score): --lights, --method, --pattern, --weights, --cell-direction, --filter, --fps,
// --polar, parsed once at parse time into ls::ProcessingOptions (ls/core/processing_options.h,
// where the defaults are named) and range-checked before any work (ls_cli's checks). Enum-like
// options go through ls_cli's addEnumOption over the enum's one name table (ls/core/names.h).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "ls/cli/options.h"
#include "ls/core/names.h"
#include "ls/core/processing_options.h"

namespace ls::cli {

/// An enum's name table (ls/core/names.h, beside the enum) as ls_cli's NameTable, for
/// ls::cli::addEnumOption / addEnumListOption (ls/cli/options.h): the option binds to the enum
/// and a wrong name is refused at parse time, naming the choices.
template <class E>
NameTable<E> cliNames(::ls::NameTable<E> table) {
  NameTable<E> names;
  for (const NamedValue<E>& n : table) names.emplace_back(std::string(n.name), n.value);
  return names;
}

/// ls_cli's enum options over a core name table; the list's help names the choices.
template <class E>
CLI::Option* addEnumOption(CLI::App& app, const std::string& flags, E& target,
                           ::ls::NameTable<E> table, const std::string& help) {
  return addEnumOption(app, flags, target, cliNames(table), help);
}
template <class E>
CLI::Option* addEnumListOption(CLI::App& app, const std::string& flags, std::vector<E>& target,
                               ::ls::NameTable<E> table, const std::string& help) {
  return addEnumListOption(app, flags, target, cliNames(table),
                           help + " (" + ::ls::joinNames(table, " | ") + ")");
}

/// Which of the block's options a command takes (a command with option lists of its own, as
/// bench's --methods, leaves the single ones out).
struct ProcessingFlags {
  bool lights = true;         ///< -n,--lights N, 1 <= N <= kMaxLights
  bool method = true;         ///< --method
  bool pattern = true;        ///< --pattern
  bool weights = true;        ///< --weights equal | cells
  bool cellDirection = true;  ///< --cell-direction centroid | sampled
  bool filter = true;         ///< --filter fir | iir | none
  bool fps = true;            ///< --fps F, 0 < F <= 1000
  bool polar = true;          ///< --polar WxH, 1 <= W, H <= 16384
};

inline constexpr std::int64_t kMaxLights = kMaxLightsOption;
/// The largest frame or item count an option takes (checked on the text: "-5" never wraps).
inline constexpr std::int64_t kMaxCount = std::int64_t{1} << 40;
/// A finite number >= 0 (ls_cli's inRange).
inline CLI::Validator nonNegative() { return inRange(0.0, 1e300); }

/// Registers the block on `app`, bound to `o`; the values `o` holds are the defaults --help
/// shows (a command with other defaults, e.g. serve's 648 lights, sets them first). Counts are
/// read as signed numbers, so "-5" reaches the range check instead of wrapping.
void addProcessingOptions(CLI::App& app, ProcessingOptions& o, const ProcessingFlags& which = {});

/// --polar alone (for commands that read maps but do not process them), checked at parse time.
CLI::Option* addPolarOption(CLI::App& app, PolarSize& size, const std::string& flags = "--polar",
                            const std::string& help = "PolarMap size WxH (phi x theta)");

}  // namespace ls::cli
