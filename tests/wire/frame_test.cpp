// LightSet <-> LightFrame messages: error the quantisation adds, energy, layers, validation.
#include "ls/wire/frame.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "lightstream/v1/lightstream.pb.h"
#include "ls/core/lights.h"
#include "ls/core/median_cut.h"
#include "ls/core/reference.h"
#include "ls/wire/sink.h"

namespace ls::wire {
namespace {

namespace pb = lightstream::v1;

FrameMeta testMeta() {
  FrameMeta m;
  m.streamId = "cam0";
  m.sequence = 42;
  m.captureTimeNs = 123456789012345ull;
  m.publishTimeNs = 123456789999999ull;
  m.fps = 30.0f;
  m.filter = "fir";
  m.filterDelayMs = 16.5f;
  return m;
}

std::vector<EncodedLayer> encode(const LightSet& s, const FrameMeta& m = testMeta()) {
  auto r = encodeFrame(s, m);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error());
  return r.ok() ? std::move(r).value() : std::vector<EncodedLayer>{};
}

// Decodes every layer and concatenates the lights (the whole decoded list, not rescaled).
LightSet decodeAll(const std::vector<EncodedLayer>& layers) {
  LightSet all;
  for (const EncodedLayer& l : layers) {
    auto d = decodeLayer(l.bytes);
    EXPECT_TRUE(d.ok()) << (d.ok() ? "" : d.error());
    if (!d.ok()) return {};
    EXPECT_EQ(d->firstLight, all.size());
    for (std::size_t i = 0; i < d->lights.size(); ++i) all.push(d->lights.direction[i], d->lights.rgb[i]);
  }
  return all;
}

std::vector<glm::dvec3> irradiances(const LightSet& s, const std::vector<glm::dvec3>& normals) {
  std::vector<glm::dvec3> e;
  for (const glm::dvec3& n : normals) e.push_back(irradiance(s, n));
  return e;
}

bool allFinite(const LightSet& s) {
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(s.rgb[i][k]) || !std::isfinite(s.direction[i][k])) return false;
  return true;
}

struct NamedMap {
  const char* name;
  PolarMap map;
};

// Hue turning with azimuth (saturated, every chromaticity range wide) plus a small sun.
PolarMap rainbowSun() {
  PolarMap m = testmaps::sunSky(0.5, 0.7, 0.04, 800.0);
  for (int i = 0; i < m.height; ++i)
    for (int j = 0; j < m.width; ++j) {
      float* c = m.cell(j, i);
      if (c[0] > 100.0f) continue;  // keep the sun
      const double phi = kTwoPi * (j + 0.5) / m.width;
      testmaps::setCell(m, j, i,
                        glm::dvec3(1.05 + std::cos(phi), 1.05 + std::cos(phi - 2.1),
                                   1.05 + std::cos(phi + 2.1)));
    }
  return m;
}

std::vector<NamedMap> testMaps() {
  return {{"sky", testmaps::skyGradient()},
          {"rainbow", rainbowSun()},
          {"sun-high", testmaps::sunSky(1.0, 0.4, 0.05, 5000.0)},
          {"sun-low", testmaps::sunSky(4.0, 1.3, 0.03, 20000.0)},
          {"sun-wide", testmaps::sunSky(2.5, 0.9, 0.2, 50.0)}};
}

// --- Error the quantisation adds ------------------------------------------------------------

