#pragma once
// A synthetic take for the recording tests: a StreamWriter writes frames through a tee into a
// MemorySink (what was sent) and an McapWriter (what was recorded), on a fake clock.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <stdlib.h>

#include <gtest/gtest.h>

#include "ls/core/mapping.h"
#include "ls/record/mcap.h"
#include "ls/wire/stream_writer.h"

namespace ls::record::test {

inline std::filesystem::path tempDir() {
  static const std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "ls-record-XXXXXX").string();
    const char* made = ::mkdtemp(tmpl.data());
    return std::filesystem::path(made ? made : "/tmp");
  }();
  return dir;
}

inline LightSet lightsOf(std::size_t n, float power) {
  LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    s.push(glm::vec3(squareToUniformHemisphere({u, std::fmod(u * 7.31 + power, 1.0)})),
           power * glm::vec3(0.5f, 1.0f, 0.25f));
  }
  return s;
}

struct Take {
  wire::MemorySink sent;
  std::uint64_t frames = 0;
};

/// Writes `frames` frames of `lights` lights at 30 Hz of fake time into `sink` (and `sent`).
inline void writeFrames(wire::MessageSink& sink, Take& take, std::uint64_t frames,
                        std::size_t lights, std::uint64_t& clockNs,
                        const std::string& stream = "rec") {
  wire::TeeSink tee;
  tee.add(take.sent);
  tee.add(sink);
  wire::StreamWriterOptions o;
  o.info.streamId = stream;
  o.info.fps = 30.0f;
  o.info.method = "havran";
  o.info.wallClockOffsetNs = 42;
  o.clock = [&clockNs] { return clockNs; };
  wire::StreamWriter w(tee, o);
  for (std::uint64_t f = 0; f < frames; ++f) {
    ASSERT_TRUE(w.writeFrame(lightsOf(lights, 1.0f + 0.01f * static_cast<float>(f % 50)),
                             clockNs - 5'000'000).ok());
    if (f % 30 == 29) {
      wire::StatsData st;
      st.fps = 30.0f;
      (void)w.writeStats(st);
    }
    clockNs += 33'333'333;
    ++take.frames;
  }
}

/// A closed take at `path`.
inline Take makeTake(const std::filesystem::path& path, McapWriterOptions options,
                     std::uint64_t frames, std::size_t lights) {
  Take take;
  Result<std::unique_ptr<McapWriter>> w = McapWriter::open(path, options);
  EXPECT_TRUE(w.ok()) << (w.ok() ? "" : w.error());
  if (!w) return take;
  std::uint64_t clock = 1'000'000'000;
  writeFrames(*w.value(), take, frames, lights, clock);
  Status st = w.value()->close();
  EXPECT_TRUE(st.ok()) << st.error();
  return take;
}

struct ReadBack {
  std::vector<wire::MemorySink::Message> messages;
  std::vector<std::uint64_t> publishTimes;
  McapReadResult result;
};

inline ReadBack readAll(const std::filesystem::path& path, McapReadOptions options = {}) {
  ReadBack rb;
  Result<std::unique_ptr<McapReader>> r = McapReader::open(path);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error());
  if (!r) return rb;
  rb.result = r.value()->read(
      [&](const McapMessageView& m) {
        rb.messages.push_back({m.channel->topic,
                               std::string(reinterpret_cast<const char*>(m.data.data()),
                                           m.data.size()),
                               m.logTimeNs});
        rb.publishTimes.push_back(m.publishTimeNs);
        return true;
      },
      options);
  return rb;
}

inline std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
inline void writeFile(const std::filesystem::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace ls::record::test
