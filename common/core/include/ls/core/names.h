#pragma once
// Name tables of the enum-like options: one table per enum, defined beside the enum
// (methodNames() in warp.h, patternNames() in pattern.h, ...). The table is the one source of
// an enum's names: its name function, its parser, the command line's transformer
// (server/src/processing_cli.h) and the error that lists the choices all read it.
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace ls {

template <class E>
struct NamedValue {
  std::string_view name;
  E value;
};

/// The names of an enum's values, in the order help texts list them.
template <class E>
using NameTable = std::span<const NamedValue<E>>;

/// The value named `name` (exact, case-sensitive), or nullopt.
template <class E>
std::optional<E> valueNamed(NameTable<E> table, std::string_view name) {
  for (const NamedValue<E>& n : table)
    if (n.name == name) return n.value;
  return std::nullopt;
}

/// The name of `value` (the first entry that has it), or `fallback` when the table lacks it.
template <class E>
std::string_view nameOf(NameTable<E> table, E value, std::string_view fallback = "unknown") {
  for (const NamedValue<E>& n : table)
    if (n.value == value) return n.name;
  return fallback;
}

/// "a, b, c": the choices, for an error message or a help text.
template <class E>
std::string joinNames(NameTable<E> table, std::string_view separator = ", ") {
  std::string s;
  for (const NamedValue<E>& n : table) {
    if (!s.empty()) s += separator;
    s += n.name;
  }
  return s;
}

}  // namespace ls
