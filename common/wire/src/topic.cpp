#include "ls/wire/topic.h"

#include <algorithm>
#include <charconv>

#include "ls/wire/frame.h"

namespace ls::wire {

std::string topicForStream(std::string_view id) { return "ls1/" + std::string(id) + "/"; }
std::string topicForLayer(std::string_view id, int layer) {
  return topicForStream(id) + "layer/" + std::to_string(layer) + "/";
}
std::string topicForLevel(std::string_view id, int level) {
  return topicForStream(id) + "level/" + std::to_string(level) + "/";
}
std::string topicForInfo(std::string_view id) { return topicForStream(id) + "info/"; }
std::string topicForHeartbeat(std::string_view id) { return topicForStream(id) + "hb/"; }
std::string topicForStats(std::string_view id) { return topicForStream(id) + "stats/"; }
std::string topicForBackdrop(std::string_view id) { return topicForStream(id) + "backdrop/"; }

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
  } else if (rest == "backdrop/") {
    kind = TopicKind::kBackdrop;
  } else if (rest.starts_with("layer/") || rest.starts_with("level/")) {
    // "layer/<k>/" or "level/<k>/": k decimal, nothing else.
    const std::string_view digits = rest.substr(6, rest.size() - 7);
    int index = -1;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
    if (digits.empty() || ec != std::errc() || end != digits.data() + digits.size() || index < 0)
      return parts;
    if (rest.starts_with("layer/")) {
      parts.layer = index;
      kind = TopicKind::kLayer;
    } else {
      parts.level = index;
      kind = TopicKind::kLevel;
    }
  } else {
    return parts;
  }
  parts.kind = kind;
  parts.stream = std::string(stream);
  return parts;
}

namespace {

bool streamChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
         c == '_' || c == '.' || c == '-';
}

// `rest` (after "ls1/<id>/") is a prefix of "info/", "hb/", "stats/", "backdrop/", "layer/<k>/" or
// "level/<k>/", k < 100.
bool kindPrefix(std::string_view rest) {
  for (std::string_view kind : {"info/", "hb/", "stats/", "backdrop/", "layer/", "level/"})
    if (kind.starts_with(rest)) return true;
  if (!rest.starts_with("layer/") && !rest.starts_with("level/")) return false;
  rest.remove_prefix(6);
  std::size_t digits = 0;
  while (digits < rest.size() && rest[digits] >= '0' && rest[digits] <= '9') ++digits;
  if (digits == 0 || digits > 2) return false;
  rest.remove_prefix(digits);
  return rest.empty() || rest == "/";
}

}  // namespace

static_assert(kMaxTopicBytes == 4 + kMaxStreamIdBytes + 7 + 10 + 1);

bool subscriptionCanMatch(std::string_view prefix, std::string_view streamId) {
  const std::string stream = topicForStream(streamId);
  if (std::string_view(stream).starts_with(prefix)) return true;
  if (!prefix.starts_with(stream)) return false;
  return kindPrefix(prefix.substr(stream.size()));
}

bool subscriptionCanMatchAny(std::string_view prefix) {
  constexpr std::string_view kVersion = "ls1/";
  if (kVersion.starts_with(prefix)) return true;
  if (!prefix.starts_with(kVersion)) return false;
  prefix.remove_prefix(kVersion.size());
  const std::size_t slash = prefix.find('/');
  const std::string_view id = prefix.substr(0, slash);
  if (id.size() > kMaxStreamIdBytes || !std::all_of(id.begin(), id.end(), streamChar))
    return false;
  if (slash == std::string_view::npos) return true;
  if (id.empty()) return false;
  return kindPrefix(prefix.substr(slash + 1));
}

bool isSticky(std::string_view topic) {
  const TopicKind kind = parseTopic(topic).kind;
  return kind == TopicKind::kInfo || kind == TopicKind::kLayer || kind == TopicKind::kLevel ||
         kind == TopicKind::kBackdrop;
}

}  // namespace ls::wire