TEST(WireError, QuantisationBelowTenthOfSamplingAt256) {
  const std::vector<glm::dvec3> normals = referenceNormals();
  for (const NamedMap& m : testMaps()) {
    const IrradianceReference ref(m.map);
    for (const Method method : {Method::Havran, Method::MedianCut}) {
      SampleOptions opt;
      opt.count = 256;
      opt.method = method;
      const LightSet lights = sampleLights(m.map, opt).lights;
      const double sampling = diffuseError(lights, ref, normals);
      const std::vector<EncodedLayer> layers = encode(lights);
      const LightSet decoded = decodeAll(layers);
      ASSERT_EQ(decoded.size(), lights.size());
      const double quant = relativeRmse(irradiances(decoded, normals), irradiances(lights, normals));
      // The same per colour channel (the metric is on luminance, which the Equal encoding keeps
      // per light: the channels show the chromaticity quantisation)
      const std::vector<glm::dvec3> eq = irradiances(decoded, normals);
      const std::vector<glm::dvec3> eo = irradiances(lights, normals);
      double channelWorst = 0.0;
      for (int k = 0; k < 3; ++k) {
        std::vector<glm::dvec3> a, b;
        for (std::size_t i = 0; i < eq.size(); ++i) {
          a.emplace_back(eq[i][k]);
          b.emplace_back(eo[i][k]);
        }
        channelWorst = std::max(channelWorst, relativeRmse(a, b));
      }
      std::printf("%-8s %-10s N=256: sampling %.4g, quantisation %.3g (ratio %.4f), worst channel "
                  "%.3g (ratio %.4f)\n",
                  m.name, std::string(methodName(method)).c_str(), sampling, quant,
                  quant / sampling, channelWorst, channelWorst / sampling);
      EXPECT_LT(quant, 0.1 * sampling) << m.name;
      // Per channel: below 1/10 of the sampling error for the importance-sampled lists; median
      // cut's error on smooth maps is far lower than sampling's, so there an absolute bound
      if (method != Method::MedianCut) {
        EXPECT_LT(channelWorst, 0.1 * sampling) << m.name;
      }
      EXPECT_LT(channelWorst, 1e-3) << m.name;
      EXPECT_GT(quant, 0.0);  // quantisation is not lossless: the measurement is real
    }
  }
}

TEST(WireError, HavranUsesSixBytesAndMedianCutEight) {
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  for (const auto& [method, bpl] : {std::pair{Method::Havran, 6u}, std::pair{Method::MedianCut, 8u}}) {
    SampleOptions opt;
    opt.count = 216;
    opt.method = method;
    const LightSet lights = sampleLights(map, opt).lights;
    ASSERT_EQ(lights.size(), 216u);
    const std::vector<EncodedLayer> layers = encode(lights);
    pb::LightFrame msg;
    std::size_t packed = 0;
    for (const EncodedLayer& l : layers) {
      ASSERT_TRUE(msg.ParseFromString(l.bytes));
      packed += msg.lights().size();
    }
    EXPECT_EQ(packed, bpl * lights.size());
    EXPECT_EQ(msg.encoding(), bpl == 6u ? pb::LIGHT_ENCODING_OCT16_CHROMA8
                                        : pb::LIGHT_ENCODING_OCT16_CHROMA8_LOGLUM16);
  }
}

// --- Energy ------------------------------------------------------------------------------

void expectTotalPreserved(const LightSet& lights, double relTol, const char* what) {
  const LightSet decoded = decodeAll(encode(lights));
  ASSERT_EQ(decoded.size(), lights.size()) << what;
  ASSERT_TRUE(allFinite(decoded)) << what;
  const glm::dvec3 want = lights.totalRgb();
  const glm::dvec3 got = decoded.totalRgb();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], relTol * want[k] + 1e-300) << what << " channel " << k;
}

TEST(WireEnergy, TotalRgbPreservedToRounding) {
  for (const NamedMap& m : testMaps())
    for (const Method method : {Method::Havran, Method::Standard, Method::MedianCut})
      for (const std::size_t n : {1u, 8u, 9u, 256u, 1944u}) {
        SampleOptions opt;
        opt.count = n;
        opt.method = method;
        expectTotalPreserved(sampleLights(m.map, opt).lights, 2e-6, m.name);
      }
}

TEST(WireEnergy, ExtremeDynamicRangeAndHotPixel) {
  // Scaled by 1e-8 and 1e8, and a map of one hot cell on 1e-8 background
  for (const double scale : {1e-8, 1e8}) {
    PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
    for (float& v : map.rgb) v = static_cast<float>(v * scale);
    for (const Method method : {Method::Havran, Method::MedianCut}) {
      SampleOptions opt;
      opt.count = 256;
      opt.method = method;
      expectTotalPreserved(sampleLights(map, opt).lights, 2e-6, "scaled");
    }
  }
  PolarMap hot(360, 90);
  for (float& v : hot.rgb) v = 1e-8f;
  testmaps::setCell(hot, 100, 30, glm::dvec3(1e8, 5e7, 1e7));
  for (const Method method : {Method::Havran, Method::MedianCut}) {
    SampleOptions opt;
    opt.count = 256;
    opt.method = method;
    expectTotalPreserved(sampleLights(hot, opt).lights, 2e-6, "hot pixel");
  }
  // A hand-made unequal list spanning 1e-8 .. 1e8 in one frame
  LightSet wide;
  for (int i = 0; i < 17; ++i)
    wide.push(glm::normalize(glm::vec3(std::cos(i), std::sin(i), 0.5f)),
              glm::vec3(std::pow(10.0f, static_cast<float>(i - 8)), std::pow(10.0f, static_cast<float>(i - 8)) * 0.5f, 0.0f));
  const LightSet back = decodeAll(encode(wide));
  ASSERT_EQ(back.size(), wide.size());
  for (std::size_t i = 0; i < wide.size(); ++i)
    EXPECT_NEAR(back.rgb[i].x, wide.rgb[i].x, 0.01 * wide.rgb[i].x) << i;  // every light keeps its power
}

