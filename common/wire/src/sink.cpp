#include "ls/wire/sink.h"

namespace ls::wire {

bool MemorySink::write(std::string_view topic, std::span<const std::uint8_t> payload,
                       std::uint64_t logTimeNs) {
  messages.push_back({std::string(topic),
                      std::string(reinterpret_cast<const char*>(payload.data()), payload.size()),
                      logTimeNs});
  return true;
}

bool TeeSink::write(std::string_view topic, std::span<const std::uint8_t> payload,
                    std::uint64_t logTimeNs) {
  bool all = true;
  for (MessageSink* sink : sinks_) all = sink->write(topic, payload, logTimeNs) && all;
  return all;
}

bool TeeSink::wants(std::string_view topic) const {
  for (const MessageSink* sink : sinks_)
    if (sink->wants(topic)) return true;
  return false;
}

void TeeSink::forget(std::string_view topic) {
  for (MessageSink* sink : sinks_) sink->forget(topic);
}

}  // namespace ls::wire
