#include "ls/wire/topic.h"

#include <algorithm>
#include <charconv>

#include "ls/wire/frame.h"

namespace ls::wire {

std::string topicForStream(std::string_view id) { return "ls1/" + std::string(id) + "/"; }
std::string topicForLayer(std::string_view id, int layer) {
  return topicForStream(id) + "layer/" + std::to_string(layer) + "/";
}
std::string topicForInfo(std::string_view id) { return topicForStream(id) + "info/"; }
std::string topicForHeartbeat(std::string_view id) { return topicForStream(id) + "hb/"; }
std::string topicForStats(std::string_view id) { return topicForStream(id) + "stats/"; }

bool validStreamId(std::string_view id) {
  if (id.empty() || id.size() > kMaxStreamIdBytes) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '.' || c == '-';
  });
}

TopicParts parseTopic(std::string_view topic) {
  TopicParts parts;
  constexpr std::string_view kVersion = "ls1/";
  if (!topic.starts_with(kVersion) || !topic.ends_with('/')) return parts;
  topic.remove_prefix(kVersion.size());
  const std::size_t slash = topic.find('/');
  if (slash == 0 || slash == std::string_view::npos) return parts;
  const std::string_view stream = topic.substr(0, slash);
  if (!validStreamId(stream)) return parts;
  const std::string_view rest = topic.substr(slash + 1);
  TopicKind kind = TopicKind::kOther;
  if (rest == "info/") {
    kind = TopicKind::kInfo;
  } else if (rest == "hb/") {
    kind = TopicKind::kHeartbeat;
  } else if (rest == "stats/") {
    kind = TopicKind::kStats;
  } else if (rest.starts_with("layer/")) {
    // "layer/<k>/": k decimal, nothing else.
    const std::string_view digits = rest.substr(6, rest.size() - 7);
    int layer = -1;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), layer);
    if (digits.empty() || ec != std::errc() || end != digits.data() + digits.size() || layer < 0)
      return parts;
    parts.layer = layer;
    kind = TopicKind::kLayer;
  } else {
    return parts;
  }
  parts.kind = kind;
  parts.stream = std::string(stream);
  return parts;
}

bool isSticky(std::string_view topic) {
  const TopicKind kind = parseTopic(topic).kind;
  return kind == TopicKind::kInfo || kind == TopicKind::kLayer;
}

}  // namespace ls::wire