TEST(WireEnergy, BlackMapAndEmptyList) {
  const PolarMap black(360, 90);
  SampleOptions opt;
  opt.count = 72;
  const LightSet zero = sampleLights(black, opt).lights;  // 72 lights of zero rgb
  ASSERT_EQ(zero.size(), 72u);
  const LightSet back = decodeAll(encode(zero));
  ASSERT_EQ(back.size(), 72u);
  ASSERT_TRUE(allFinite(back));
  EXPECT_EQ(back.totalRgb(), glm::dvec3(0.0));
  for (std::size_t i = 0; i < zero.size(); ++i)
    EXPECT_LT(glm::length(back.direction[i] - zero.direction[i]), 1e-4f);

  const std::vector<EncodedLayer> empty = encode(LightSet{});
  ASSERT_EQ(empty.size(), 1u);  // one empty layer: the frame still reaches subscribers
  auto d = decodeLayer(empty[0].bytes);
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->lightCount, 0u);
  EXPECT_TRUE(d->lights.empty());
}

TEST(WireEnergy, NonFiniteInputIsEncodedAsZero) {
  LightSet s;
  s.push({0, 0, 1}, {1, 1, 1});
  s.push({NAN, 0, 1}, {NAN, 2, -1});
  s.push({0, 1, 0}, {INFINITY, 1, 1});
  const LightSet back = decodeAll(encode(s));
  ASSERT_EQ(back.size(), 3u);
  EXPECT_TRUE(allFinite(back));
}

// --- Layers, metadata, topics --------------------------------------------------------------

TEST(WireLayers, Boundaries) {
  using V = std::vector<std::size_t>;
  EXPECT_EQ(layerBoundaries(0), V({0}));
  EXPECT_EQ(layerBoundaries(5), V({5}));
  EXPECT_EQ(layerBoundaries(8), V({8}));
  EXPECT_EQ(layerBoundaries(9), V({8, 9}));
  EXPECT_EQ(layerBoundaries(256), V({8, 24, 72, 216, 256}));
  EXPECT_EQ(layerBoundaries(1944), V({8, 24, 72, 216, 648, 1944}));
  EXPECT_EQ(layerBoundaries(2000), V({8, 24, 72, 216, 648, 1944, 2000}));
  EXPECT_EQ(layersForLights(256, 1), 1);
  EXPECT_EQ(layersForLights(256, 8), 1);
  EXPECT_EQ(layersForLights(256, 9), 2);
  EXPECT_EQ(layersForLights(256, 216), 4);
  EXPECT_EQ(layersForLights(256, 217), 5);
  EXPECT_EQ(layersForLights(256, 10000), 5);
}

TEST(WireLayers, TopicsArePrefixSafe) {
  EXPECT_EQ(topicForLayer("cam0", 1), "ls1/cam0/layer/1/");
  EXPECT_EQ(topicForInfo("cam0"), "ls1/cam0/info/");
  EXPECT_EQ(topicForHeartbeat("cam0"), "ls1/cam0/hb/");
  EXPECT_EQ(topicForStats("cam0"), "ls1/cam0/stats/");
  // A ZeroMQ prefix subscription to layer 1 must not match layer 10, nor stream cam0 cam01
  EXPECT_NE(topicForLayer("cam0", 10).rfind(topicForLayer("cam0", 1), 0), 0u);
  EXPECT_NE(topicForLayer("cam01", 0).rfind(topicForStream("cam0"), 0), 0u);
  EXPECT_EQ(topicForLayer("cam0", 3).rfind(topicForStream("cam0"), 0), 0u);
  EXPECT_FALSE(validStreamId("a/b"));
  EXPECT_FALSE(validStreamId(""));
  EXPECT_FALSE(validStreamId(std::string(kMaxStreamIdBytes + 1, 'a')));
  EXPECT_TRUE(validStreamId("studio-1.cam_A"));
  EXPECT_FALSE(encodeFrame(LightSet{}, FrameMeta{"bad/id"}).ok());
}

