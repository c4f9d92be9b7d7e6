#include "ls/net/topic.h"

#include <charconv>

#include "ls/wire/frame.h"

namespace ls::net {

// The names themselves are the wire format's (frame.h): one definition of the topic scheme.
std::string streamPrefix(std::string_view stream) { return wire::topicForStream(stream); }
std::string layerTopic(std::string_view stream, int layer) {
  return wire::topicForLayer(stream, layer);
}
std::string infoTopic(std::string_view stream) { return wire::topicForInfo(stream); }
std::string heartbeatTopic(std::string_view stream) { return wire::topicForHeartbeat(stream); }
std::string statsTopic(std::string_view stream) { return wire::topicForStats(stream); }

TopicParts parseTopic(std::string_view topic) {
  TopicParts parts;
  constexpr std::string_view kVersion = "ls1/";
  if (!topic.starts_with(kVersion) || !topic.ends_with('/')) return parts;
  topic.remove_prefix(kVersion.size());
  const std::size_t slash = topic.find('/');
  if (slash == 0 || slash == std::string_view::npos) return parts;
  const std::string_view stream = topic.substr(0, slash);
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

}  // namespace ls::net
