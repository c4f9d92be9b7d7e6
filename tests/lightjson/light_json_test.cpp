// Light-list JSON (common/lightjson/src/light_json.cpp): bit-exact round trips, validation, errors.
#include "ls/lightjson/light_json.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace ls {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool sameBits(const glm::vec3& a, const glm::vec3& b) {
  for (int k = 0; k < 3; ++k) {
    if (std::bit_cast<std::uint32_t>(a[k]) != std::bit_cast<std::uint32_t>(b[k])) return false;
  }
  return true;
}

/// Random lights whose rgb are arbitrary finite non-negative float bit patterns (denormals to
/// 3.4e38), plus hand-picked awkward values.
LightSet awkwardLights(std::uint64_t seed, int n) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::uint32_t> bits(0, 0x7F7FFFFFu);  // sign 0, exponent < 255
  std::normal_distribution<float> N(0.0f, 1.0f);
  LightSet set;
  for (int i = 0; i < n; ++i) {
    glm::vec3 d(N(rng), N(rng), std::abs(N(rng)) + 1e-3f);
    d = glm::normalize(d);
    set.push(d, {std::bit_cast<float>(bits(rng)), std::bit_cast<float>(bits(rng)),
                 std::bit_cast<float>(bits(rng))});
  }
  const float denormMin = std::numeric_limits<float>::denorm_min();
  const float maxF = std::numeric_limits<float>::max();
  set.push({-0.0f, 0.0f, 1.0f}, {0.0f, -0.0f, denormMin});
  set.push({denormMin, -denormMin, 1.0f}, {maxF, 1e-38f, 0.1f});
  set.push({1.0f, 0.0f, 0.0f}, {16777217.0f, 123456789.0f, 1e30f});
  set.push({0.0f, -1.0f, 0.0f}, {std::numeric_limits<float>::min(), 1.0f / 3.0f, 2.5e-42f});
  return set;
}

void expectSameSet(const LightSet& a, const LightSet& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(sameBits(a.direction[i], b.direction[i])) << "direction " << i;
    EXPECT_TRUE(sameBits(a.rgb[i], b.rgb[i]))
        << "rgb " << i << ": " << a.rgb[i].x << " " << a.rgb[i].y << " " << a.rgb[i].z;
  }
}

TEST(LightJson, FrameRoundTripIsBitExact) {
  const LightSet set = awkwardLights(1, 3000);
  const Result<std::string> text = lightsToJson(set);
  ASSERT_TRUE(text.ok()) << text.error();
  const Result<LightSet> back = parseLightsJson(text.value());
  ASSERT_TRUE(back.ok()) << back.error();
  expectSameSet(set, back.value());
}

TEST(LightJson, NumbersAreShortest) {
  LightSet set;
  set.push({0.0f, 0.0f, 1.0f}, {0.1f, 1.0f, 3e38f});
  const Result<std::string> text = lightsToJson(set);
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("\"direction\": [0, 0, 1]"), std::string::npos) << text.value();
  EXPECT_NE(text->find("\"rgb\": [0.1, 1, 3e+38]"), std::string::npos) << text.value();
  // A standard (double) JSON reader sees the same structure.
  const nlohmann::json j = nlohmann::json::parse(text.value());
  EXPECT_EQ(j["lights"].size(), 1u);
  EXPECT_EQ(j["lights"][0]["rgb"][0].get<float>(), 0.1f);
}

TEST(LightJson, EmptyListsRoundTrip) {
  const Result<std::string> text = lightsToJson(LightSet{});
  ASSERT_TRUE(text.ok());
  const Result<LightSet> back = parseLightsJson(text.value());
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_TRUE(back->empty());
  const Result<std::string> seq = sequenceToJson({});
  ASSERT_TRUE(seq.ok());
  const Result<std::vector<LightFrame>> frames = parseSequenceJson(seq.value());
  ASSERT_TRUE(frames.ok()) << frames.error();
  EXPECT_TRUE(frames->empty());
}

