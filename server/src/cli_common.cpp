#include "cli_common.h"

#include <charconv>

namespace ls::cli {

std::atomic<bool>& stopRequested() {
  static std::atomic<bool> flag{false};
  return flag;
}

Size2 parseSize(const std::string& text) {
  const auto x = text.find_first_of("xX");
  Size2 s;
  if (x == std::string::npos) throw UserError("size '" + text + "' is not WxH (e.g. 360x90)");
  const char* b = text.data();
  const auto r1 = std::from_chars(b, b + x, s.width);
  const auto r2 = std::from_chars(b + x + 1, b + text.size(), s.height);
  if (r1.ec != std::errc() || r1.ptr != b + x || r2.ec != std::errc() ||
      r2.ptr != b + text.size() || s.width < 1 || s.height < 1 || s.width > 16384 ||
      s.height > 16384) {
    throw UserError("size '" + text + "' is not WxH with 1 <= W, H <= 16384");
  }
  return s;
}

Method methodFromName(const std::string& name) {
  if (auto m = parseMethod(name)) return *m;
  throw UserError("unknown method '" + name + "' (havran, standard, median-cut)");
}

Pattern patternFromName(const std::string& name) {
  if (auto p = parsePattern(name)) return *p;
  throw UserError("unknown pattern '" + name + "' (halton, halton-relaxed, sobol)");
}

FilterKind filterFromName(const std::string& name, double fps) {
  if (name == "fir") return kindFor(fps);
  if (name == "iir") return FilterKind::Iir;
  if (name == "none") return FilterKind::None;
  throw UserError("unknown filter '" + name + "' (fir, iir, none)");
}

}  // namespace ls::cli
