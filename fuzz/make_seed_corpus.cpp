// Writes the seed corpus of the decode fuzzer: every layer of valid frames of both encodings
// and several sizes, plus a StreamInfo and a Heartbeat. Usage: make_seed_corpus DIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "ls/wire/frame.h"

namespace {

// A deterministic list: n lights on a spiral, equal luminance or spread over decades.
ls::LightSet spiral(std::size_t n, bool equal) {
  ls::LightSet s;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) + 0.5;
    const double z = 1.0 - t / static_cast<double>(n);
    const double r = std::sqrt(1.0 - z * z);
    const double phi = 2.399963229728653 * t;
    const glm::vec3 d(static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)),
                      static_cast<float>(z));
    const double y = equal ? 0.01 : std::pow(10.0, -4.0 * static_cast<double>(i % 9) / 8.0);
    const glm::vec3 c(static_cast<float>(y * (1.0 + 0.3 * std::cos(phi))), static_cast<float>(y),
                      static_cast<float>(y * (1.0 + 0.3 * std::sin(phi))));
    s.push(d, c);
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seed_corpus DIR\n");
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);
  int files = 0;
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    ++files;
  };
  for (const bool equal : {true, false})
    for (const std::size_t n : {0u, 3u, 8u, 30u, 100u}) {
      ls::wire::FrameMeta meta;
      meta.streamId = "cam0";
      meta.sequence = n;
      meta.fps = 30.0f;
      meta.filter = "fir";
      auto layers = ls::wire::encodeFrame(spiral(n, equal), meta);
      if (!layers.ok()) {
        std::fprintf(stderr, "%s\n", layers.error().c_str());
        return 1;
      }
      for (const auto& l : layers.value())
        write(std::string(equal ? "eq" : "uneq") + "_n" + std::to_string(n) + "_layer" +
                  std::to_string(l.layer) + ".bin",
              l.bytes);
    }
  ls::wire::StreamInfoData info;
  info.streamId = "cam0";
  info.source = "synth:park";
  info.lightCount = 100;
  info.layerBoundaries = ls::wire::layerBoundaries(100);
  write("info.bin", ls::wire::encodeStreamInfo(info));
  write("heartbeat.bin", ls::wire::encodeHeartbeat({"cam0", 5, 1000}));
  std::printf("wrote %d seeds to %s\n", files, dir.c_str());
  return 0;
}
