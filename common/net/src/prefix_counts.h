#pragma once
// Private: distinct subscription prefixes admitted by an XPUB socket in manual mode, counted so
// that a cap can be enforced. libzmq reports an unsubscription when a peer cancels one, and once
// per prefix when the last peer holding it leaves; a prefix is forgotten when its count reaches
// zero or on that last report. Counts can only be too high (a peer that subscribes twice and
// cancels once), so the cap errs on the side of refusing.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>

namespace ls::net::detail {

class PrefixCounts {
 public:
  /// Counts `prefix`; false (nothing counted) if it is new and `cap` distinct ones are held.
  bool admit(std::string_view prefix, std::size_t cap) {
    auto it = counts_.find(prefix);
    if (it == counts_.end()) {
      if (counts_.size() >= cap) return false;
      it = counts_.emplace(std::string(prefix), 0).first;
    }
    ++it->second;
    return true;
  }
  void release(std::string_view prefix) {
    auto it = counts_.find(prefix);
    if (it != counts_.end() && --it->second == 0) counts_.erase(it);
  }
  std::size_t size() const { return counts_.size(); }
  /// True if a counted prefix is a prefix of `topic`.
  bool covers(std::string_view topic) const {
    for (const auto& entry : counts_)
      if (topic.starts_with(entry.first)) return true;
    return false;
  }

 private:
  std::map<std::string, std::uint64_t, std::less<>> counts_;
};

}  // namespace ls::net::detail
