#pragma once
// Small helpers for one-line messages, shared by ls_io and the capture layer.
#include <cstdio>
#include <string>
#include <string_view>

namespace ls::text {

/// The first line of a (library's) message, without trailing CR or blanks: errors stay one line.
inline std::string firstLine(std::string_view s) {
  std::string line(s.substr(0, s.find('\n')));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  return line;
}

/// A number as %g (six significant digits, no trailing zeros): "1000", "0.25", "1.5e+08".
inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace ls::text
