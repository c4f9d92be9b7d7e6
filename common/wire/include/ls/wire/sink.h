#pragma once
// MessageSink: where the messages of a stream go. A message is (topic, payload bytes, log time);
// the topic scheme is topic.h's. The ZeroMQ Publisher is a sink, so are a recorder and the
// in-memory sink of the tests; TeeSink writes the same messages to several of them, so a frame is
// encoded once whoever takes it.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ls::wire {

class MessageSink {
 public:
  virtual ~MessageSink() = default;
  /// Takes one message. `logTimeNs`: when it was written, on the writer's monotonic clock.
  /// False: the sink could not take it (it was dropped; the sink counts and says why).
  virtual bool write(std::string_view topic, std::span<const std::uint8_t> payload,
                     std::uint64_t logTimeNs) = 0;
  /// Whether a message on `topic` would reach anyone now: a writer need not compute what no
  /// sink wants (the stream server computes only the lists someone takes). True unless the sink
  /// knows better (a recorder keeps everything; a publisher answers from its subscriptions).
  virtual bool wants(std::string_view /*topic*/) const { return true; }
  /// The stream stops carrying `topic` for now (a level no one takes): a sink that keeps last
  /// values drops that topic's, so a late joiner is never handed a stale one.
  virtual void forget(std::string_view /*topic*/) {}
};

/// Keeps every message in order (tests, tools).
class MemorySink final : public MessageSink {
 public:
  struct Message {
    std::string topic;
    std::string payload;
    std::uint64_t logTimeNs = 0;
  };
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t logTimeNs) override;
  std::vector<Message> messages;
};

/// Writes every message to each of its sinks, in the order they were added; true only if every
/// sink took it. The sinks must outlive the tee.
class TeeSink final : public MessageSink {
 public:
  void add(MessageSink& sink) { sinks_.push_back(&sink); }
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t logTimeNs) override;
  /// True if any of its sinks wants it.
  bool wants(std::string_view topic) const override;
  void forget(std::string_view topic) override;

 private:
  std::vector<MessageSink*> sinks_;
};

/// A string's bytes as the span sinks take.
inline std::span<const std::uint8_t> bytesOf(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

}  // namespace ls::wire
