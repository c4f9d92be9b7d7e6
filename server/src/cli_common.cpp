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


}  // namespace ls::cli
