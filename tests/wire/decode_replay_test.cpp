// The fuzzer's short run for CI, without libFuzzer: the seed corpus (fuzz/corpus) and freshly
// encoded frames, plus 100 000 deterministic mutations of them, through decodeLayer. Every
// accepted message must satisfy the invariants the fuzzer checks; nothing may crash.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../fuzz/decode_invariants.h"
#include "core/warp_test_maps.h"
#include "ls/core/frame_processor.h"
#include "ls/core/lights.h"
#include "ls/wire/assembler.h"
#include "ls/wire/frame.h"

#include "wire/cell_levels.h"

namespace ls::wire {
namespace {

std::vector<std::string> corpusFiles() {
  std::vector<std::string> out;
  const std::filesystem::path dir = std::filesystem::path(LS_DATA_DIR) / ".." / "fuzz" / "corpus";
  if (!std::filesystem::is_directory(dir)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    out.push_back(ss.str());
  }
  return out;
}

std::vector<std::string> seeds() {
  std::vector<std::string> out = corpusFiles();
  for (const Method method : {Method::Havran, Method::MedianCut})
    for (const std::size_t n : {0u, 9u, 80u}) {
      SampleOptions opt;
      opt.count = n;
      opt.method = method;
      FrameMeta meta;
      meta.streamId = "replay";
      auto enc = encodeFrame(sampleLights(testmaps::sunSky(1.0, 0.5, 0.05, 3000.0), opt).lights, meta);
      EXPECT_TRUE(enc.ok());
      for (const EncodedLayer& l : enc.value()) out.push_back(l.bytes);
    }
  // Schema 1.2: cell-weighted light levels (complete lists) and layers with the SH ambient
  const FrameProcessorOptions po = ls::test::cellLevelOptions(80);
  FrameProcessor proc(po);
  const FrameLights& f = proc.process(testmaps::sunSky(1.0, 0.5, 0.05, 3000.0), 0);
  FrameMeta meta;
  meta.streamId = "replay";
  meta.sh = f.sh;
  for (std::size_t k = 0; k < f.levels.size(); ++k) {
    auto enc = encodeLevel(f.levels[k].lights, static_cast<int>(k), 80, 0.01f, meta);
    EXPECT_TRUE(enc.ok());
    out.push_back(enc->bytes);
  }
  auto layers = encodeFrame(f.lights, meta);
  EXPECT_TRUE(layers.ok());
  for (const EncodedLayer& l : layers.value()) out.push_back(l.bytes);
  return out;
}

// One random edit of the kinds libFuzzer makes: bit flip, interesting byte, insert, erase,
// truncate, duplicate a chunk, splice with another seed.
std::string mutate(std::string s, const std::vector<std::string>& pool, std::mt19937_64& rng) {
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    const std::size_t pos = s.empty() ? 0 : rng() % s.size();
    switch (rng() % 7) {
      case 0:
        if (!s.empty()) s[pos] = static_cast<char>(s[pos] ^ (1 << (rng() % 8)));
        break;
      case 1: {
        static const unsigned char kInteresting[] = {0x00, 0x01, 0x7f, 0x80, 0xff, 0xfe, 0x08, 0x10};
        if (!s.empty()) s[pos] = static_cast<char>(kInteresting[rng() % sizeof kInteresting]);
        break;
      }
      case 2:
        s.insert(pos, 1, static_cast<char>(rng()));
        break;
      case 3:
        if (!s.empty()) s.erase(pos, 1 + rng() % 8);
        break;
      case 4:
        s.resize(pos);
        break;
      case 5:
        if (!s.empty()) s.insert(pos, s.substr(rng() % s.size(), 1 + rng() % 16));
        break;
      default: {
        const std::string& other = pool[rng() % pool.size()];
        if (!other.empty()) s = s.substr(0, pos) + other.substr(rng() % other.size());
        break;
      }
    }
  }
  return s;
}

TEST(DecodeReplay, CorpusAndMutationsNeverBreakInvariants) {
  const std::vector<std::string> pool = seeds();
  ASSERT_GT(pool.size(), 10u);
  std::printf("seeds: %zu (%zu from fuzz/corpus)\n", pool.size(), corpusFiles().size());
  FrameAssembler assembler;
  std::size_t accepted = 0, rejected = 0;
  auto run = [&](const std::string& bytes) {
    auto d = decodeLayer(bytes);
    if (!d.ok()) {
      ++rejected;
      ASSERT_FALSE(d.error().empty());
      return;
    }
    ++accepted;
    const std::string problem = decodedLayerProblem(d.value());
    ASSERT_TRUE(problem.empty()) << problem;
    if (assembler.add(std::move(d).value()) == FrameAssembler::AddResult::Stale) assembler.reset();
    if (auto f = assembler.frame()) {
      for (const glm::vec3& c : f->lights.rgb) ASSERT_TRUE(std::isfinite(c.x + c.y + c.z));
    }
  };
  for (const std::string& s : pool) run(s);
  std::mt19937_64 rng(20261212);
  constexpr int kMutations = 100'000;
  for (int i = 0; i < kMutations; ++i) {
    run(mutate(pool[rng() % pool.size()], pool, rng));
    if (HasFatalFailure()) return;
  }
  std::printf("replayed %zu seeds + %d mutations: %zu accepted, %zu rejected\n", pool.size(),
              kMutations, accepted, rejected);
  EXPECT_GT(rejected, 0u);
  EXPECT_GT(accepted, pool.size());  // some mutations (e.g. in metadata) stay valid
}

}  // namespace
}  // namespace ls::wire