TEST(LightJson, SequenceRoundTripWithMeta) {
  std::vector<LightFrame> frames;
  frames.push_back({0, awkwardLights(2, 50)});
  frames.push_back({7, LightSet{}});
  frames.push_back({std::numeric_limits<std::uint64_t>::max(), awkwardLights(3, 20)});
  JsonMeta meta;
  meta.set("source", std::string("park \"exr\"\n\\"))
      .set("exposure", 0.1)
      .set("lights", std::int64_t{-3})
      .set("filtered", true);
  const Result<std::string> text = sequenceToJson(frames, &meta);
  ASSERT_TRUE(text.ok()) << text.error();
  const Result<std::vector<LightFrame>> back = parseSequenceJson(text.value());
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->size(), 3u);
  for (std::size_t f = 0; f < 3; ++f) {
    EXPECT_EQ(back.value()[f].index, frames[f].index);
    expectSameSet(frames[f].lights, back.value()[f].lights);
  }
  // The meta object is there, escaped properly, as a standard reader sees it.
  const nlohmann::json j = nlohmann::json::parse(text.value());
  EXPECT_EQ(j["meta"]["source"], "park \"exr\"\n\\");
  EXPECT_EQ(j["meta"]["exposure"].get<double>(), 0.1);
  EXPECT_EQ(j["meta"]["lights"], -3);
  EXPECT_EQ(j["meta"]["filtered"], true);
  // And a frame document with meta still parses as a frame.
  const Result<std::string> one = lightsToJson(frames[0].lights, &meta);
  ASSERT_TRUE(one.ok());
  const Result<LightSet> oneBack = parseLightsJson(one.value());
  ASSERT_TRUE(oneBack.ok()) << oneBack.error();
  expectSameSet(frames[0].lights, oneBack.value());
}

TEST(LightJson, WriterRefusesNonFiniteAndInvalidLights) {
  struct Case {
    glm::vec3 d, c;
    std::string mentions;
  };
  const Case cases[] = {
      {{0, 0, 1}, {kNaN, 1, 1}, "lights[1].rgb[0]: not finite"},
      {{0, 0, 1}, {1, 1, kInf}, "lights[1].rgb[2]: not finite"},
      {{0, 0, 1}, {1, -kInf, 1}, "lights[1].rgb[1]: not finite"},
      {{kNaN, 0, 1}, {1, 1, 1}, "lights[1].direction: not finite"},
      {{0, kInf, 1}, {1, 1, 1}, "lights[1].direction: not finite"},
      {{0, 0, 0}, {1, 1, 1}, "lights[1].direction: not a unit vector"},
      {{0, 0, 1.01f}, {1, 1, 1}, "lights[1].direction: not a unit vector"},
      {{0, 0, 1}, {1, -1e-30f, 1}, "lights[1].rgb[1]: negative"},
  };
  for (const Case& c : cases) {
    LightSet set;
    set.push({0, 0, 1}, {1, 1, 1});
    set.push(c.d, c.c);
    const Result<std::string> text = lightsToJson(set);
    ASSERT_FALSE(text.ok()) << c.mentions;
    EXPECT_NE(text.error().find(c.mentions), std::string::npos) << text.error();
    std::vector<LightFrame> frames = {{0, LightSet{}}, {1, set}};
    const Result<std::string> seq = sequenceToJson(frames);
    ASSERT_FALSE(seq.ok());
    EXPECT_NE(seq.error().find("frames[1].lights[1]."), std::string::npos) << seq.error();
  }
  // A direction within the 1e-3 tolerance is fine.
  LightSet ok;
  ok.push({0.0f, 0.0f, 1.0009f}, {0.0f, 0.0f, 0.0f});
  EXPECT_TRUE(lightsToJson(ok).ok());
  LightSet ragged;
  ragged.direction.push_back({0, 0, 1});
  EXPECT_FALSE(lightsToJson(ragged).ok());
  JsonMeta meta;
  meta.set("gain", std::numeric_limits<double>::quiet_NaN());
  const Result<std::string> m = lightsToJson(ok, &meta);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("meta.gain"), std::string::npos);
}

