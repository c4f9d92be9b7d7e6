#pragma once
// The one topic scheme of the lightstream wire. Every message is [topic, payload]; topics end in
// '/', so a prefix subscription to layer 1 ("ls1/s/layer/1/") never matches layer 10
// ("ls1/s/layer/10/"), and "ls1/s/" covers the whole stream. Light levels (complete lists of
// one light count each, schema 1.2) have topics "ls1/<id>/level/<k>/" by the same rule: a
// subscription to level 1 matches neither level 10 nor any layer, so a client that takes one
// level receives no byte of the others. The publisher, subscriber, relay,
// recorder and receiver all name and parse topics through these functions.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace ls::wire {

/// The longest topic of the scheme: "ls1/" + a 128-byte stream id + "/layer/" (or "/level/") +
/// 10 digits + "/".
inline constexpr std::size_t kMaxTopicBytes = 4 + 128 + 7 + 10 + 1;

/// "ls1/<id>/": every topic of one stream.
std::string topicForStream(std::string_view streamId);
/// "ls1/<id>/layer/<k>/": the k-th progressive layer of each frame.
std::string topicForLayer(std::string_view streamId, int layer);
/// "ls1/<id>/level/<k>/": the complete list of light level k (n_k = layerBoundaries(N)[k]).
std::string topicForLevel(std::string_view streamId, int level);
/// "ls1/<id>/info/": StreamInfo.
std::string topicForInfo(std::string_view streamId);
/// "ls1/<id>/hb/": heartbeats.
std::string topicForHeartbeat(std::string_view streamId);
/// "ls1/<id>/stats/": the server's Stats messages.
std::string topicForStats(std::string_view streamId);
/// "ls1/<id>/backdrop/": the environment image (schema 1.5, environment.h), sticky.
std::string topicForBackdrop(std::string_view streamId);
/// True for a usable stream id ([A-Za-z0-9_.-], 1..kMaxStreamIdBytes of frame.h: 128).
bool validStreamId(std::string_view streamId);

/// What a topic carries.
enum class TopicKind { kLayer, kLevel, kInfo, kHeartbeat, kStats, kBackdrop, kOther };

/// A parsed topic; kind kOther (and layer, level nullopt) for anything that is not "ls1/<s>/<kind>/"
/// with a valid stream id.
struct TopicParts {
  TopicKind kind = TopicKind::kOther;
  std::string stream;
  std::optional<int> layer;  ///< set for kLayer
  std::optional<int> level;  ///< set for kLevel
};
TopicParts parseTopic(std::string_view topic);

/// True if `prefix` can match a topic of stream `streamId`: a prefix of "ls1/<id>/" (the
/// empty prefix included), or "ls1/<id>/" followed by a prefix of "info/", "hb/", "stats/",
/// "backdrop/", "layer/<k>/" or "level/<k>/" with k of at most two digits. There are a few hundred such prefixes per stream,
/// so a publisher that admits only these holds a bounded set of subscriptions whatever its
/// peers send; anything else could never match a message of the stream.
bool subscriptionCanMatch(std::string_view prefix, std::string_view streamId);
/// The same for any valid stream id (a relay, which does not know its streams).
bool subscriptionCanMatchAny(std::string_view prefix);

/// Sticky topics keep a last value on the publisher (info, layers, levels, backdrop): a late
/// joiner gets it.
bool isSticky(std::string_view topic);

}  // namespace ls::wire
