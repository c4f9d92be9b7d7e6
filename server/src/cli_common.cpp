#include "cli_common.h"

namespace ls::cli {

std::atomic<bool>& stopRequested() {
  static std::atomic<bool> flag{false};
  return flag;
}

Size2 parseSize(const std::string& text) {
  Result<PolarSize> s = parsePolarSize(text);
  if (!s) throw UserError(s.error());
  return s.value();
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