TEST(WireLayers, MetadataRoundTrip) {
  SampleOptions opt;
  opt.count = 100;
  const LightSet lights = sampleLights(testmaps::skyGradient(), opt).lights;
  const std::vector<EncodedLayer> layers = encode(lights);
  ASSERT_EQ(layers.size(), 4u);  // 8, 24, 72, 100
  const FrameMeta m = testMeta();
  for (const EncodedLayer& l : layers) {
    EXPECT_EQ(l.topic, topicForLayer("cam0", l.layer));
    auto d = decodeLayer(l.bytes);
    ASSERT_TRUE(d.ok()) << d.error();
    EXPECT_EQ(d->layer, l.layer);
    EXPECT_EQ(d->layerCount, 4);
    EXPECT_EQ(d->lightCount, 100u);
    EXPECT_EQ(d->meta.streamId, m.streamId);
    EXPECT_EQ(d->meta.sequence, m.sequence);
    EXPECT_EQ(d->meta.captureTimeNs, m.captureTimeNs);
    EXPECT_EQ(d->meta.publishTimeNs, m.publishTimeNs);
    if (l.layer == 0) {  // frame-wide fields travel in layer 0 only
      EXPECT_EQ(d->meta.fps, m.fps);
      EXPECT_EQ(d->meta.filter, m.filter);
      EXPECT_EQ(d->meta.filterDelayMs, m.filterDelayMs);
      EXPECT_EQ(d->layerError.size(), 4u);
    } else {
      EXPECT_EQ(d->meta.fps, 0.0f);
      EXPECT_TRUE(d->layerError.empty());
    }
    EXPECT_EQ(d->meta.encoding, LightEncoding::Equal);
    for (int k = 0; k < 3; ++k)  // sent as float
      EXPECT_NEAR(d->totalRgb[k], lights.totalRgb()[k], 1e-7 * lights.totalRgb()[k]);
  }
}

TEST(WireLayers, LayerErrorsAgreeWithDirectComputation) {
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  SampleOptions opt;
  opt.count = 1944;
  const LightSet lights = sampleLights(map, opt).lights;
  const std::vector<float> errors = layerErrors(lights);
  const std::vector<std::size_t> ends = layerBoundaries(lights.size());
  ASSERT_EQ(errors.size(), ends.size());
  const std::vector<glm::dvec3> normals = referenceNormals(kErrorNormalCount);
  const std::vector<glm::dvec3> full = irradiances(lights, normals);
  for (std::size_t k = 0; k < ends.size(); ++k) {
    const double direct = relativeRmse(irradiances(lights.prefix(ends[k]), normals), full);
    EXPECT_NEAR(errors[k], direct, 1e-5 + 1e-4 * direct) << k;
    std::printf("layer %zu (n=%zu): estimated error %.4f\n", k, ends[k], static_cast<double>(errors[k]));
  }
  EXPECT_EQ(errors.back(), 0.0f);
  EXPECT_GT(errors[0], errors[3]);  // 8 lights are worse than 216
  // Layer 0 carries all of them
  auto d = decodeLayer(encode(lights)[0].bytes);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->layerError, errors);
}

// --- Untrusted bytes -------------------------------------------------------------------------

std::string validLayer(int layer = 1, Method method = Method::Havran) {
  SampleOptions opt;
  opt.count = 100;
  opt.method = method;
  return encode(sampleLights(testmaps::skyGradient(), opt).lights)[static_cast<std::size_t>(layer)].bytes;
}

void expectRejected(const std::string& bytes, const std::string& needle) {
  auto d = decodeLayer(bytes);
  ASSERT_FALSE(d.ok()) << "accepted; wanted: " << needle;
  EXPECT_NE(d.error().find(needle), std::string::npos) << d.error();
}