TEST(LightJson, MalformedDocumentsGiveClearErrors) {
  const std::string good = R"({"direction": [0, 0, 1], "rgb": [1, 2, 3]})";
  struct Case {
    std::string json, mentions;
  };
  const Case cases[] = {
      {"", "invalid JSON"},
      {"{", "invalid JSON"},
      {R"({"lights": [)" + good + "]", "invalid JSON"},
      {R"({"lights": [{"direction": [0, 0, 1], "rgb": [NaN, 0, 0]}]})", "invalid JSON"},
      {"[]", "expected a JSON object"},
      {R"({"light": []})", "missing \"lights\""},
      {R"({"lights": 3})", "lights: expected an array"},
      {R"({"lights": [3]})", "lights[0]: expected an object"},
      {R"({"lights": [)" + good + R"(, {"direction": [0, 0, 1]}]})", "lights[1]: missing \"rgb\""},
      {R"({"lights": [{"rgb": [0, 0, 1]}]})", "lights[0]: missing \"direction\""},
      {R"({"lights": [{"direction": [0, 0], "rgb": [1, 1, 1]}]})",
       "lights[0].direction: expected an array of 3 numbers"},
      {R"({"lights": [{"direction": [0, 0, 1], "rgb": [1, "1", 1]}]})",
       "lights[0].rgb[1]: not a number"},
      {R"({"lights": [{"direction": [0, 0, 2], "rgb": [1, 1, 1]}]})",
       "lights[0].direction: not a unit vector"},
      {R"({"lights": [{"direction": [0, 0, 1], "rgb": [1, 1, -0.5]}]})",
       "lights[0].rgb[2]: negative"},
      {R"({"lights": [{"direction": [0, 0, 1], "rgb": [1e39, 1, 1]}]})",
       "number overflow parsing '1e39'"},  // beyond float32 range
  };
  for (const Case& c : cases) {
    const Result<LightSet> r = parseLightsJson(c.json);
    ASSERT_FALSE(r.ok()) << c.json;
    EXPECT_NE(r.error().find(c.mentions), std::string::npos) << c.json << " -> " << r.error();
    EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
  }
  const Case seqCases[] = {
      {R"({"lights": []})", "missing \"frames\""},
      {R"({"frames": {}})", "frames: expected an array"},
      {R"({"frames": [{"lights": []}]})", "frames[0]: missing \"index\""},
      {R"({"frames": [{"index": -1, "lights": []}]})", "frames[0].index: expected a non-negative"},
      {R"({"frames": [{"index": 1.5, "lights": []}]})", "frames[0].index: expected a non-negative"},
      {R"({"frames": [{"index": 1}]})", "frames[0]: missing \"lights\""},
      {R"({"frames": [{"index": 1, "lights": [)" + good +
           R"(, {"direction": [1, 0, 0], "rgb": [0, -1, 0]}]}]})",
       "frames[0].lights[1].rgb[1]: negative"},
  };
  for (const Case& c : seqCases) {
    const Result<std::vector<LightFrame>> r = parseSequenceJson(c.json);
    ASSERT_FALSE(r.ok()) << c.json;
    EXPECT_NE(r.error().find(c.mentions), std::string::npos) << c.json << " -> " << r.error();
  }
  // Unknown members are ignored.
  const Result<LightSet> extra =
      parseLightsJson(R"({"version": 2, "lights": [)" + good + R"(], "note": {"a": [1]}})");
  ASSERT_TRUE(extra.ok()) << extra.error();
  EXPECT_EQ(extra->size(), 1u);
  EXPECT_EQ(extra->rgb[0], glm::vec3(1, 2, 3));
}

