#pragma once
// Topic strings of the lightstream wire: every message is two frames [topic, payload].
// Topics end in '/', so a prefix subscription to layer 1 ("ls1/s/layer/1/") never matches
// layer 10 ("ls1/s/layer/10/"), and "ls1/s/" covers the whole stream.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace ls::net {

/// What a topic carries.
enum class TopicKind { kLayer, kInfo, kHeartbeat, kStats, kOther };

/// "ls1/<stream>/" : every topic of one stream.
std::string streamPrefix(std::string_view stream);
/// "ls1/<stream>/layer/<k>/" : the k-th progressive layer of each frame.
std::string layerTopic(std::string_view stream, int layer);
/// "ls1/<stream>/info/" : StreamInfo.
std::string infoTopic(std::string_view stream);
/// "ls1/<stream>/hb/" : heartbeats.
std::string heartbeatTopic(std::string_view stream);
/// "ls1/<stream>/stats/" : server statistics.
std::string statsTopic(std::string_view stream);

/// A parsed topic; kind kOther (and layer nullopt) for anything that is not "ls1/<s>/<kind>/".
struct TopicParts {
  TopicKind kind = TopicKind::kOther;
  std::string stream;
  std::optional<int> layer;  ///< set for kLayer
};
TopicParts parseTopic(std::string_view topic);

/// Sticky topics keep a last value on the publisher (info and layers): a late joiner gets it.
bool isSticky(std::string_view topic);

}  // namespace ls::net
