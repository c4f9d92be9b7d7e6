#pragma once
// The processing-options block every command that processes maps shares (sample, bench,
// serve, score): --lights, --method, --pattern, --weights, --cell-direction, --filter, --fps,
// --polar, parsed once at parse time into ls::ProcessingOptions (ls/core/processing_options.h,
// where the defaults are named) and range-checked before any work. Enum-like options go
// through one transformer per name table (ls/core/names.h): a wrong name is refused at parse
// time, naming the choices.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "ls/core/names.h"
#include "ls/core/processing_options.h"

namespace ls::cli {

/// A CLI11 transformer over an enum's name table: the option's text must be one of the names
/// (exactly) and is replaced by the value, so the option binds to the enum itself. A wrong name
/// fails the parse with "unknown NAME 'x' (a, b, c)". (Not CLI::CheckedTransformer: that also
/// takes the values' raw integers and prints its map in the error.)
template <class E>
CLI::Validator enumTransformer(NameTable<E> table, std::string what) {
  CLI::Validator v(
      [table, what](std::string& text) -> std::string {
        const std::optional<E> value = valueNamed(table, text);
        if (!value) return "unknown " + what + " '" + text + "' (" + joinNames(table) + ")";
        text = std::to_string(static_cast<long long>(*value));
        return {};
      },
      "", what);
  return v;
}

/// An option holding one value of an enum; --help lists the names and shows the default's.
template <class E>
CLI::Option* addEnumOption(CLI::App& app, const std::string& flags, E& value,
                           NameTable<E> table, const std::string& what, const std::string& help) {
  return app.add_option(flags, value, help + " (" + joinNames(table, " | ") + ")")
      ->transform(enumTransformer(table, what))
      ->default_str(std::string(nameOf(table, value)));
}

/// The same for a list of values.
template <class E>
CLI::Option* addEnumListOption(CLI::App& app, const std::string& flags, std::vector<E>& values,
                               NameTable<E> table, const std::string& what,
                               const std::string& help) {
  std::string shown;
  for (E e : values) shown += (shown.empty() ? "" : " ") + std::string(nameOf(table, e));
  return app.add_option(flags, values, help + " (" + joinNames(table, " | ") + ")")
      ->transform(enumTransformer(table, what))
      ->default_str(shown);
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

inline constexpr std::int64_t kMaxLights = 1 << 20;

/// A check for a whole number in [lo, hi], on the option's text before it is converted (so
/// "-5" is refused rather than wrapped into an unsigned count): "'x' is not a whole number in
/// [lo, hi]".
CLI::Validator integerIn(std::int64_t lo, std::int64_t hi);
/// A check for a finite number >= 0: "'x' is not a number >= 0".
CLI::Validator nonNegative();

/// Registers the block on `app`, bound to `o`; the values `o` holds are the defaults --help
/// shows (a command with other defaults, e.g. serve's 648 lights, sets them first). Counts are
/// read as signed numbers, so "-5" reaches the range check instead of wrapping.
void addProcessingOptions(CLI::App& app, ProcessingOptions& o, const ProcessingFlags& which = {});

/// --polar alone (for commands that read maps but do not process them), checked at parse time.
CLI::Option* addPolarOption(CLI::App& app, PolarSize& size, const std::string& flags = "--polar",
                            const std::string& help = "PolarMap size WxH (phi x theta)");

}  // namespace ls::cli