TEST(LightJson, FilesRoundTripAndErrorsNamePath) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("ls_light_json_" + std::to_string(std::random_device{}()));
  std::filesystem::create_directories(dir);
  const LightSet set = awkwardLights(4, 10);
  ASSERT_TRUE(writeLightsJson(dir / "a.json", set).ok());
  const Result<LightSet> back = readLightsJson(dir / "a.json");
  ASSERT_TRUE(back.ok()) << back.error();
  expectSameSet(set, back.value());
  const std::vector<LightFrame> frames = {{3, set}};
  ASSERT_TRUE(writeSequenceJson(dir / "s.json", frames).ok());
  const Result<std::vector<LightFrame>> seq = readSequenceJson(dir / "s.json");
  ASSERT_TRUE(seq.ok()) << seq.error();
  EXPECT_EQ(seq.value()[0].index, 3u);

  const Result<LightSet> missing = readLightsJson(dir / "missing.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().rfind((dir / "missing.json").string() + ": ", 0), 0u);
  {
    std::ofstream f(dir / "bad.json");
    f << "{\"lights\": [";
  }
  const Result<LightSet> bad = readLightsJson(dir / "bad.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("bad.json: invalid JSON"), std::string::npos) << bad.error();
  // A refused write leaves no file behind.
  LightSet nan;
  nan.push({0, 0, 1}, {kNaN, 0, 0});
  EXPECT_FALSE(writeLightsJson(dir / "nan.json", nan).ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "nan.json"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ls

namespace ls {
namespace {

ShCoefficients someSh() {
  ShCoefficients sh{};
  for (std::size_t k = 0; k < 9; ++k)
    sh[k] = glm::dvec3(static_cast<float>(k) - 4.25f, 1e-20f * static_cast<float>(k), 3e5f);
  return sh;
}

TEST(LightJson, ShBesideTheLightsRoundTripsAndIsOptional) {
  const LightSet set = awkwardLights(5, 10);
  const ShCoefficients sh = someSh();
  const Result<std::string> text = lightsToJson(set, nullptr, &sh);
  ASSERT_TRUE(text.ok()) << text.error();
  const nlohmann::json j = nlohmann::json::parse(text.value());
  ASSERT_TRUE(j.contains("sh"));
  ASSERT_EQ(j["sh"].size(), 9u);
  ASSERT_EQ(j["sh"][0].size(), 3u);
  const Result<LightDocument> doc = parseLightDocument(text.value());
  ASSERT_TRUE(doc.ok()) << doc.error();
  ASSERT_TRUE(doc->sh.has_value());
  for (std::size_t k = 0; k < 9; ++k) EXPECT_EQ((*doc->sh)[k], sh[k]) << k;
  expectSameSet(set, doc->lights);
  // The plain reader ignores it; a document without it has none.
  ASSERT_TRUE(parseLightsJson(text.value()).ok());
  const Result<LightDocument> plain = parseLightDocument(lightsToJson(set).value());
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain->sh.has_value());
  // Bad "sh": one clear error; a non-finite coefficient is refused by the writer.
  const Result<LightDocument> bad = parseLightDocument(R"({"lights": [], "sh": [[1, 2]]})");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("sh"), std::string::npos);
  ShCoefficients nan = sh;
  nan[4].y = std::nan("");
  EXPECT_FALSE(lightsToJson(set, nullptr, &nan).ok());
  // Sequences carry it per frame, and still read as before.
  const std::vector<LightFrame> frames = {{0, set}, {1, set}};
  const std::vector<ShCoefficients> shs = {sh, someSh()};
  const Result<std::string> seq = sequenceToJson(frames, nullptr, shs);
  ASSERT_TRUE(seq.ok()) << seq.error();
  const nlohmann::json js = nlohmann::json::parse(seq.value());
  ASSERT_EQ(js["frames"][1]["sh"].size(), 9u);
  EXPECT_EQ(js["frames"][0]["sh"][8][2].get<double>(), 3e5);
  ASSERT_TRUE(parseSequenceJson(seq.value()).ok());
  EXPECT_FALSE(sequenceToJson(frames, nullptr, std::span(shs).first(1)).ok());
}

TEST(LightJson, StreamingWriterWritesTheSameShAsTheWholeDocument) {
  // listen --json writes frame by frame: with SH for some frames, it is the document
  // sequenceToJson gives for those frames, and a non-finite SH is refused (nothing written).
  const LightSet set = awkwardLights(3, 7);
  const ShCoefficients sh = someSh();
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "ls-json-writer-sh.json";
  {
    Result<std::unique_ptr<SequenceJsonWriter>> w = SequenceJsonWriter::open(path);
    ASSERT_TRUE(w.ok()) << w.error();
    ASSERT_TRUE(w.value()->append({4, set}, &sh).ok());
    ASSERT_TRUE(w.value()->append({5, set}).ok());
    ShCoefficients nan = sh;
    nan[0].x = std::numeric_limits<double>::infinity();
    EXPECT_FALSE(w.value()->append({6, set}, &nan).ok());
    ASSERT_TRUE(w.value()->close().ok());
  }
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["frames"].size(), 2u);
  ASSERT_EQ(j["frames"][0]["sh"].size(), 9u);
  for (std::size_t k = 0; k < 9; ++k) {
    for (int c = 0; c < 3; ++c) {  // written as the shortest text of the float value
      EXPECT_EQ(static_cast<float>(j["frames"][0]["sh"][k][c].get<double>()), static_cast<float>(sh[k][c]));
    }
  }
  EXPECT_FALSE(j["frames"][1].contains("sh"));
  const Result<std::vector<LightFrame>> back = readSequenceJson(path);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back.value()[0].index, 4u);
  std::filesystem::remove(path);
}

// Extents (cell lights' angular radii) ride as an optional per-light "extent".
TEST(LightJson, ExtentsBesideEachLightRoundTripAndAreOptional) {
  const LightSet set = awkwardLights(9, 6);
  std::vector<float> extents = {0.0f, 1e-6f, 0.01f, 0.123456789f, 1.5f, 3.0f, 0.2f, 0.3f, 0.0f, 2.0f};
  ASSERT_EQ(extents.size(), set.size());
  const Result<std::string> text = lightsToJson(set, nullptr, nullptr, extents);
  ASSERT_TRUE(text.ok()) << text.error();
  const nlohmann::json j = nlohmann::json::parse(text.value());
  EXPECT_EQ(j["lights"][3]["extent"].get<float>(), 0.123456789f);
  const Result<LightDocument> doc = parseLightDocument(text.value());
  ASSERT_TRUE(doc.ok()) << doc.error();
  expectSameSet(set, doc->lights);
  EXPECT_EQ(doc->extent, extents);  // bit-exact, as every number
  // Without extents nothing is written and nothing read; a reader of lights alone ignores them
  const Result<std::string> plain = lightsToJson(set);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->find("extent"), std::string::npos);
  EXPECT_TRUE(parseLightDocument(plain.value())->extent.empty());
  ASSERT_TRUE(parseLightsJson(text.value()).ok());
  // Some lights without one: those are points
  const Result<LightDocument> partial = parseLightDocument(
      R"({"lights": [{"direction": [0, 0, 1], "rgb": [1, 1, 1], "extent": 0.25},
                     {"direction": [1, 0, 0], "rgb": [1, 1, 1]}]})");
  ASSERT_TRUE(partial.ok()) << partial.error();
  EXPECT_EQ(partial->extent, (std::vector<float>{0.25f, 0.0f}));
  // Bad extents are refused by writer and reader alike, naming the light
  for (const float bad : {-0.1f, kNaN, kInf, 3.5f}) {
    std::vector<float> e = extents;
    e[2] = bad;
    const Result<std::string> refused = lightsToJson(set, nullptr, nullptr, e);
    ASSERT_FALSE(refused.ok()) << bad;
    EXPECT_NE(refused.error().find("lights[2].extent"), std::string::npos) << refused.error();
  }
  EXPECT_FALSE(lightsToJson(set, nullptr, nullptr, std::span(extents).first(3)).ok());
  for (const char* bad : {R"("x")", "-1", "4"}) {
    const std::string doc2 = std::string(R"({"lights": [{"direction": [0, 0, 1], "rgb": [1, 1, 1], "extent": )") +
                             bad + "}]}";
    const Result<LightDocument> r = parseLightDocument(doc2);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.error().find("lights[0].extent"), std::string::npos) << r.error();
  }
  // Sequences: per frame, through the whole-document and the streaming writer alike
  std::vector<LightFrame> frames(2);
  frames[0].index = 4;
  frames[0].lights = set;
  frames[0].extent = extents;
  frames[1].index = 5;
  frames[1].lights = set;  // no extents
  const Result<std::string> seq = sequenceToJson(frames);
  ASSERT_TRUE(seq.ok()) << seq.error();
  const Result<std::vector<LightFrame>> back = parseSequenceJson(seq.value());
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back.value()[0].extent, extents);
  EXPECT_TRUE(back.value()[1].extent.empty());
  const std::filesystem::path path =
      std::filesystem::path(::testing::TempDir()) / "light_json_extents.json";
  {
    Result<std::unique_ptr<SequenceJsonWriter>> w = SequenceJsonWriter::open(path);
    ASSERT_TRUE(w.ok()) << w.error();
    for (const LightFrame& f : frames) ASSERT_TRUE(w.value()->append(f).ok());
    ASSERT_TRUE(w.value()->close().ok());
  }
  const Result<std::vector<LightFrame>> streamed = readSequenceJson(path);
  ASSERT_TRUE(streamed.ok()) << streamed.error();
  EXPECT_EQ(streamed.value()[0].extent, extents);
  EXPECT_TRUE(streamed.value()[1].extent.empty());
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace ls