std::string mutated(const std::function<void(pb::LightFrame&)>& f, Method method = Method::Havran,
                    int layer = 1) {
  pb::LightFrame msg;
  EXPECT_TRUE(msg.ParseFromString(validLayer(layer, method)));
  f(msg);
  return msg.SerializeAsString();
}

TEST(WireDecode, RejectsEveryTruncation) {
  for (const int layer : {0, 1, 3}) {
    const std::string good = validLayer(layer);
    ASSERT_TRUE(decodeLayer(good).ok());
    for (std::size_t len = 0; len < good.size(); ++len)
      EXPECT_FALSE(decodeLayer(std::string_view(good).substr(0, len)).ok()) << layer << " " << len;
  }
}

TEST(WireDecode, RejectsOversizedAndGarbage) {
  expectRejected(std::string(kMaxMessageBytes + 1, '\0'), "limit");
  std::mt19937 rng(5);
  int rejected = 0;
  for (int i = 0; i < 2000; ++i) {
    std::string g(static_cast<std::size_t>(rng() % 300), '\0');
    for (char& c : g) c = static_cast<char>(rng());
    rejected += decodeLayer(g).ok() ? 0 : 1;
  }
  EXPECT_EQ(rejected, 2000);
  expectRejected(std::string("\xff\xff\xff\xff", 4), "malformed protobuf");
}

TEST(WireDecode, RejectsWrongVersion) {
  expectRejected(mutated([](pb::LightFrame& m) { m.set_schema_major(2); }),
                 "major version 2 (this build reads 1)");
  expectRejected(mutated([](pb::LightFrame& m) { m.clear_schema_major(); }), "no schema version");
  expectRejected(std::string(), "no schema version");
  // A newer minor version is read
  auto d = decodeLayer(mutated([](pb::LightFrame& m) { m.set_schema_minor(7); }));
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->schemaMinor, 7u);
}

// Schema 1.3: Stats carries single_channel_frames; a 1.2 message (no such field) reads as 0.
TEST(WireStats, SingleChannelFramesRoundTripAndAnOlderMessageReadsZero) {
  StatsData s;
  s.streamId = "cam";
  s.singleChannelFrames = 17;
  const std::string bytes = encodeStats(s);
  pb::Stats msg;
  ASSERT_TRUE(msg.ParseFromString(bytes));
  EXPECT_EQ(msg.schema_minor(), kSchemaMinor);
  EXPECT_EQ(msg.single_channel_frames(), 17u);
  Result<StatsData> d = decodeStats(bytesOf(bytes));
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->singleChannelFrames, 17u);
  EXPECT_NE(describeStats(d.value()).find("single-channel hot region in 17 frames"), std::string::npos)
      << describeStats(d.value());
  // A 1.2 server's Stats: no field 16
  pb::Stats old;
  old.set_schema_major(1);
  old.set_schema_minor(2);
  old.set_stream_id("cam");
  old.set_frames_published(5);
  Result<StatsData> o = decodeStats(bytesOf(old.SerializeAsString()));
  ASSERT_TRUE(o.ok()) << o.error();
  EXPECT_EQ(o->singleChannelFrames, 0u);
  EXPECT_EQ(o->framesPublished, 5u);
  EXPECT_EQ(describeStats(o.value()).find("single-channel"), std::string::npos) << describeStats(o.value());
}

// A 1.3 server's Stats: none of 1.4's fields.
pb::Stats statsOfSchema13() {
  pb::Stats old;
  old.set_schema_major(1);
  old.set_schema_minor(3);
  old.set_stream_id("cam");
  return old;
}

