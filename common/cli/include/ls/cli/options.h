#pragma once
// Typed options: enums from one name table each, counts and rates range-checked at parse time
// (before any value is used: "-5" never wraps into an unsigned count).
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace ls::cli {

/// The names of an enum's values, in the order the help lists them. The first name of a value
/// is its canonical one (printed as the default); later ones are accepted spellings.
template <class E>
using NameTable = std::vector<std::pair<std::string, E>>;

/// "a | b | c" of a table's distinct canonical names.
template <class E>
std::string joinNames(const NameTable<E>& names, std::string_view sep = " | ") {
  std::string out;
  std::vector<E> seen;
  for (const auto& [name, value] : names) {
    bool dup = false;
    for (E s : seen) dup = dup || s == value;
    if (dup) continue;
    seen.push_back(value);
    if (!out.empty()) out += sep;
    out += name;
  }
  return out;
}

/// The canonical name of `value` ("" if the table lacks it).
template <class E>
std::string nameOf(const NameTable<E>& names, E value) {
  for (const auto& [name, v] : names)
    if (v == value) return name;
  return {};
}

/// Looks a name up (exact match); nullptr when unknown.
template <class E>
const E* findName(const NameTable<E>& names, std::string_view name) {
  for (const auto& [n, v] : names)
    if (n == name) return &v;
  return nullptr;
}

/// An option whose value is one of `names`, parsed into `target` at parse time; an unknown
/// name is refused: "--method: unknown value 'x' (havran | standard | median-cut)".
template <class E>
CLI::Option* addEnumOption(CLI::App& app, const std::string& flags, E& target, NameTable<E> names,
                           const std::string& help) {
  const std::string choices = joinNames(names);
  CLI::Option* opt = app.add_option_function<std::string>(
      flags,
      [&target, names](const std::string& s) {
        if (const E* v = findName(names, s)) target = *v;
      },
      help);
  opt->check(CLI::Validator(
      [names, choices](std::string& s) -> std::string {
        if (findName(names, s)) return {};
        return "unknown value '" + s + "' (" + choices + ")";
      },
      "", "enum"));
  opt->type_name(choices.size() < 48 ? "{" + joinNames(names, "|") + "}" : "NAME");
  opt->default_str(nameOf(names, target));
  return opt;
}

/// The same for a list ("--methods havran,standard"): every name checked, in order.
template <class E>
CLI::Option* addEnumListOption(CLI::App& app, const std::string& flags, std::vector<E>& target,
                               NameTable<E> names, const std::string& help) {
  const std::string choices = joinNames(names);
  CLI::Option* opt = app.add_option_function<std::vector<std::string>>(
      flags,
      [&target, names](const std::vector<std::string>& list) {
        target.clear();
        for (const std::string& s : list)
          if (const E* v = findName(names, s)) target.push_back(*v);
      },
      help);
  opt->delimiter(',');
  opt->check(CLI::Validator(
      [names, choices](std::string& s) -> std::string {
        if (findName(names, s)) return {};
        return "unknown value '" + s + "' (" + choices + ")";
      },
      "", "enum"));
  opt->type_name("NAME,...");
  std::string def;
  for (E v : target) def += (def.empty() ? "" : ",") + nameOf(names, v);
  opt->default_str(def);
  return opt;
}

/// A table from an enum's values and its library's name function (e.g. ls::animationName): the
/// names are the library's, written once.
template <class E, class NameFn>
NameTable<E> tableOf(std::initializer_list<E> values, NameFn name) {
  NameTable<E> t;
  for (E v : values) t.emplace_back(std::string(name(v)), v);
  return t;
}

/// For an option that stays a string in its library (e.g. a source's animation name): refuses,
/// at parse time, a name `known` does not accept, listing `choices`.
template <class KnownFn>
CLI::Validator nameCheck(KnownFn known, std::string choices) {
  return CLI::Validator(
      [known, choices](std::string& s) -> std::string {
        if (known(s)) return {};
        return "unknown value '" + s + "' (" + choices + ")";
      },
      "", "name");
}

/// A number in [lo, hi], checked on the text before conversion: "abc", "-5" for an unsigned
/// count, "99999" for a port are refused with "must be a number in [lo, hi]".
CLI::Validator inRange(double lo, double hi);
/// An integer in [lo, hi] (refuses "2.5" as well).
CLI::Validator integerIn(std::int64_t lo, std::int64_t hi);

/// Counts: a light count N >= 1 (the vocabulary: "all" is the option left out).
inline constexpr std::int64_t kMaxLightsOption = 1 << 20;
inline CLI::Validator lightCount() { return integerIn(1, kMaxLightsOption); }

}  // namespace ls::cli