// Schema 1.4: Stats carries the capture -> publish latency; a 1.3 message reads as 0 (unknown)
// and describeStats leaves it out; a non-finite or negative one is refused.
TEST(WireStats, CaptureToPublishLatencyRoundTripsAndAnOlderMessageReadsZero) {
  StatsData s;
  s.streamId = "cam";
  s.captureToPublishP50Us = 5210.5;
  s.captureToPublishP99Us = 6034.25;
  const std::string bytes = encodeStats(s);
  pb::Stats msg;
  ASSERT_TRUE(msg.ParseFromString(bytes));
  EXPECT_GE(msg.schema_minor(), 4u);  // 1.4 or later writes the latency
  EXPECT_EQ(msg.capture_to_publish_p50_us(), 5210.5);
  EXPECT_EQ(msg.capture_to_publish_p99_us(), 6034.25);
  Result<StatsData> d = decodeStats(bytesOf(bytes));
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->captureToPublishP50Us, 5210.5);
  EXPECT_EQ(d->captureToPublishP99Us, 6034.25);
  EXPECT_NE(describeStats(d.value()).find("capture->publish p50/p99 us 5210/6034"),
            std::string::npos)
      << describeStats(d.value());
  const pb::Stats old = statsOfSchema13();
  Result<StatsData> o = decodeStats(bytesOf(old.SerializeAsString()));
  ASSERT_TRUE(o.ok()) << o.error();
  EXPECT_EQ(o->captureToPublishP50Us, 0.0);
  EXPECT_EQ(o->captureToPublishP99Us, 0.0);
  EXPECT_EQ(describeStats(o.value()).find("capture->publish"), std::string::npos);
  pb::Stats bad = msg;
  bad.set_capture_to_publish_p99_us(std::numeric_limits<double>::infinity());
  EXPECT_FALSE(decodeStats(bytesOf(bad.SerializeAsString())).ok());
  bad = msg;
  bad.set_capture_to_publish_p50_us(-1.0);
  EXPECT_FALSE(decodeStats(bytesOf(bad.SerializeAsString())).ok());
}

// Schema 1.4: Stats says which lists the last frame computed; a 1.3 message says nothing.
TEST(WireStats, ComputedListsRoundTripAndAnOlderMessageSaysNothing) {
  StatsData s;
  s.streamId = "cam";
  s.demandReported = true;
  s.layersComputed = false;
  s.levelsComputed = {8, 72};
  Result<StatsData> d = decodeStats(bytesOf(encodeStats(s)));
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_TRUE(d->demandReported);
  EXPECT_FALSE(d->layersComputed);
  EXPECT_EQ(d->levelsComputed, (std::vector<std::uint32_t>{8, 72}));
  EXPECT_NE(describeStats(d.value()).find("computed: levels 8 72"), std::string::npos)
      << describeStats(d.value());
  s.levelsComputed.clear();
  EXPECT_NE(describeStats(s).find("computed: nothing"), std::string::npos);
  const pb::Stats old = statsOfSchema13();
  Result<StatsData> o = decodeStats(bytesOf(old.SerializeAsString()));
  ASSERT_TRUE(o.ok()) << o.error();
  EXPECT_FALSE(o->demandReported);
  EXPECT_EQ(describeStats(o.value()).find("computed"), std::string::npos);
  // A hostile count is refused.
  pb::Stats many = old;
  for (int k = 0; k < 100; ++k) many.add_levels_computed(8);
  EXPECT_FALSE(decodeStats(bytesOf(many.SerializeAsString())).ok());
}

TEST(WireDecode, RejectsWrongCounts) {
  // N = 30 cuts {8, 24, 30}: 3 layers, not the 4 the message says
  expectRejected(mutated([](pb::LightFrame& m) { m.set_light_count(30); }), "layer count 4, expected 3");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_light_count(1u << 24); }), "light count");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_layer_count(5); }), "layer count");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_layer(4); }), "layer 4 of 4");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_first_light(0); }), "expected [8, +16)");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_layer_light_count(17); }), "expected [8, +16)");
  expectRejected(mutated([](pb::LightFrame& m) { m.mutable_lights()->pop_back(); }), "lights field");
  expectRejected(mutated([](pb::LightFrame& m) { m.mutable_lights()->append("123456"); }), "lights field");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_encoding(pb::LIGHT_ENCODING_OCT16_CHROMA8_LOGLUM16); }),
                 "lights field");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_encoding(static_cast<pb::LightEncoding>(9)); }),
                 "unknown light encoding");
  expectRejected(mutated([](pb::LightFrame& m) { m.add_layer_error(0.1f); }), "layer_error");
  expectRejected(mutated([](pb::LightFrame& m) { m.add_total_rgb(1.0); }), "total_rgb");
  expectRejected(mutated([](pb::LightFrame& m) { m.clear_chroma_bounds(); }), "chroma_bounds");
  expectRejected(mutated([](pb::LightFrame& m) { m.clear_channel_scale(); }), "channel_scale");
  expectRejected(mutated([](pb::LightFrame& m) { m.set_stream_id("a/b"); }), "stream id");
}

TEST(WireDecode, RejectsNonFiniteAndOutOfRange) {
  const float nan = std::nanf("");
  const float inf = INFINITY;
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_total_rgb(1, nan); }), "total_rgb");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_total_rgb(0, -1.0f); }), "total_rgb");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_total_rgb(2, 3e38f); }), "total_rgb");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_fps(nan); }), "fps");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_filter_delay_ms(inf); }), "filter delay");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_layer_error(0, nan); }, Method::Havran, 0),
                 "layer error");
  expectRejected(mutated([&](pb::LightFrame& m) { m.clear_layer_error(); }, Method::Havran, 0),
                 "layer_error");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_chroma_bounds(1, nan); }), "chroma bound");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_chroma_bounds(0, 0.9f); m.set_chroma_bounds(1, 0.1f); }),
                 "lo > hi");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_channel_scale(0, inf); }), "channel scale");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_channel_scale(0, 0.0f); }), "channel scale");
  expectRejected(mutated([&](pb::LightFrame& m) { m.set_max_luminance(nan); }, Method::MedianCut), "max luminance");
  // Direction code 65535 is outside the octahedral grid
  expectRejected(mutated([](pb::LightFrame& m) { (*m.mutable_lights())[6] = '\xff'; (*m.mutable_lights())[7] = '\xff'; }),
                 "light 9: invalid direction code");
}

// Appends a field unknown to v1 (number 1000 varint, 1001 bytes) with raw protobuf wire bytes.
std::string withUnknownFields(std::string bytes) {
  auto varint = [&](std::uint64_t v) {
    while (v >= 0x80) {
      bytes.push_back(static_cast<char>((v & 0x7f) | 0x80));
      v >>= 7;
    }
    bytes.push_back(static_cast<char>(v));
  };
  varint((1000u << 3) | 0u);  // tag 1000, wire type varint
  varint(123456789);
  varint((1001u << 3) | 2u);  // tag 1001, length-delimited
  varint(5);
  bytes += "hello";
  return bytes;
}

TEST(WireDecode, UnknownFieldsAreIgnored) {
  const std::string good = validLayer(2);
  const std::string extended = withUnknownFields(good);
  ASSERT_GT(extended.size(), good.size());
  auto a = decodeLayer(good);
  auto b = decodeLayer(extended);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_EQ(a->lights.direction, b->lights.direction);
  EXPECT_EQ(a->lights.rgb, b->lights.rgb);
  EXPECT_EQ(a->meta.sequence, b->meta.sequence);
}

TEST(WireInfo, StreamInfoAndHeartbeatRoundTrip) {
  StreamInfoData info;
  info.streamId = "cam0";
  info.source = "synth:park.exr";
  info.calibration = "kannala-brandt rms 0.21 px";
  info.polarWidth = 360;
  info.polarHeight = 90;
  info.pattern = "halton-relaxed";
  info.method = "havran";
  info.lightCount = 256;
  info.layerBoundaries = layerBoundaries(256);
  info.serverVersion = "0.1.0";
  info.fps = 30.0f;
  const std::string bytes = withUnknownFields(encodeStreamInfo(info));
  auto back = decodeStreamInfo({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()});
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->source, info.source);
  EXPECT_EQ(back->layerBoundaries, info.layerBoundaries);
  EXPECT_EQ(back->polarWidth, 360);

  info.layerBoundaries = {8, 24};
  const std::string bad = encodeStreamInfo(info);
  EXPECT_FALSE(decodeStreamInfo({reinterpret_cast<const std::uint8_t*>(bad.data()), bad.size()}).ok());

  const std::string hb = encodeHeartbeat({"cam0", 77, 999});
  auto h = decodeHeartbeat({reinterpret_cast<const std::uint8_t*>(hb.data()), hb.size()});
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h->sequence, 77u);
  pb::Heartbeat future;
  future.set_schema_major(3);
  future.set_stream_id("cam0");
  const std::string fb = future.SerializeAsString();
  auto f = decodeHeartbeat({reinterpret_cast<const std::uint8_t*>(fb.data()), fb.size()});
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.error().find("major version 3"), std::string::npos) << f.error();
}

}  // namespace
}  // namespace ls::wire
